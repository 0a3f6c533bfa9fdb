"""Table 1 of the paper for one run: what is measured, under which stable keys (docs/results.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

from ..messages import StepResult

# Stable keys of the Table 1 figures, in the paper's row order, with the labels the tables print.
TABLE1_ROWS: tuple[tuple[str, str], ...] = (
    ("behavior_inference_s_per_world", "avg behavior inference time per world (s)"),
    ("perception_loop_period_s", "avg perception loop period (s)"),
    ("past_observation_analysis_s", "time spent analyzing past observations (s)"),
    ("first_task_time_s", "first task time (s)"),
    ("second_task_time_s", "second task time (s)"),
    ("total_detected_objects", "total detected objects"),
    ("first_task_success", "first task success"),
    ("second_task_success", "second task success"),
)
TABLE1_KEYS = tuple(k for k, _ in TABLE1_ROWS)

# The paper's figures (robot hardware, 2019), for reference columns.
PAPER = {
    "AP controlled": {"behavior_inference_s_per_world": 0.020, "perception_loop_period_s": 0.700, "past_observation_analysis_s": 19.6,
                      "first_task_time_s": 186.6, "second_task_time_s": 90.5, "total_detected_objects": 9},
    "EP controlled": {"behavior_inference_s_per_world": 0.035, "perception_loop_period_s": 4.141, "past_observation_analysis_s": 0.0,
                      "first_task_time_s": 351.2, "second_task_time_s": 149.5, "total_detected_objects": 24},
    "AP exploratory": {"behavior_inference_s_per_world": 0.016, "perception_loop_period_s": 0.655, "past_observation_analysis_s": 13.5,
                       "first_task_time_s": 214.4, "second_task_time_s": 22.0, "total_detected_objects": 8},
    "EP exploratory": {"behavior_inference_s_per_world": 0.019, "perception_loop_period_s": 4.099, "past_observation_analysis_s": 0.0,
                       "first_task_time_s": 593.5, "second_task_time_s": 20.4, "total_detected_objects": 11},
}


@dataclass
class TaskRecord:
    text: str
    behavior: str = ""
    target: str = ""  # the true target id when known (closed loop)
    start_s: float = 0.0
    time_s: float | None = None  # None: not finished (or open loop)
    success: bool | None = None
    cycles: int = 0
    chosen_target: str = ""
    error_m: float | None = None  # distance between the mapped target and the true target
    arm_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class RunMetrics:
    """Accumulates a run's Table 1 figures from the pipeline's step results."""

    mode: str
    behavior_s: float = 0.0
    behavior_worlds: int = 0
    cycle_s: list[float] = field(default_factory=list)
    reanalysis_s: float = 0.0
    detected_objects: int = 0
    tasks: list[TaskRecord] = field(default_factory=list)
    frames: int = 0
    dropped_frames: int = 0
    motion_s: float = 0.0
    distance_m: float = 0.0

    def on_step(self, result: StepResult, cycle_s: float | None = None) -> None:
        """Count one step; ``cycle_s`` is what the source's clock charged for it (default: its wall time)."""
        self.frames += 1
        self.behavior_s += float(result.timings_s.get("behavior", 0.0))
        self.behavior_worlds += result.worlds
        if cycle_s is None:
            cycle_s = float(result.timings_s.get("cycle", sum(result.timings_s.values())))
        self.cycle_s.append(float(cycle_s))
        self.detected_objects = result.detected_objects

    def table1(self) -> dict[str, Any]:
        def task(i: int, key: str):
            return getattr(self.tasks[i], key) if i < len(self.tasks) else None

        return {
            "behavior_inference_s_per_world": self.behavior_s / self.behavior_worlds if self.behavior_worlds else None,
            "perception_loop_period_s": sum(self.cycle_s) / len(self.cycle_s) if self.cycle_s else None,
            "past_observation_analysis_s": self.reanalysis_s,
            "first_task_time_s": task(0, "time_s"),
            "second_task_time_s": task(1, "time_s"),
            "total_detected_objects": self.detected_objects,
            "first_task_success": task(0, "success"),
            "second_task_success": task(1, "success"),
        }


def fmt_value(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "-"
        a = abs(v)
        return f"{v:.4f}" if a < 0.1 else f"{v:.3f}" if a < 10 else f"{v:.1f}"
    return str(v)


def ratio(a: Any, b: Any) -> str:
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)) or b == 0:
        return "-"
    return f"{a / b:.2f}"


def format_table(columns: list[tuple[str, dict[str, Any]]], ratios: Sequence[tuple[int, int]] = ()) -> str:
    """Table 1 rows against the given columns; ``ratios`` adds columns ``col[i] / col[j]``."""
    heads = [lbl for lbl, _ in columns] + [f"{columns[i][0]}/{columns[j][0]}" for i, j in ratios]
    label_w = max(len(l) for _, l in TABLE1_ROWS)
    widths = [max(len(h), 9) for h in heads]
    lines = ["  ".join([" " * label_w] + [h.rjust(w) for h, w in zip(heads, widths)])]
    for key, label in TABLE1_ROWS:
        if not any(key in t for _, t in columns):
            continue
        cells = [fmt_value(t.get(key)) for _, t in columns]
        cells += [ratio(columns[i][1].get(key), columns[j][1].get(key)) for i, j in ratios]
        lines.append("  ".join([label.ljust(label_w)] + [c.rjust(w) for c, w in zip(cells, widths)]))
    return "\n".join(lines)
