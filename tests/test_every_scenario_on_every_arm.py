"""Every registered scenario is sized to every built-in arm: each builds for each arm with its default
sizes (a shortened duration only), and PD runs it to completion. (`compare --robot pelican` once failed
here: the default circle was 151 mm out of the Pelican's reach.)"""

from __future__ import annotations

import numpy as np
import pytest

import nnsmc
from nnsmc.sim.scenarios import reference_poses

pytestmark = pytest.mark.slow  # every scenario run to its end on every arm


def _short(name: str, robot: nnsmc.Robot) -> dict | None:
    """The options that make scenario `name` short on `robot`, every size left at its default (None
    for a scenario this test does not know)."""
    start, goal = reference_poses(robot)
    return {
        "paper": {"duration_s": 2.5, "first_change_s": 1.5, "n_changes": 1},
        "ptp": {"duration_s": 2.0, "payload_time_s": 1.5},
        "hold": {"duration_s": 0.5},
        "circle": {"laps": 0.5, "duration_s": 2.5},
        "waypoints": {"times_s": [0.0, 1.0], "q_rad": [start.tolist(), goal.tolist()]},
    }.get(name)


def test_the_test_knows_every_registered_scenario():
    arm = nnsmc.default_robot()
    for name in nnsmc.scenario_names():
        assert _short(name, arm) is not None, f"add scenario {name!r} to this test"


@pytest.mark.parametrize("name", nnsmc.scenario_names())
@pytest.mark.parametrize("arm", nnsmc.robot_names())
def test_every_scenario_runs_to_completion_on_every_built_in_arm(arm, name):
    robot = nnsmc.builtin_robot(arm)
    scenario = nnsmc.scenario(name, robot, **_short(name, robot))
    result = nnsmc.simulate(robot, nnsmc.make_controller("pd", robot, 0), scenario)
    assert result.meta["status"] == "completed", (arm, name, result.meta.get("message"))
    limits = robot.position_limits_rad
    assert np.all((result.q >= limits[:, 0]) & (result.q <= limits[:, 1])), (arm, name)


def test_the_default_circle_is_the_largest_of_its_radii_the_arm_reaches():
    radii = {arm: nnsmc.scenario("circle", nnsmc.builtin_robot(arm)).trajectory.radius_m
             for arm in nnsmc.robot_names()}
    assert radii == {"direct-drive": 0.1, "puma560": 0.1, "panda": 0.1, "ur5": 0.1, "fr3": 0.1, "pelican": 0.05}
    with pytest.raises(nnsmc.ConfigError, match="unreachable"):       # a radius asked for is not shrunk
        nnsmc.scenario("circle", nnsmc.builtin_robot("pelican"), radius_m=0.1)
