"""Ground-truth detections for the closed-loop benchmarks (``--oracle``): an ablation that measures the
rest of the pipeline (mapping, language, policy, executive) apart from the trained detectors.

The oracle bank is ``toolkit.mapping.oracle.TruthBank`` (the one ``aptk map eval --detections truth``
and the tests use) standing in for the trained bank: its detectors' names and costs, so AP still runs
only the instruction's detectors, reporting what the renderer says is visible.
"""

from __future__ import annotations

from toolkit.mapping.oracle import RegisteringSim, TruthBank


def oracle_run_kwargs(world, config):
    """``run_closed_loop`` keyword arguments for an oracle-perception run of ``world``."""
    from toolkit.perception.bank import DetectorBank
    from toolkit.pipeline.core import Pipeline
    from toolkit.sim.simulator import Simulator

    trained = DetectorBank.load()
    bank = TruthBank(trained.detectors)
    trained.close()
    sim = RegisteringSim(Simulator(world, seed=config.seed, width=config.image_width, height=config.image_height), bank)

    def factory(cfg, w, view):
        return Pipeline(cfg, w.bounds, bank=bank, sensing_range=cfg.sensing_range_m or w.sensing_range, view=view)

    return {"simulator": sim, "pipeline_factory": factory}
