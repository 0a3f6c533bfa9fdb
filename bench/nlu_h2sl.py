"""Generic-mode DCG on h2sl's corpora (../shared/fixtures/h2sl/, read in place), beside h2sl's own figures
on this kind of machine.

Example corpus (34): held-out root accuracy on random 80/20 splits (5-fold cross-validation, several
seeds), accuracy trained and tested on all, inference time per instruction at beam 1 and beam 4.
Manipulation corpus (134 examples of 136 files): import of every file, 5-fold held-out and train-on-all
root accuracy, phrases right given their children's true groundings, training time (wall and CPU) and
peak memory of training on all of it (in a fresh process), inference time per instruction, each beside
h2sl's figure and its target. Writes bench/results/nlu_h2sl.json.

Run: .venv/bin/python -m bench.nlu_h2sl [--seeds 3] [--skip-example] [--skip-manipulation]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from toolkit.atomic import write_json_atomic

FIXTURES = Path(__file__).resolve().parents[1] / ".." / "shared" / "fixtures" / "h2sl"
H2SL = FIXTURES / "example_corpus"
MANIPULATION = FIXTURES / "manipulation_corpus"
H2SL_REFERENCE = {"train_all_test_all_root": 1.0, "heldout_80_20_root": 0.5, "s_per_instruction_beam4": 2.1, "s_per_instruction_beam1": 0.12}
# h2sl's DCG on its 114-example navigation corpus on this kind of machine (issue 17)
H2SL_MANIPULATION_REFERENCE = {"train_seconds": 808.0, "train_peak_gb": 1.9, "s_per_instruction_median": 4.48}
TRAIN_CHILD = """
import json, resource, statistics, sys, time
from toolkit.nlu.h2sl import import_dir
from toolkit.nlu.models import evaluate, train_model
es = import_dir(sys.argv[1])
t0, c0 = time.perf_counter(), time.process_time()
model, info = train_model("symbols", es)
dt, dc = time.perf_counter() - t0, time.process_time() - c0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
acc = evaluate(model, "symbols", es)
# every phrase grounded from its children's true groundings: what the factors learned, without the
# errors a wrong lower phrase passes up
from toolkit.nlu.dcg import _sigmoid
from toolkit.nlu.models import items_for
ok = n = 0
for tree, gold, ctx in items_for("symbols", es, model.space):
    for path, p in tree.postorder():
        cands, U = model.space.candidates(p, [(tree.at(k), gold.get(k, frozenset())) for k in p.child_paths(path)], ctx)
        pr = _sigmoid(U @ model.phrase_vector(p))
        ok += frozenset(c for c, q in zip(cands, pr) if q > 0.5) == gold.get(path, frozenset())
        n += 1
ts = []
for e in es:
    ctx = model.space.context(e)
    t1 = time.perf_counter()
    model.infer(e.tree, ctx)
    ts.append(time.perf_counter() - t1)
print(json.dumps({"train_seconds": dt, "train_cpu_seconds": dc, "peak_rss_mb": peak, "root": acc["root_accuracy"],
                  "complete": acc["complete_accuracy"], "infer_median": statistics.median(ts), "infer_max": max(ts),
                  "iterations": info["iterations"], "teacher_forced": [ok, n], "examples": info["examples"], "uncovered_gold_symbols": info["uncovered_gold_symbols"]}))
