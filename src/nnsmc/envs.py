"""A Gymnasium environment of the simulated arm, for reinforcement-learning and learning-control work
(the optional extra `[gym]`). Importing this module registers `nnsmc/ArmPayload-v0`:

    import gymnasium as gym
    env = gym.make("nnsmc.envs:nnsmc/ArmPayload-v0")      # imports this module, then makes the env

One step is one control sample of the closed loop of sim/simulation.py (the same code: SampleLoop,
whose kernel for a sample, act_analytic, the step calls with the observation in one compiled call;
the plant and record are kept across episodes).
Action: joint torque (n,) N m, a Box with the motor limits (clipped as the motors clip). Observation:
what the controllers see, a Box (5, n) whose rows are OBSERVED: `q` (measured angles), `qd` (velocity
estimate), `q_ref`, `qd_ref`, `qdd_ref`; `controller.step(*obs)` is a controller's step on it (one
array: the layout learning libraries take as it is, and about 3.5 us a step cheaper than a Dict of
five arrays). Reward: minus the tip error of Eq. (40) in mm after the step, minus `torque_penalty`
times the sum of (tau / limit)^2. `terminated` when a stop rule of the loop ends the run (non-finite
state, joint limit, tip error above max_tip_error_m, non-finite torque); `truncated` at the
scenario's last sample; the observation that ends a stopped run is its last measurement. The
scenario's payload changes happen as in `simulate`.
`reset(seed=s)` seeds the sensor noise as `simulate(seed=s)` does; `result()` is the episode's Result.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from ._jit import entry, kernel
from ._validation import finite_float, integer, positive_float, typed
from .analysis.result import Result
from .errors import ConfigError
from .model.robot import Robot
from .model.robots import default_robot
from .sim.compiled_loop import STATUS_COMPLETED
from .sim.plant import AnalyticPlant
from .sim.sample import Q_MEAS, QD_MEAS
from .sim.scenarios import Scenario
from .sim.scenarios import scenario as make_scenario
from .sim.sensors import SensorConfig
from .sim.simulation import MAX_TIP_ERROR_M, SampleLoop, act_analytic, prepare, run_result

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # pragma: no cover - exercised only without the extra
    raise ImportError("nnsmc.envs needs Gymnasium, the [gym] extra: pip install 'nnsmc[gym]'") from None

ENV_ID = "nnsmc/ArmPayload-v0"
OBSERVED = ("q", "qd", "q_ref", "qd_ref", "qdd_ref")      # the observation's rows
AGENT = {"name": "gymnasium agent"}     # the controller named in an episode's Result


@kernel
def _observe(k, record, references, out) -> None:
    """out (5, n) = the measurement in `record` (sample.empty_record) and the references (N, 3, n)
    at sample k, in OBSERVED's order."""
    out[0] = record[Q_MEAS, k]
    out[1] = record[QD_MEAS, k]
    out[2:] = references[k]


@kernel
def _act_observe(k, tau_cmd, out, references, model, x, like, substeps, external, record, tip_ref, geometry, noise,
                 sensor_state, constants):
    """One step in one call: simulation.act_analytic at sample k (its arguments after `out` and
    `references`: SampleLoop.acting), then the observation into out (_observe): at k + 1 when the run
    goes on, else at k, the last measurement. Returns act_analytic's (status, joint, tip error)."""
    status, joint, error = act_analytic(k, tau_cmd, model, x, like, substeps, external, record, tip_ref, geometry,
                                         noise, sensor_state, constants)
    _observe(k + 1 if status == STATUS_COMPLETED else k, record, references, out)
    return status, joint, error


