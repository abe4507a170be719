"""The plant's difference from the nominal arm the controllers are built on (an experiment's [plant]
table, `--mismatch`, the Gymnasium environment's `mismatch`): link masses, friction and payloads
scaled, and an armature the nominal model does not know (docs/SIMULATION.md)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from .._validation import finite_float
from ..model.dynamics import mass_matrix
from ..model.robot import Robot

MISMATCH = ("mass_scale", "friction_scale", "payload_scale")
ARMATURE = "armature_ratio"     # unmodelled armature, a share of each joint's own inertia (true_robot)


def true_robot(nominal: Robot, spec: dict[str, Any]) -> Robot:
    """The plant's arm: the nominal one with the mismatch of the plant spec applied, masses and
    friction scaled and, for armature_ratio r > 0, an armature the nominal model does not know added
    to each joint: r times the joint's own inertia M_jj at q = 0 of the nominal arm without payload
    (a geared drive's rotor; docs/SIMULATION.md). The payloads' scale applies to the scenario
    (scenarios.with_payload_scale)."""
    scaled = nominal.scaled(mass=spec.get("mass_scale", 1.0), friction=spec.get("friction_scale", 1.0))
    ratio = finite_float(ARMATURE, spec.get(ARMATURE, 0.0), low=0.0)
    if ratio == 0.0:
        return scaled
    added = ratio * np.diag(mass_matrix(nominal.with_payload(0.0), np.zeros(nominal.n_joints)))
    return replace(scaled, joints=tuple(replace(j, rotor_inertia_kgm2=j.rotor_inertia_kgm2 + float(a))
                                        for j, a in zip(scaled.joints, added)))
