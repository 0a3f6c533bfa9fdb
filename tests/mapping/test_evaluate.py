import subprocess
import sys

import numpy as np

from toolkit.messages import Annotation, WorldHypothesis, WorldObject
from toolkit.mapping import MapConfig
from toolkit.mapping.evaluate import match_objects, run_map_eval, summarize, target_nll
from toolkit.mapping.oracle import drive_route, oracle_observations, turn_to

from maphelpers import rendered_frames, sim_or_skip


def test_hungarian_matching_respects_class_and_gate():
    pred = [("box", np.array([0.0, 0, 0])), ("box", np.array([1.0, 0, 0])), ("mug", np.array([5.0, 0, 0]))]
    truth = [("box", np.array([1.1, 0, 0])), ("box", np.array([0.1, 0, 0])), ("ball", np.array([5.0, 0, 0]))]
    m = sorted(match_objects(pred, truth))
    assert [(i, j) for i, j, _ in m] == [(0, 1), (1, 0)]
    assert all(abs(d - 0.1) < 1e-9 for _, _, d in m)


def test_target_nll_is_lower_when_particles_agree_with_the_truth():
    bounds = (0, 0, 8, 8)
    good = WorldHypothesis((WorldObject("a", "ball", (2.0, 2.0, 0.1)),), weight=1.0)
    bad = WorldHypothesis((WorldObject("a", "ball", (6.0, 6.0, 0.1)),), weight=1.0)
    empty = WorldHypothesis((), weight=1.0)
    n_good = target_nll([good], "ball", (2.05, 2.0), bounds)
    n_empty = target_nll([empty], "ball", (2.05, 2.0), bounds)
    n_bad = target_nll([bad], "ball", (2.05, 2.0), bounds)
    assert n_good < n_empty < n_bad
    assert abs(n_empty - np.log(64.0)) < 1e-9


def test_map_eval_on_rendered_frames_scores_the_map():
    world, renderer, k, cam_of = sim_or_skip()
    start = (world.robot_start.x, world.robot_start.y, world.robot_start.yaw)
    poses = drive_route(start, world.route)
    poses += turn_to(poses[-1], world.object("ball_1").position[:2])
    frames, results = [], {}
    for f, rr in rendered_frames(world, renderer, k, cam_of, poses):
        frames.append(f)
        results[f.index] = rr
    rng = np.random.default_rng(0)

    def detect_and_lift(frame, detectors):
        classes = {d.removeprefix("oracle_") for d in detectors}
        return oracle_observations(world, frame, results[frame.index], classes, rng)

    anns = (Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box"))
    schedule = [(0, "retrieve the ball inside the box", anns, ("oracle_ball", "oracle_box"), ("ball", "box"), "ball_1")]
    cfg = MapConfig(particles=10, bounds=world.bounds, sensing_range=world.sensing_range)
    smap, st = run_map_eval(frames, detect_and_lift, world, schedule, config=cfg, seed=0)
    r = summarize(smap, st, {"ball", "box"})
    assert r["frames"] == len(frames)
    o = r["objects"]
    assert o["truth"] == 4 and o["precision"] == 1.0 and o["recall"] == 1.0  # three boxes and the ball
    assert r["position_rmse_m"] < 0.15
    assert r["relations"]["correct"] >= 1  # the ball inside its box
    assert r["trajectory"]["rmse_m"] < 0.05  # frames carry true poses here
    nll = r["target"]["nll_per_frame"]
    assert len(nll) == len(frames) and nll[-1] < nll[0] - 2.0  # the hypothesis sharpens
    assert r["timing"]["map_update_mean_s"] > 0


def test_cli_reports_a_missing_dataset_without_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "toolkit", "map", "eval", str(tmp_path / "nope")], capture_output=True, text=True)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "aptk: error:" in p.stderr
