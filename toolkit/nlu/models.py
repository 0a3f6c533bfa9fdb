"""The three grounding models (perception, annotation, behavior): training, evaluation and storage.

A model is a ``LogLinearModel`` over its symbol space, stored as ``<name>.safetensors`` (the weights)
plus ``<name>.json`` (phrase features, symbol features, corpus version, training figures and the
command that trained it). No pickle.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ..atomic import atomic_path, write_json_atomic
from ..integrity import check_finite, sha256_bytes, verify_bytes
from ..classes import BEHAVIOR_TYPES
from ..errors import ModelError, OutputError
from .corpus import CORPUS_DIR, Entry, context_world
from .dcg import LogLinearModel, fit, scrape
from .spaces import AnnotationSpace, BehaviorSpace, PerceptionSpace, WorldContext
from ..resources import NLU_MODELS_DIR

FORMAT = "aptk-dcg/1"
MODEL_NAMES = ("perception", "annotation", "behavior")
DEFAULT_DIR = NLU_MODELS_DIR
SPACES = {"perception": PerceptionSpace, "annotation": AnnotationSpace, "behavior": BehaviorSpace}
DEFAULT_L2 = {"perception": 0.05, "annotation": 0.05, "behavior": 0.05, "symbols": 0.05}
DEFAULT_UNKNOWN_WEIGHT = {"perception": 0.2, "annotation": 0.2, "behavior": 0.0, "symbols": 0.3}

_WC_CACHE: dict[Any, WorldContext] = {}


def world_context(entry: Entry) -> WorldContext:
    wc = _WC_CACHE.get(entry.context)
    if wc is None:
        wc = _WC_CACHE[entry.context] = WorldContext(context_world(entry.context))
    return wc


def space_for(name: str, generic_meta: dict | None = None):
    if name in SPACES:
        return SPACES[name]()
    from .generic import GenericSpace

    return GenericSpace(generic_meta)


def items_for(name: str, entries: Iterable[Entry], space=None) -> list[tuple]:
    layer = "symbols" if name == "symbols" else name
    out = []
    for e in entries:
        if layer not in e.layers():
            continue
        if name == "behavior":
            ctx = world_context(e)
        elif name == "symbols":
            ctx = space.context(e)
        else:
            ctx = None
        out.append((e.tree, e.layer(layer), ctx))
    return out


def train_model(name: str, entries: Sequence[Entry], *, l2: float | None = None, max_iter: int = 300,
                unknown_weight: float | None = None) -> tuple[LogLinearModel, dict]:
    space = space_for(name)
    t0 = time.perf_counter()
    if name == "symbols":
        space.learn(entries)
    items = items_for(name, entries, space)
    if not items:
        raise ModelError(f"no entries with a '{name}' layer to train the {name} model on")
    uw = DEFAULT_UNKNOWN_WEIGHT.get(name, 0.2) if unknown_weight is None else unknown_weight
    ts = scrape(space, items, unknown_weight=uw)
    model, info = fit(space, ts, l2=DEFAULT_L2.get(name, 0.05) if l2 is None else l2, max_iter=max_iter)
    info["train_seconds"] = time.perf_counter() - t0
    info["unknown_word_weight"] = uw
    info["entries"] = len(items)
    return model, info


def root_prediction(name: str, res: dict) -> frozenset:
    """The root grounding a model predicts; for behavior, the single most probable behavior."""
    root = res["0"][0]
    if name == "behavior":
        best, bp = None, -1.0
        for c, p in zip(root.candidates, root.probs):
            if c[0] in BEHAVIOR_TYPES and p > bp:
                best, bp = c, p
        return frozenset([best]) if best else frozenset()
    return root.grounding


def evaluate(model: LogLinearModel, name: str, entries: Sequence[Entry], *, beam: int = 1) -> dict:
    """Root accuracy (root grounding exactly right) and complete accuracy (every phrase right)."""
    items = items_for(name, entries, model.space)
    root_ok = complete_ok = 0
    for tree, gold, ctx in items:
        res = model.infer(tree, ctx, beam=beam)
        pred_root = root_prediction(name, res)
        gold_root = gold.get("0", frozenset())
        if name == "behavior":
            gold_root = frozenset(s for s in gold_root if s[0] in BEHAVIOR_TYPES)
        r = pred_root == gold_root
        root_ok += r
        complete_ok += r and all(res[p][0].grounding == gold.get(p, frozenset()) for p in res if p != "0")
    n = len(items)
    return {"n": n, "root_accuracy": root_ok / n if n else 0.0, "complete_accuracy": complete_ok / n if n else 0.0}


def corpus_version(entries: Sequence[Entry]) -> str:
    h = hashlib.sha256()
    for e in sorted(entries, key=lambda e: e.id):
        h.update(json.dumps(e.to_json(), sort_keys=True).encode())
    return h.hexdigest()[:16]


def save_model(model: LogLinearModel, name: str, out_dir: Path, meta: dict) -> None:
    from safetensors.numpy import save as st_save

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    W = model.W.astype(np.float32)
    check_finite(W, f"the {name} model being saved")
    data = st_save({"W": W}, metadata={"format": FORMAT, "model": name})
    with atomic_path(out_dir / f"{name}.safetensors") as tmp:
        Path(tmp).write_bytes(data)
    doc = {
        "format": FORMAT,
        "model": name,
        "sha256": sha256_bytes(data),  # of NAME.safetensors, checked on load
        "space": model.space.name,
        "phrase_features": model.phrase_vocab,
        "symbol_features": model.space.feature_names(),
        **(model.space.meta() if hasattr(model.space, "meta") else {}),
        **meta,
    }
    write_json_atomic(out_dir / f"{name}.json", doc, indent=1)


def load_model(name: str, model_dir: str | Path | None = None) -> tuple[LogLinearModel, dict]:
    from safetensors.numpy import load as st_load

    d = Path(model_dir) if model_dir else DEFAULT_DIR
    jpath, wpath = d / f"{name}.json", d / f"{name}.safetensors"
    if not jpath.is_file() or not wpath.is_file():
        raise ModelError(f"no trained {name} model in {d} (need {jpath.name} and {wpath.name}); train with 'aptk nlu train --out {d}'")
    try:
        meta = json.loads(jpath.read_text(encoding="utf-8"))
        data = wpath.read_bytes()
    except (OSError, ValueError) as e:
        raise ModelError(f"{d}: cannot read the {name} model: {e}") from None
    if not isinstance(meta, dict):
        raise ModelError(f"{jpath}: expected a JSON object; retrain with 'aptk nlu train'")
    verify_bytes(data, meta.get("sha256"), wpath, retrain=f"retrain with 'aptk nlu train --out {d}'")
    try:
        W = st_load(data)["W"]
    except Exception as e:  # noqa: BLE001 - any corruption is a model error
        raise ModelError(f"{wpath}: cannot read the {name} weights: {e}") from None
    check_finite(W, str(wpath))
    for key in ("phrase_features", "symbol_features"):
        if not isinstance(meta.get(key), list):
            raise ModelError(f"{jpath}: '{key}' is missing or not a list; retrain with 'aptk nlu train'")
    if meta.get("format") != FORMAT:
        raise ModelError(f"{jpath}: format {meta.get('format')!r}, expected {FORMAT!r}; retrain with 'aptk nlu train'")
    space = space_for(meta.get("space", name), meta)
    if list(space.feature_names()) != list(meta["symbol_features"]):
        raise ModelError(f"{jpath}: its symbol features differ from this version's {name} space; retrain with 'aptk nlu train'")
    if W.shape != (len(meta["phrase_features"]), len(meta["symbol_features"])):
        raise ModelError(f"{wpath}: weights of shape {W.shape} do not match {jpath.name}")
    return LogLinearModel(space, meta["phrase_features"], W), meta


MODEL_FILES = {f"{n}.{ext}" for n in (*MODEL_NAMES, "symbols") for ext in ("json", "safetensors")} | {"parser.json"}


@contextmanager
def model_set(out_dir: str | Path):
    """Yield a temporary folder for a whole set of models; on success it replaces ``out_dir`` whole,
    so an interrupted training never leaves new and old models mixed. A folder that holds anything
    but model files is refused (nothing of a user's is deleted)."""
    out_dir = Path(out_dir)
    if out_dir.exists():
        if not out_dir.is_dir():
            raise OutputError(f"--out {out_dir} exists and is not a folder")
        other = sorted(p.name for p in out_dir.iterdir() if p.name not in MODEL_FILES)
        if other:
            raise OutputError(f"--out {out_dir} holds files that are not models ({', '.join(other[:5])}); "
                              f"the model folder is replaced whole, so choose an empty or a model folder")
    with atomic_path(out_dir, is_dir=True) as tmp:
        yield Path(tmp)


def command_line() -> str:
    return " ".join(["aptk", *sys.argv[1:]]) if sys.argv and sys.argv[0].endswith("aptk") else " ".join(sys.argv)


def default_corpus_entries() -> list[Entry]:
    from .corpus import BASE_DIR, load_corpus

    return load_corpus(BASE_DIR)


__all__ = ["MODEL_NAMES", "train_model", "evaluate", "save_model", "load_model", "corpus_version", "CORPUS_DIR"]
