"""The closed loop drives a cycle's commands until one is stopped by a collision (a path follower does not
drive on after a turn that did not happen); the escapes of ``recovering`` run each command on its own."""

from types import SimpleNamespace

from toolkit.config import RunConfig
from toolkit.planning.controller import Command
from toolkit.planning.grid import OccupancyGrid
from toolkit.replay.closed_loop import _Episode
from toolkit.replay.compute import clock_for


class StuckTurnSim:
    """Every turn in place collides; straight moves go through."""

    clock_ns = 0

    def __init__(self):
        self.ran = []

    def advance(self, v, w, dt):
        self.ran.append((v, w))
        self.clock_ns += int(dt * 1e9)
        return not (v == 0.0 and w != 0.0)


def episode(sim):
    pipe = SimpleNamespace(grid=OccupancyGrid((0.0, 0.0, 4.0, 4.0), 0.1), bumps=[])
    return _Episode(SimpleNamespace(objects=[]), RunConfig(), sim, pipe, clock_for("measured"), None, True)


def test_the_commands_after_a_stalled_turn_are_dropped_unless_recovering():
    cmds = [Command(0.0, 1.0, 1.0), Command(0.5, 0.0, 0.6)]  # turn, then drive: the turn is stopped
    sim = StuckTurnSim()
    ep = episode(sim)
    ep.drive(cmds, stop_on_stall=True)
    assert sim.ran == [(0.0, 1.0)]  # it did not drive off in the heading it never reached
    assert ep.metrics.distance_m == 0.0
    sim2 = StuckTurnSim()
    episode(sim2).drive(cmds)  # an escape: each command on its own
    assert sim2.ran == [(0.0, 1.0), (0.5, 0.0)]
