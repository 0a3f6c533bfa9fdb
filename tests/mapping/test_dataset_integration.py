"""A recorded simulator run, ingested, read back with Dataset and mapped: the contracts end to end."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


ROOT = Path(__file__).resolve().parents[2]


def _aptk(*args, timeout=240):
    return subprocess.run([sys.executable, "-m", "toolkit", *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    try:
        from toolkit.dataset import Dataset  # noqa: F401
        from toolkit.sim import record  # noqa: F401
    except ImportError as e:
        pytest.skip(f"simulator recorder or dataset reader not available: {e}")
    d = tmp_path_factory.mktemp("mapds")
    r = _aptk("sim", "record", "--world", "indoor-controlled", "--out", str(d / "run.bag"), "--camera-hz", "4",
              "--max-frames", "40", "--quiet")
    assert r.returncode == 0, r.stderr
    r = _aptk("ingest", str(d / "run.bag"), "--out", str(d / "ds"), "--quiet")
    assert r.returncode == 0, r.stderr
    return d / "ds"


def test_mapping_a_recorded_dataset_with_ground_truth_boxes(dataset):
    from toolkit.classes import CLASS_NAMES
    from toolkit.config import RunConfig
    from toolkit.dataset import Dataset
    from toolkit.mapping import MapConfig
    from toolkit.mapping.evaluate import run_map_eval, summarize
    from toolkit.mapping.oracle import RegisteringDataset, TruthBank
    from toolkit.mapping.semantic_map import SemanticMap
    from toolkit.perception.lift import Lifter
    from toolkit.pipeline.core import Pipeline
    from toolkit.pipeline.policies import NullPolicy

    from test_evaluate import KeywordGrounder

    ds = Dataset.open(dataset)
    world = ds.world()
    assert world is not None and world.name == "indoor-controlled"
    # the recorded /sim/ground_truth boxes stand in for detectors; the real Lifter lifts them
    bank = TruthBank.per_class(CLASS_NAMES, min_pixels=40)
    cfg = MapConfig(particles=10, bounds=world.bounds, sensing_range=world.sensing_range)
    smap = SemanticMap(cfg, np.random.default_rng(0))
    pipe = Pipeline(RunConfig(particles=10), world.bounds, grounder=KeywordGrounder(), bank=bank,
                    lifter=Lifter(max_range=world.sensing_range), semantic_map=smap, policy=NullPolicy(), warm_up=False)
    st = run_map_eval(RegisteringDataset(ds, bank).frames(), pipe, smap, world, [(0, "retrieve the ball inside the box", "ball_1")])
    r = summarize(smap, st, {"ball", "box"})
    assert r["frames"] == len(ds)
    assert r["trajectory"]["frames"] == len(ds) and r["trajectory"]["rmse_m"] < 0.1
    o = r["objects"]
    assert o["observed_truth"] >= 2 and o["recall_observed"] >= 0.5 and o["precision"] >= 0.5
    assert len(smap.keyframes) >= 5
    assert all(np.isfinite(r["target"]["nll_per_frame"]))


@pytest.mark.slow  # the trained bank over the dataset in a child process: 17-30 s here
def test_map_eval_cli(dataset):
    if not (ROOT / "models" / "detectors" / "bank.yaml").is_file() or not (ROOT / "models" / "nlu").is_dir():
        pytest.skip("trained detectors (models/detectors/bank.yaml) or language models (models/nlu) not built yet")
    r = _aptk("map", "eval", str(dataset), "--mode", "ap", "--json", "--particles", "5", "--max-frames", "15", timeout=400)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["mode"] == "ap" and out["frames"] > 0 and "ball" in out["mapped_classes"]
    assert len(out["target"]["nll_per_frame"]) > 0


def test_map_eval_cli_with_recorded_truth_boxes(dataset):
    if not (ROOT / "models" / "nlu").is_dir():
        pytest.skip("language models (models/nlu) not built yet")
    from toolkit.mapping.run import evaluate_dataset

    runs = {mode: evaluate_dataset(dataset, mode=mode, particles=5, detections="truth", quiet=True) for mode in ("ap", "ep")}
    json.dumps(runs)  # what --json prints
    ap, ep = runs["ap"], runs["ep"]
    assert {"ball", "box"} <= set(ap["mapped_classes"]) and len(ep["mapped_classes"]) == 20
    assert ep["objects"]["predicted"] > ap["objects"]["predicted"]  # EP maps everything it sees
    assert ep["timing"]["reanalysis_s"] == 0.0  # EP ran every detector from the start
    assert ap["objects"]["recall_observed"] >= 0.5
    nll = [v for v in ap["target"]["nll_per_frame"] if v is not None]
    assert nll and ap["target"]["segments"][0]["id"] == "ball_1"
    r = _aptk("map", "eval", str(dataset), "--detections", "truth", "--max-frames", "3")
    assert r.returncode == 0 and "objects    precision" in r.stdout
