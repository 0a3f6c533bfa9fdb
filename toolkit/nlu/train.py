"""Training all models (the three DCGs and the parser) and cross-validating them, folds grouped by base
instruction so augmented variants of a held-out instruction never appear in its training fold."""

from __future__ import annotations

import datetime as _dt
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..progress import progress_bar
from .augment import augment
from .corpus import Entry
from .models import MODEL_NAMES, command_line, corpus_version, evaluate, model_set, save_model, train_model
from .parser import Parser

DEFAULT_PER_ENTRY = 8


def model_names_for(entries: Sequence[Entry]) -> tuple[str, ...]:
    layers = set().union(*(e.layers() for e in entries)) if entries else set()
    if "symbols" in layers:
        return ("symbols",)
    return tuple(n for n in MODEL_NAMES if n in layers)


def train_all(base: Sequence[Entry], out_dir: str | Path, *, per_entry: int = DEFAULT_PER_ENTRY, seed: int = 0, quiet: bool = False) -> dict:
    """Augment, train every model the corpus has layers for, induce the parser; save all; return figures."""
    t0 = time.perf_counter()
    names = model_names_for(base)
    data = augment(list(base), per_entry=per_entry, seed=seed) if names != ("symbols",) else list(base)
    version = corpus_version(base)
    meta_common = {
        "corpus_version": version, "corpus_entries": len(base), "training_entries": len(data),
        "augment": {"per_entry": per_entry, "seed": seed} if names != ("symbols",) else None,
        "command": command_line(), "trained_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
    report: dict = {"models": {}}
    with progress_bar("training", total=len(names) + 1, quiet=quiet, unit="model") as advance, model_set(out_dir) as tmp_dir:
        for name in names:  # into a temporary folder that replaces out_dir whole once every model is in
            model, info = train_model(name, data)
            save_model(model, name, tmp_dir, {**meta_common, "training": info})
            report["models"][name] = info
            advance(1, model=name)
        # the grammar is read off the augmented trees too: the ways of wrapping a command that
        # augmentation adds are ways people say it, and the parser should cover them
        parser = Parser.induce(e.tree for e in data)
        parser.save(tmp_dir / "parser.json", {k: v for k, v in meta_common.items() if k != "augment"})
        advance(1, model="parser")
    report["train_seconds_total"] = time.perf_counter() - t0
    report["corpus_version"] = version
    report["training_entries"] = len(data)
    return report


def folds_by_base(base: Sequence[Entry], k: int, seed: int) -> list[list[str]]:
    ids = sorted({e.base_id for e in base})
    rng = np.random.default_rng(seed)
    rng.shuffle(ids)
    return [ids[i::k] for i in range(k)]


def cross_validate(base: Sequence[Entry], *, folds: int = 5, per_entry: int = DEFAULT_PER_ENTRY, seed: int = 0, quiet: bool = False, beam: int = 1) -> dict:
    """Root and complete accuracy per model on held-out base instructions, and parser exact-match accuracy."""
    names = model_names_for(base)
    parts = folds_by_base(base, folds, seed)
    totals = {n: {"root": 0, "complete": 0, "n": 0} for n in names}
    parse_ok = parse_n = 0
    t0 = time.perf_counter()
    with progress_bar("cross-validation", total=folds, quiet=quiet, unit="fold") as advance:
        for held in parts:
            hs = set(held)
            train_base = [e for e in base if e.base_id not in hs]
            test = [e for e in base if e.base_id in hs and e.origin.get("kind") != "augmented"]
            data = augment(train_base, per_entry=per_entry, seed=seed) if names != ("symbols",) else train_base
            for name in names:
                model, _info = train_model(name, data)
                r = evaluate(model, name, test, beam=beam)
                totals[name]["root"] += round(r["root_accuracy"] * r["n"])
                totals[name]["complete"] += round(r["complete_accuracy"] * r["n"])
                totals[name]["n"] += r["n"]
            parser = Parser.induce(e.tree for e in data)
            for e in test:
                parse_n += 1
                parse_ok += parser.parse(e.text).tree == e.tree
            advance(1)
    out = {
        "folds": folds, "seed": seed, "grouped_by": "base instruction", "augment_per_entry": per_entry if names != ("symbols",) else 0,
        "models": {
            n: {"root_accuracy": t["root"] / t["n"], "complete_accuracy": t["complete"] / t["n"], "held_out": t["n"]}
            for n, t in totals.items() if t["n"]
        },
        "parser_exact_match": parse_ok / parse_n if parse_n else None,
        "seconds": time.perf_counter() - t0,
    }
    return out
