"""Free-form language: accuracy of the trained models on the held-out set of instructions as people type
them (corpus/heldout/freeform.txt, never trained on) -- detector set, relation set and behavior type, and
how many answers are empty although the words name a known class -- and the parser's bounded work on
unknown words (instructions of up to 50 words, 30 of them unknown), beside the earlier strategy of
re-parsing once per unknown word and tag. Writes bench/results/nlu_freeform.json.

Run: .venv/bin/python -m bench.nlu_freeform [--models DIR] [--no-baseline]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic

TARGETS = {"detectors": 0.95, "relations": 0.95, "behavior_type": 0.95, "parse_seconds_max_50_words": 1.0}
ISSUE_BEFORE = {"unknown_30_words_s": 36.0}  # issue 13: the per-word, per-tag retries


def long_instructions(rng: np.random.Generator, vocab: list[str]) -> list[str]:
    """Instructions of 10-50 words, a mix of known and unknown words (up to 30 unknown)."""
    out = []
    for n in (10, 20, 30, 40, 50):
        for unk in (0, min(n, 15), min(n, 30)):
            words = [vocab[int(rng.integers(len(vocab)))] for _ in range(n - unk)]
            words += [f"zq{int(rng.integers(10**6))}x" for _ in range(unk)]
            rng.shuffle(words)
            out.append(" ".join(["get", "the", *words, "ball"][:max(n, 4)]))
    out.append("retrieve the " + " ".join(f"blorf{i}" for i in range(30)) + " ball inside the box")
    return out


def retry_baseline(parser, text: str, budget_s: float) -> float:
    """The earlier search on the same grammar: one chart per (unknown word, tag) when the guess fails."""
    from toolkit.nlu.build import tokenize
    from toolkit.nlu.parser import UNK, guess_tag

    words = tokenize(text)
    g = parser.grammar
    t0 = time.perf_counter()
    lat = [dict(g.lex.get(w, {})) if w in parser.vocab else dict(g.lex.get(UNK.format(guess_tag(w, parser.tags)), {})) for w in words]
    tree, _ = g.parse(words, lat)
    if tree is None:
        for i, w in enumerate(words):
            if w in parser.vocab:
                continue
            for tag in sorted(parser.tags):
                alt = list(lat)
                alt[i] = dict(g.lex.get(UNK.format(tag), {}))
                g.parse(words, alt)
                if time.perf_counter() - t0 > budget_s:
                    return time.perf_counter() - t0
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default=None)
    ap.add_argument("--no-baseline", action="store_true", help="skip the slow per-word retry baseline")
    args = ap.parse_args(argv)
    from toolkit.nlu.grounder import Grounder
    from toolkit.nlu.heldout import accuracy, read_heldout

    grounder = Grounder.load(args.models)
    items = read_heldout()
    t0 = time.perf_counter()
    acc = accuracy(grounder, items)
    ground_ms = (time.perf_counter() - t0) / len(items) * 1e3

    rng = np.random.default_rng(0)
    parser = grounder.parser
    texts = long_instructions(rng, sorted(parser.vocab))
    times = []
    for t in texts:
        t1 = time.perf_counter()
        parser.parse(t)
        times.append(time.perf_counter() - t1)
    worst = texts[int(np.argmax(times))]
    base = None
    if not args.no_baseline:
        base = retry_baseline(parser, texts[-1], budget_s=120.0)
    result = {
        "heldout": {k: (round(v, 4) if isinstance(v, float) else v) for k, v in acc.items()},
        "ground_ms_per_instruction": round(ground_ms, 2),
        "parser": {
            "instructions": len(texts), "max_words": max(len(t.split()) for t in texts),
            "seconds_max": round(max(times), 4), "seconds_median": round(statistics.median(times), 4),
            "worst": worst,
            "unknown_30_words_seconds": round(times[-1], 4),
            "retry_baseline_same_grammar_seconds": None if base is None else round(base, 2),
            "speedup_vs_retry_baseline": None if base is None else round(base / max(times[-1], 1e-9), 1),
        },
        "issue_before": ISSUE_BEFORE,
        "targets": TARGETS,
    }
    out = Path(__file__).resolve().parent / "results" / "nlu_freeform.json"
    write_json_atomic(out, result)
    a = result["heldout"]
    print(f"free-form held-out set ({a['n']} instructions, never trained on):")
    print(f"  detectors {a['detectors']:.1%}, relations {a['relations']:.1%}, behavior type {a['behavior_type']:.1%} (targets 95% each); "
          f"behavior target in a world where the words hold {a['behavior_target']:.1%}; all four {a['all']:.1%}")
    print(f"  empty answers although a known class is named: {a['empty_answers_naming_a_class']}")
    print(f"  grounding {ground_ms:.1f} ms per instruction")
    for f in acc["failures"]:
        print(f"  miss: {f['text']!r}: {f['detectors']} {f['relations']} {f['behavior']}; expected {f['expected']}")
    p = result["parser"]
    print(f"parser on {p['instructions']} instructions of up to {p['max_words']} words (up to 30 unknown): max {p['seconds_max'] * 1e3:.0f} ms, median {p['seconds_median'] * 1e3:.0f} ms (target < 1 s)")
    if base is not None:
        print(f"  30 unknown words: {times[-1] * 1e3:.0f} ms; re-parsing per word and tag on the same grammar: {base:.1f} s ({p['speedup_vs_retry_baseline']}x); issue 13 measured 36 s before")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
