"""The issue's scenario on the indoor world: look into the first box (no ball), then see the ball's box."""

import numpy as np

from toolkit.messages import Annotation
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.oracle import drive_route, oracle_observations, turn_to

from maphelpers import rendered_frames, sim_or_skip

ANNOTATIONS = [Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box")]
CLASSES = {"ball", "box"}


def _ball_mass_in(hyps, box_xy, radius=0.4):
    """Posterior mass of 'the ball is hypothesized in the box at box_xy'."""
    return sum(h.weight for h in hyps if any(o.class_name == "ball" and o.is_predicted
                                              and np.linalg.norm(np.subtract(o.position[:2], box_xy)) < radius for o in h.objects))


def test_looking_into_the_empty_box_then_finding_the_ball():
    world, renderer, k, cam_of = sim_or_skip()
    near = np.array(world.object("box_near").position[:2])
    ball = np.array(world.object("ball_1").position)
    start = (world.robot_start.x, world.robot_start.y, world.robot_start.yaw)
    # approach the nearer box, look into it from 1.6 m for a few cycles, then follow the world's route
    d = (near - start[:2]) / np.linalg.norm(near - start[:2])
    poses = drive_route(start, [tuple(near - 1.6 * d)])
    poses += turn_to(poses[-1], near)
    poses += [poses[-1]] * 3
    n_look = len(poses) - 1
    poses += drive_route(poses[-1], world.route)
    poses += turn_to(poses[-1], ball[:2])

    m = SemanticMap(MapConfig(particles=10, bounds=world.bounds, sensing_range=world.sensing_range), np.random.default_rng(0))
    m.annotate(ANNOTATIONS)
    rng = np.random.default_rng(1)
    before = after_look = None
    for i, (f, rr) in enumerate(rendered_frames(world, renderer, k, cam_of, poses)):
        m.predict(f.base_pose, f.stamp_ns)
        m.observe(f, oracle_observations(world, f, rr, CLASSES, rng), CLASSES)
        if i == 0:
            before = _ball_mass_in(m.hypotheses(), near)
        if i == n_look:
            after_look = _ball_mass_in(m.hypotheses(), near)
    assert before > 0.1  # from the first frame, some particles put the ball in the box they see
    assert after_look is not None and after_look < 0.02  # refuted by looking in and seeing no ball
    best = m.best()
    balls = [o for o in best.objects if o.class_name == "ball"]
    assert balls and min(np.linalg.norm(np.subtract(o.position, ball)) for o in balls) < 0.3
