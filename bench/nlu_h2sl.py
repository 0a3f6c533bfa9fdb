"""Generic-mode DCG on h2sl's example corpus (../shared/fixtures/h2sl/example_corpus, read in place):
held-out root accuracy on random 80/20 splits (5-fold cross-validation, several seeds), accuracy when
trained and tested on all 34, and inference time per instruction at beam 1 and beam 4, beside h2sl's
own figures on this kind of machine. Writes bench/results/nlu_h2sl.json.

Run: .venv/bin/python -m bench.nlu_h2sl [--seeds 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from toolkit.atomic import write_json_atomic

H2SL = Path(__file__).resolve().parents[1] / ".." / "shared" / "fixtures" / "h2sl" / "example_corpus"
H2SL_REFERENCE = {"train_all_test_all_root": 1.0, "heldout_80_20_root": 0.5, "s_per_instruction_beam4": 2.1, "s_per_instruction_beam1": 0.12}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args(argv)
    if not H2SL.is_dir():
        print(f"h2sl example corpus not found at {H2SL}; nothing to measure", file=sys.stderr)
        return 1
    from toolkit.nlu.h2sl import import_dir
    from toolkit.nlu.models import evaluate, train_model
    from toolkit.nlu.train import cross_validate

    es = import_dir(H2SL)
    per_seed = {}
    for seed in range(args.seeds):
        r = cross_validate(es, folds=5, seed=seed, quiet=True)
        per_seed[seed] = r["models"]["symbols"]["root_accuracy"]
    t0 = time.perf_counter()
    model, info = train_model("symbols", es)
    train_s = time.perf_counter() - t0
    all_acc = evaluate(model, "symbols", es)["root_accuracy"]
    times = {}
    for beam in (1, 4):
        ts = []
        for e in es:
            ctx = model.space.context(e)
            t0 = time.perf_counter()
            model.infer(e.tree, ctx, beam=beam)
            ts.append(time.perf_counter() - t0)
        times[beam] = statistics.median(ts)
    heldout = statistics.mean(per_seed.values())
    result = {
        "instructions": len(es),
        "heldout_root_accuracy_mean": round(heldout, 4),
        "heldout_root_accuracy_per_seed": {str(k): round(v, 4) for k, v in per_seed.items()},
        "train_all_test_all_root_accuracy": all_acc,
        "train_seconds_all_34": round(train_s, 2),
        "s_per_instruction": {"beam1": round(times[1], 5), "beam4": round(times[4], 5)},
        "speedup_vs_h2sl": {"beam1": round(H2SL_REFERENCE["s_per_instruction_beam1"] / times[1], 1), "beam4": round(H2SL_REFERENCE["s_per_instruction_beam4"] / times[4], 1)},
        "h2sl_reference": H2SL_REFERENCE,
    }
    out = Path(__file__).resolve().parent / "results" / "nlu_h2sl.json"
    write_json_atomic(out, result)
    print(f"h2sl example corpus ({len(es)} instructions), generic-mode DCG vs h2sl:")
    print(f"  held-out root accuracy (5-fold, {args.seeds} seeds): {heldout:.1%}  (h2sl: ~50%)  per seed {result['heldout_root_accuracy_per_seed']}")
    print(f"  train on all, test on all: {all_acc:.1%}  (h2sl: 100%)")
    print(f"  inference per instruction: beam 1 {times[1] * 1e3:.1f} ms ({result['speedup_vs_h2sl']['beam1']}x h2sl), beam 4 {times[4] * 1e3:.1f} ms ({result['speedup_vs_h2sl']['beam4']}x h2sl)")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