"""


def manipulation(folds: int) -> dict:
    import json
    import subprocess
    from toolkit.nlu.h2sl import import_dir, is_instruction_file
    from toolkit.nlu.train import cross_validate

    files = sorted(MANIPULATION.glob("*.xml"))
    t0 = time.perf_counter()
    es = import_dir(MANIPULATION)
    import_s = time.perf_counter() - t0
    not_examples = [p.name for p in files if not is_instruction_file(p)]
    child = subprocess.run([sys.executable, "-c", TRAIN_CHILD, str(MANIPULATION)], capture_output=True, text=True, check=True)
    fresh = json.loads(child.stdout.strip().splitlines()[-1])
    # a fresh interpreter with numpy, scipy and torch imported, before any training: the baseline to subtract
    idle = subprocess.run([sys.executable, "-c", "import resource, numpy, scipy.sparse, torch; import toolkit.nlu.h2sl, toolkit.nlu.models; print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"], capture_output=True, text=True, check=True)
    cv = cross_validate(es, folds=folds, seed=0, quiet=True)
    med = fresh["infer_median"]
    ref = H2SL_MANIPULATION_REFERENCE
    return {
        "files": len(files), "examples_imported": len(es), "not_examples": not_examples, "import_seconds": round(import_s, 2),
        "symbol_kinds": sorted({s[0] for e in es for g in e.groundings.values() for s in g["symbols"]}),
        "heldout_root_accuracy": round(cv["models"]["symbols"]["root_accuracy"], 4), "folds": folds,
        "heldout_complete_accuracy": round(cv["models"]["symbols"]["complete_accuracy"], 4),
        "train_all_test_all_root_accuracy": round(fresh["root"], 4),
        "train_all_test_all_complete_accuracy": round(fresh["complete"], 4),
        "train_seconds_all": round(fresh["train_seconds"], 2), "train_cpu_seconds_all": round(fresh["train_cpu_seconds"], 2), "train_peak_rss_mb": round(fresh["peak_rss_mb"], 1),
        "idle_process_rss_mb": round(float(idle.stdout.strip()), 1),
        "train_iterations": fresh["iterations"],
        "train_all_phrases_right_given_true_children": fresh["teacher_forced"][0], "phrases": fresh["teacher_forced"][1], "uncovered_gold_symbols": fresh["uncovered_gold_symbols"],
        "s_per_instruction_median": round(med, 5), "s_per_instruction_max": round(fresh["infer_max"], 5),
        "speedup_vs_h2sl_inference": round(ref["s_per_instruction_median"] / med, 1),
        "speedup_vs_h2sl_training": round(ref["train_seconds"] / fresh["train_seconds"], 1),
        "speedup_vs_h2sl_training_cpu": round(ref["train_seconds"] / fresh["train_cpu_seconds"], 1),
        "h2sl_reference": ref,
        # issue 17: training under 60 s and 1 GB, inference at least 100x faster than h2sl's DCG
        "targets": {"train_seconds_below": 60.0, "train_peak_mb_below": 1024.0, "inference_speedup_at_least": 100.0,
                    "train_wall_met": fresh["train_seconds"] < 60.0, "train_cpu_met": fresh["train_cpu_seconds"] < 60.0,
                    "train_peak_met": fresh["peak_rss_mb"] < 1024.0, "inference_met": ref["s_per_instruction_median"] / med >= 100.0},
        "load_average_1min_at_start": round(os.getloadavg()[0], 2),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--skip-example", action="store_true")
    ap.add_argument("--skip-manipulation", action="store_true")
    args = ap.parse_args(argv)
    if not H2SL.is_dir() or not MANIPULATION.is_dir():
        print(f"h2sl corpora not found under {FIXTURES}; nothing to measure", file=sys.stderr)
        return 1
    out = Path(__file__).resolve().parent / "results" / "nlu_h2sl.json"
    prev = {}
    if out.is_file():
        import json

        prev = json.loads(out.read_text())
    result = dict(prev)
    if not args.skip_manipulation:
        m = manipulation(5)
        result["manipulation_corpus"] = m
        print(f"h2sl manipulation corpus: {m['examples_imported']} of {m['files']} files imported in {m['import_seconds']} s (not examples: {', '.join(m['not_examples'])})")
        print(f"  symbol kinds: {', '.join(m['symbol_kinds'])}")
        print(f"  5-fold held-out root accuracy {m['heldout_root_accuracy']:.1%} (complete {m['heldout_complete_accuracy']:.1%}); train on all, test on all {m['train_all_test_all_root_accuracy']:.1%} "
              f"(complete {m['train_all_test_all_complete_accuracy']:.1%}; phrases right given their children's true groundings: "
              f"{m['train_all_phrases_right_given_true_children']} of {m['phrases']})")
        t = m["targets"]
        print(f"  training on all: {m['train_seconds_all']} s wall, {m['train_cpu_seconds_all']} s CPU, peak RSS {m['train_peak_rss_mb']:.0f} MB "
              f"(a bare process with the imports: {m['idle_process_rss_mb']:.0f} MB); h2sl: 808 s, 1.9 GB on its 114-example navigation corpus: "
              f"{m['speedup_vs_h2sl_training']}x wall, {m['speedup_vs_h2sl_training_cpu']}x CPU")
        print(f"    targets < 60 s: wall {'met' if t['train_wall_met'] else 'NOT met'}, CPU {'met' if t['train_cpu_met'] else 'NOT met'}; "
              f"< 1 GB: {'met' if t['train_peak_met'] else 'NOT met'}  (1-min load average {m['load_average_1min_at_start']})")
        print(f"  inference per instruction: median {m['s_per_instruction_median'] * 1e3:.1f} ms, max {m['s_per_instruction_max'] * 1e3:.1f} ms "
              f"({m['speedup_vs_h2sl_inference']}x h2sl's 4.48 s; target 100x: {'met' if t['inference_met'] else 'NOT met'})")
    if args.skip_example:
        write_json_atomic(out, result)
        print(f"wrote {out}")
        return 0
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
    result.update({
        "instructions": len(es),
        "heldout_root_accuracy_mean": round(heldout, 4),
        "heldout_root_accuracy_per_seed": {str(k): round(v, 4) for k, v in per_seed.items()},
        "train_all_test_all_root_accuracy": all_acc,
        "train_seconds_all_34": round(train_s, 2),
        "s_per_instruction": {"beam1": round(times[1], 5), "beam4": round(times[4], 5)},
        "speedup_vs_h2sl": {"beam1": round(H2SL_REFERENCE["s_per_instruction_beam1"] / times[1], 1), "beam4": round(H2SL_REFERENCE["s_per_instruction_beam4"] / times[4], 1)},
        "h2sl_reference": H2SL_REFERENCE,
    })
    write_json_atomic(out, result)
    print(f"h2sl example corpus ({len(es)} instructions), generic-mode DCG vs h2sl:")
    print(f"  held-out root accuracy (5-fold, {args.seeds} seeds): {heldout:.1%}  (h2sl: ~50%)  per seed {result['heldout_root_accuracy_per_seed']}")
    print(f"  train on all, test on all: {all_acc:.1%}  (h2sl: 100%)")
    print(f"  inference per instruction: beam 1 {times[1] * 1e3:.1f} ms ({result['speedup_vs_h2sl']['beam1']}x h2sl), beam 4 {times[4] * 1e3:.1f} ms ({result['speedup_vs_h2sl']['beam4']}x h2sl)")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
