"""One drive of a Franka as it is asked for (DriveConfig), and what its host says: a loopback address
is a simulated FR3, any other a real robot (franka_safety.py)."""

from __future__ import annotations

import ipaddress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._validation import positive_float

TORQUE_RATE_NM_S = 1000.0        # libfranka's kMaxTorqueRate (rate_limiting.h)


@dataclass(frozen=True)
class DriveConfig:
    """One drive: `controller` (registered, with its options) through `scenario` on the robot at `host`.
    recover: call libfranka's automatic_error_recovery before starting; realtime: libfranka's
    enforcing real-time mode (a real robot on a real-time kernel) instead of kIgnore."""

    host: str
    controller: str = "cnnsmc"
    scenario: str = "paper"
    duration_s: float | None = None
    scenario_options: dict[str, Any] = field(default_factory=dict)
    controller_options: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    recover: bool = False
    realtime: bool = False
    torque_rate_Nm_s: float | None = TORQUE_RATE_NM_S     # None: no rate limit
    compare: bool = True          # also run the same drive on nnsmc's own simulation (franka_plant.py)
    state: Path | None = None     # a learned controller's state file to start from (a warm start)

    def __post_init__(self) -> None:
        if self.torque_rate_Nm_s is not None:
            object.__setattr__(self, "torque_rate_Nm_s", positive_float("torque rate", self.torque_rate_Nm_s))

    @property
    def loopback(self) -> bool:
        return is_loopback(self.host)


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"
