"""Energy: the unforced frictionless arm conserves it; friction only dissipates it, at the rate qd.F."""

from __future__ import annotations

import numpy as np
import pytest

import nnsmc
from nnsmc.model.dynamics import kinetic_energy, potential_energy
from nnsmc.sim.integrators import _integrate_held

SAMPLE_S = 0.002
SUBSTEPS = 4            # AnalyticPlant's default
CHUNK = 10              # energy recorded every CHUNK samples (same RK4 steps as per-sample calls)


def _energy(robot, q, qd):
    return kinetic_energy(robot, q, qd) + potential_energy(robot, q)


def _unforced(robot, q0, qd0, duration_s, chunk=CHUNK):
    """(t, q, qd, E) every chunk * 2 ms, integrated by the plant's kernel at its default step."""
    a = robot.arrays
    q, qd = np.array(q0, float), np.array(qd0, float)
    n = int(round(duration_s / (SAMPLE_S * chunk)))
    ts, qs, qds, es = [0.0], [q], [qd], [_energy(robot, q, qd)]
    for k in range(n):
        q, qd = _integrate_held(a, q, qd, np.zeros(3), SAMPLE_S * chunk, SUBSTEPS * chunk)
        ts.append((k + 1) * SAMPLE_S * chunk)
        qs.append(q)
        qds.append(qd)
        es.append(_energy(robot, q, qd))
    return np.array(ts), np.array(qs), np.array(qds), np.array(es)


CASES = {
    "no payload": (nnsmc.Payload(), (0.2, 0.4, 1.0), (1.5, -2.0, 3.0)),
    "point payload": (nnsmc.Payload(8.0), (-0.5, 1.2, -0.3), (-1.0, 2.5, -4.0)),
    "payload with inertia": (nnsmc.Payload(3.0, (0.02, 0.03, 0.04, 0.004, -0.002, 0.001)),
                             (1.0, -0.8, 2.0), (3.0, 1.0, -2.0)),
}


@pytest.mark.parametrize("case", CASES)
def test_unforced_frictionless_arm_conserves_energy(case):
    payload, q0, qd0 = CASES[case]
    robot = nnsmc.default_robot().without_friction().with_payload(payload)
    t, q, qd, e = _unforced(robot, q0, qd0, 10.0)
    assert t[-1] == pytest.approx(10.0)
    assert np.all(np.isfinite(e))
    # the motion is lively: kinetic energy and potential energy exchange a lot
    pe = np.array([potential_energy(robot, qi) for qi in q])
    assert np.ptp(pe) > 1.0
    drift = np.max(np.abs(e - e[0]))
    # relative to |E0| (as asked) and, more strictly, to the largest kinetic energy of the run
    assert drift <= 1e-6 * abs(e[0])
    ke_max = max(kinetic_energy(robot, qi, qdi) for qi, qdi in zip(q, qd))
    assert drift <= 1e-6 * ke_max, f"energy drift {drift:.3g} J over 10 s (KE max {ke_max:.3g} J)"


def test_energy_check_detects_a_wrong_model():
    """Sanity of the check itself: the same run with energy measured on a model whose payload differs
    from the integrated one shows a drift far above the tolerance."""
    robot = nnsmc.default_robot().without_friction()
    wrong = robot.with_payload(2.0)
    t, q, qd, _ = _unforced(robot, (0.2, 0.4, 1.0), (1.5, -2.0, 3.0), 2.0)
    e_wrong = np.array([_energy(wrong, qi, qdi) for qi, qdi in zip(q, qd)])
    assert np.max(np.abs(e_wrong - e_wrong[0])) > 1e-3 * abs(e_wrong[0])


def test_friction_dissipates_energy_monotonically_at_the_friction_power():
    robot = nnsmc.default_robot()
    t, q, qd, e = _unforced(robot, (0.2, 0.4, 1.0), (1.5, -2.0, 3.0), 4.0, chunk=1)
    scale = abs(e[0])
    steps = np.diff(e)
    assert np.all(steps <= 1e-9 * scale), f"energy rose by {steps.max():.3g} J in one sample"
    assert e[-1] < e[0] - 1.0  # and it really dissipates
    # dE/dt = -qd . F(qd): integrate the friction power (trapezoid) and compare with the energy lost
    power = np.array([qdi @ nnsmc.friction_torque(robot, qdi) for qdi in qd])
    dissipated = np.concatenate(([0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))))
    np.testing.assert_allclose(e[0] - e, dissipated, rtol=0, atol=2e-3 * (e[0] - e[-1]))
