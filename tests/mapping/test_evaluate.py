import subprocess
import sys

import numpy as np

from toolkit.config import RunConfig
from toolkit.messages import WorldHypothesis, WorldObject
from toolkit.mapping import MapConfig
from toolkit.mapping.evaluate import match_objects, run_map_eval, summarize, target_nll
from toolkit.mapping.oracle import TruthBank, TruthLifter, drive_route, turn_to
from toolkit.mapping.semantic_map import SemanticMap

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


class KeywordGrounder:
    """The paper's first command as the language models ground it (the map test needs no trained models)."""

    def ground(self, text=None, tree=None):
        from types import SimpleNamespace

        from toolkit.messages import Annotation

        anns = (Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box"))
        return SimpleNamespace(text=text, detectors=("ball", "box"), annotations=anns)

    def behaviors(self, grounding, world):
        return []


def test_map_eval_drives_the_pipeline_on_rendered_frames_and_scores_the_map():
    from toolkit.classes import CLASS_NAMES
    from toolkit.pipeline.core import Pipeline
    from toolkit.pipeline.policies import NullPolicy

    world, renderer, k, cam_of = sim_or_skip()
    start = (world.robot_start.x, world.robot_start.y, world.robot_start.yaw)
    poses = drive_route(start, world.route)
    poses += turn_to(poses[-1], world.object("ball_1").position[:2])
    bank = TruthBank.per_class(CLASS_NAMES, min_pixels=40)
    frames = []
    for f, _ in rendered_frames(world, renderer, k, cam_of, poses):
        bank.register(f)
        frames.append(f)
    cfg = MapConfig(particles=10, bounds=world.bounds, sensing_range=world.sensing_range)
    smap = SemanticMap(cfg, np.random.default_rng(0))
    pipe = Pipeline(RunConfig(particles=10), world.bounds, grounder=KeywordGrounder(), bank=bank,
                    lifter=TruthLifter(world, np.random.default_rng(0)), semantic_map=smap, policy=NullPolicy(),
                    warm_up=False)
    # the instruction at the second frame: the first is not mapped
    st = run_map_eval(frames, pipe, smap, world, [(frames[1].stamp_ns, "retrieve the ball inside the box", "ball_1")])
    assert st.skipped == 1 and bank.calls and all(c == ("ball", "box") for c in bank.calls)
    r = summarize(smap, st, {"ball", "box"})
    assert r["frames"] == len(frames) - 1 and r["skipped_frames"] == 1
    o = r["objects"]
    assert o["truth"] == 4 and o["precision"] == 1.0 and o["recall"] == 1.0  # three boxes and the ball
    assert r["position_rmse_m"] < 0.15
    assert r["relations"]["correct"] >= 1  # the ball inside its box
    assert r["trajectory"]["rmse_m"] < 0.05  # frames carry true poses here
    nll = r["target"]["nll_per_frame"]
    assert len(nll) == len(frames) - 1 and nll[-1] < nll[0] - 2.0  # the hypothesis sharpens
    assert r["timing"]["map_update_mean_s"] > 0


def test_map_eval_reanalysis_runs_only_the_new_detectors_as_the_pipeline_does():
    from toolkit.pipeline.core import Pipeline
    from toolkit.pipeline.policies import NullPolicy

    from maphelpers import make_frame

    bank = TruthBank.per_class(("ball", "box", "mug"))

    class TwoCommands(KeywordGrounder):
        def ground(self, text=None, tree=None):
            g = super().ground(text)
            return g if "ball" in text else type(g)(text=text, detectors=("mug",), annotations=())

    smap = SemanticMap(MapConfig(particles=2, bounds=(0, 0, 8, 8)), np.random.default_rng(0))
    pipe = Pipeline(RunConfig(particles=2), (0, 0, 8, 8), grounder=TwoCommands(), bank=bank,
                    lifter=TruthLifter(None, np.random.default_rng(0)), semantic_map=smap, policy=NullPolicy(),
                    warm_up=False)
    frames = [make_frame(1.0 + 0.1 * i, 1.0, 0.0, i * 10**8, index=i) for i in range(12)]
    st = run_map_eval(frames, pipe, smap, None, [(0, "retrieve the ball inside the box", None), (6 * 10**8, "go to the mug", None)])
    assert st.reanalysis_s > 0 and st.skipped == 0
    # the second command's re-analysis of the stored keyframes ran the mug detector alone
    reanalysis = bank.calls[6:-6]
    assert reanalysis and all(c == ("mug",) for c in reanalysis)
    assert bank.calls[-1] == ("mug",) and bank.calls[0] == ("ball", "box")


def test_cli_reports_a_missing_dataset_without_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "toolkit", "map", "eval", str(tmp_path / "nope")], capture_output=True, text=True)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "aptk: error:" in p.stderr
