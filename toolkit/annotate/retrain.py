"""Retraining from the annotation tool: ``aptk nlu train`` in a background process on the examples that
train (base + approved), then the new models are loaded; ``aptk nlu eval`` gives the cross-validated
accuracy before (the set the models in use were trained on) and after.

The training set is written as a corpus folder (``annotate/train-set``) so the child process reads it
with the same loader as any corpus. ``aptk nlu train --out`` replaces the model folder as a whole, so a
failed or interrupted training leaves the previous models in use; the app reloads only after exit 0.
Progress is by stage; within a stage it is estimated from that stage's duration last time.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Callable

from ..atomic import replace_dir, write_json_atomic
from .ops import training_docs
from .queue import now
from .store import AnnotateError, Index, Workspace
from ..resources import package_dir

STATE = "retrain.json"
DEFAULT_FOLDS = 3
EXPECTED_S = {"eval-before": 60.0, "train": 25.0, "eval-after": 60.0}


def write_training_set(ws: Workspace, index: Index, *, include_submitted: bool = False, name: str = "train-next") -> tuple[Path, str, int]:
    """(folder, version hash, count): the examples that train, as one corpus folder, replaced whole."""
    docs = training_docs(index, include_submitted=include_submitted)
    if not docs:
        raise AnnotateError("nothing to train on: the workspace has no base or approved examples")
    h = hashlib.sha256()
    out = ws.meta / name
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-", dir=ws.meta))
    for d in docs:
        blob = json.dumps(d, sort_keys=True)
        h.update(blob.encode())
        (tmp / f"{d['id']}.json").write_text(blob + "\n", encoding="utf-8")
    replace_dir(tmp, out)
    return out, h.hexdigest()[:16], len(docs)


class Retrainer:
    """One retraining at a time; ``status()`` is what the page polls."""

    def __init__(self, ws: Workspace, index: Index, model_dir: Path, on_models: Callable[[], None] | None = None) -> None:
        self.ws = ws
        self.index = index
        self.model_dir = Path(model_dir)
        self.on_models = on_models
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._proc: subprocess.Popen | None = None
        self._stop = False

    # ---- state ---------------------------------------------------------------------------------
    def status(self) -> dict:
        st = self.ws.read_state(STATE, {"state": "idle"})
        if st.get("state") == "running" and not self.running:
            st["state"] = "interrupted"  # the process that ran it is gone (server restarted)
        if st.get("state") == "running":
            stages = st.get("stages", [])
            done = stages.index(st["stage"]) if st.get("stage") in stages else 0
            exp = st.get("expected", EXPECTED_S).get(st.get("stage"), 30.0)
            frac = min(0.95, (time.time() - st.get("stage_started_s", time.time())) / max(exp, 1.0))
            st["progress"] = round((done + frac) / max(1, len(stages)), 3)
        return st

    def _finished(self) -> dict:
        st = self.ws.read_state(STATE, {"state": "idle"})
        return st.get("last", {"state": "idle"}) if st.get("state") == "running" else st

    def _save(self, st: dict) -> None:
        write_json_atomic(self.ws.meta / STATE, st, indent=1)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # ---- run -----------------------------------------------------------------------------------
    def start(self, *, folds: int = DEFAULT_FOLDS, evaluate: bool = True, include_submitted: bool = False) -> dict:
        with self._lock:
            if self.running:
                raise AnnotateError("a retraining is already running")
            self._stop = False
            self._save({"state": "running", "stage": "prepare", "stages": ["prepare"], "started": now(), "stage_started_s": time.time(),
                        "last": self._finished()})
            self._thread = threading.Thread(target=self.run, kwargs={"folds": folds, "evaluate": evaluate, "include_submitted": include_submitted}, daemon=True)
            self._thread.start()
        return self.status()

    def stop(self) -> bool:
        self._stop = True
        p = self._proc
        if p is not None and p.poll() is None:
            p.terminate()
            return True
        return False

    def wait(self, timeout: float | None = None) -> dict:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.status()

    def _child(self, args: list[str], st: dict) -> dict:
        cmd = [sys.executable, "-m", "toolkit.cli", *args]
        env = {**os.environ, "CI": "1"}  # no progress bars in the child's output
        self._proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                                      cwd=str(package_dir().parent))
        out, err = self._proc.communicate()
        rc = self._proc.returncode
        self._proc = None
        if rc != 0 or self._stop:
            why = "stopped" if self._stop else f"exit status {rc}"
            raise AnnotateError(f"`aptk {' '.join(args)}` failed ({why}): {(err or out).strip().splitlines()[-1:] or ''}")
        return json.loads(out.strip().splitlines()[-1])

    def run(self, *, folds: int = DEFAULT_FOLDS, evaluate: bool = True, include_submitted: bool = False) -> dict:
        prev = self.ws.read_state(STATE, {"state": "idle"})
        if prev.get("state") == "running":  # written by start(): what was there before it is kept in "last"
            prev = prev.get("last", {"state": "idle"})
        expected = {**EXPECTED_S, **prev.get("durations", {})}
        st: dict = {"state": "running", "started": now(), "model_dir": str(self.model_dir), "expected": expected,
                    "durations": dict(prev.get("durations", {})), "before": None, "after": None, "error": None}
        # annotate/train-set is the set the models in use were trained on (once a retraining finished);
        # in_use_cv its cross-validated figures, carried from run to run until the models change
        in_use = self.ws.meta / "train-set"
        in_use_cv = prev.get("in_use_cv")
        try:
            next_dir, version, n = write_training_set(self.ws, self.index, include_submitted=include_submitted)
            st.update(corpus_version=version, examples=n)
            stages = (["eval-before"] if evaluate and in_use_cv is None else []) + ["train"] + (["eval-after"] if evaluate else [])
            st["stages"] = stages
            st["before"] = in_use_cv
            for stage in stages:
                st.update(stage=stage, stage_started_s=time.time())
                self._save(st)
                t0 = time.time()
                if stage == "eval-before":
                    src = in_use if in_use.is_dir() else self.ws.base
                    st["before"] = in_use_cv = self._child(["nlu", "eval", "--corpus", str(src), "--folds", str(folds), "--json", "--quiet"], st)
                elif stage == "train":
                    st["training"] = self._child(["nlu", "train", "--corpus", str(next_dir), "--out", str(self.model_dir), "--json", "--quiet"], st)
                    replace_dir(next_dir, in_use)
                    in_use_cv = None
                    if self.on_models is not None:
                        self.on_models()
                else:
                    st["after"] = in_use_cv = self._child(["nlu", "eval", "--corpus", str(in_use), "--folds", str(folds), "--json", "--quiet"], st)
                st["durations"][stage] = round(time.time() - t0, 1)
            st.update(state="done", finished=now(), train_set=str(in_use), progress=1.0)
        except Exception as e:  # noqa: BLE001 - any failure is reported on the page; the old models stay
            st.update(state="failed", finished=now(), error=str(e))
        st["in_use_cv"] = in_use_cv
        self._save(st)
        return st