class ArmPayloadEnv(gym.Env):
    """The arm through a scenario (default `paper`: PTP, then payload changes at rest)."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Scenario = "paper", scenario_options: dict[str, Any] | None = None, *,
                 robot: Robot | None = None, sensor: SensorConfig | None = None, torque_penalty: float = 0.0,
                 max_tip_error_m: float = MAX_TIP_ERROR_M, plant_substeps: int = 2) -> None:
        self.torque_penalty = finite_float("torque_penalty", torque_penalty, low=0.0)
        self.max_tip_error_m = positive_float("max_tip_error_m", max_tip_error_m)
        self.plant_substeps = integer("plant_substeps", plant_substeps, low=1)
        self.robot = default_robot() if robot is None else typed("robot", robot, Robot, "an nnsmc.Robot")
        self.sensor = SensorConfig() if sensor is None else typed("sensor", sensor, SensorConfig, "a SensorConfig")
        scenario_options = typed("scenario_options", scenario_options or {}, Mapping, "a mapping of options")
        self.scenario = (scenario if isinstance(scenario, Scenario) else
                         make_scenario(typed("scenario", scenario, str, "a Scenario or the name of one"), self.robot,
                                       **scenario_options))
        self._limits = limits = self.robot.torque_limits_Nm
        self.action_space = spaces.Box(-limits, limits, dtype=np.float64)
        self._observed = (len(OBSERVED), self.robot.n_joints)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=self._observed, dtype=np.float64)
        self._prepared = prepared = prepare(self.scenario, self.robot)    # references, events and record, once
        self._references = np.stack((prepared.q_ref, prepared.qd_ref, prepared.qdd_ref), axis=1)
        # each sample's info["t"] and info["payload_kg"] as Python floats, read once a step
        self._t = prepared.t.tolist()
        payload_kg = [float(p.mass_kg) for p in prepared.payloads]
        self._payload_kg = [payload_kg[i] for i in prepared.plant_index.tolist()]
        self._shape = (self.robot.n_joints,)
        self._worst = -1e3 * max_tip_error_m        # the reward of a non-finite tip error
        self._loop: SampleLoop | None = None
        self._act = None                            # _act_observe's machine code (_jit.entry), at the first reset
        self._seed = 0

    def _info(self) -> dict[str, Any]:
        loop = self._loop
        return {"t": self._t[loop.k], "payload_kg": self._payload_kg[loop.k], "message": loop.message}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._seed = seed if seed is not None else int(self.np_random.integers(2 ** 31))
        if self._loop is None:          # the plant and the record are kept across episodes
            plant = AnalyticPlant(self.robot.with_payload(self.scenario.initial_payload), substeps=self.plant_substeps)
            self._loop = SampleLoop(self.robot, self.scenario, plant, self.sensor, self._seed, self.max_tip_error_m,
                                    self._prepared)
            self._act = entry(_act_observe, 0, np.zeros(self._shape), np.empty(self._observed), self._references,
                              *self._loop.acting)
        else:
            self._loop.restart(self._seed)
        if not self._loop.sense():
            raise ConfigError(f"the scenario cannot start: {self._loop.message}")
        observation = np.empty(self._observed)
        _observe(0, self._prepared.record, self._references, observation)
        return observation, self._info()

    def step(self, action):
        loop = self._loop
        if loop is None or loop.message or loop.at_end:
            raise RuntimeError("call reset() before step(): the episode has ended or not begun")
        k = loop.k
        action = np.ascontiguousarray(action, dtype=np.float64)    # the machine code converts nothing
        if action.shape != self._shape:
            action = action.reshape(self._shape)
        observation = np.empty(self._observed)      # fresh: an agent may keep it
        going = loop.acted(*self._act(k, action, observation, self._references, *loop.acting))
        if loop.k == k:                         # a non-finite torque: the run stops at this sample
            return observation, self._worst, True, False, self._info()
        penalty = (self.torque_penalty * float(np.sum((loop.run.rec["tau"][k] / self._limits) ** 2))
                   if self.torque_penalty else 0.0)
        error_mm = 1e3 * loop.tip_error_m
        reward = (-error_mm if math.isfinite(error_mm) else self._worst) - penalty
        # a stop rule: terminated, and the observation is the last measurement (_act_observe)
        return observation, float(reward), not going, going and loop.at_end, self._info()

    def result(self) -> Result:
        """The episode so far as the Result `simulate` records (controller named "gymnasium agent");
        the last sample's torque is not commanded by a step, so it is NaN unless the run stopped there."""
        if self._loop is None:
            raise RuntimeError("call reset() first")
        loop = self._loop
        run = replace(loop.run, record=loop.run.record.copy())
        return run_result(self.robot, AGENT, self.scenario, loop.plant, self.sensor, self._seed, run, loop.k,
                          loop.message, None, "python", self.max_tip_error_m)


gym.register(id=ENV_ID, entry_point="nnsmc.envs:ArmPayloadEnv")
