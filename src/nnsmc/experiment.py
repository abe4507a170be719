"""Running named experiments and writing their outputs (results, summaries, figures) to a folder."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from . import metrics
from .controllers import make_controller
from .plotting import plot_joints, plot_tip_error
from .robot import default_robot
from .scenarios import scenario
from .simulation import simulate


def json_safe(value: Any) -> Any:
    """Replace NaN and infinities by None so the output is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")
    return path


def run_demo(out: Path, *, duration_s: float | None = None) -> str:
    """The foundation's demo: PD with gravity compensation on the `ptp` scenario."""
    robot = default_robot()
    options = {} if duration_s is None else {"duration_s": duration_s}
    scen = scenario("ptp", **options)
    result = simulate(robot, make_controller("pd", robot), scen)
    out.mkdir(parents=True, exist_ok=True)
    result.save(out / "pd.npz")
    plot_tip_error({"pd": result}, out / "tip_error.png", title="PD + gravity compensation, ptp scenario")
    plot_joints(result, out / "joints.png", title="PD + gravity compensation",
                torque_limits_Nm=robot.torque_limits_Nm)
    summary = metrics.summary(result, robot.torque_limits_Nm)
    write_json(out / "summary.json", {"scenario": scen.name, "plant": "analytic",
                                      "controllers": {"pd": summary}})
    loads = ", ".join(f"{x:.3f}" for x in summary["load_peak_error_mm"])
    return (f"pd on ptp: status {summary['status']}; PTP peak tip error {summary['ptp_peak_error_mm']:.3f} mm; "
            f"load-step peak {loads} mm; steady-state error {summary['steady_state_error_mm']:.4f} mm")
