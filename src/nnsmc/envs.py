"""A Gymnasium environment of the simulated arm, for reinforcement-learning and learning-control work
(the optional extra `[gym]`). `import nnsmc` registers `nnsmc/ArmPayload-v0` when Gymnasium is installed
(Gymnasium 1.x loads no plug-ins by itself), and `gym.make("nnsmc:nnsmc/ArmPayload-v0")` imports nnsmc
first, so no import is needed at all.

One step is one control sample of the closed loop of sim/simulation.py (the same code: SampleLoop,
whose kernel for a sample, act_analytic, the step calls with the observation in one compiled call;
the plant and record are kept across episodes).
Action (`action="normalized"`, the default): a float32 Box [-1, 1]^n, times the motor limits the
joint torque; `action="torque"`: the torque in N m, a float64 Box with the motor limits (clipped as
the motors clip). Observation (`observation="vector"`, the default): a flat float32 vector of the
rows of OBSERVED, `q` (measured angles), `qd` (velocity estimate), `q_ref`, `qd_ref`, `qdd_ref`,
joint after joint within a row, and with `tip_error_observed` the tip error of Eq. (40) in mm last;
`observation="rows"`: what the controllers see, a float64 Box (5, n) of those rows, on which
`controller.step(*obs)` is a controller's step. Reward: minus the tip error of Eq. (40) in mm after
the step, minus `torque_penalty` times the sum of (tau / limit)^2, minus `stop_penalty` at a stop.
`terminated` when a stop rule of the loop ends the run (non-finite state, joint limit, tip error above
max_tip_error_m, non-finite torque); `truncated` at the scenario's last sample; the observation that
ends a stopped run is its last measurement. The scenario's payload changes happen as in `simulate`.
`reset(seed=s)` seeds the sensor noise as `simulate(seed=s)` does; `result()` is the episode's Result.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from . import _gym_registration
from ._jit import entry, kernel
from ._validation import finite_float, integer, positive_float, read_toml, reject_unknown, str_mapping, typed
from .analysis.result import Result
from .errors import ConfigError
from .model.robot import Robot
from .model.robots import default_robot, load_robot
from .schema import check_table
from .sim.compiled_loop import STATUS_COMPLETED
from .sim.mismatch import ARMATURE, MISMATCH, true_robot
from .sim.plant import AnalyticPlant
from .sim.sample import Q_MEAS, QD_MEAS
from .sim.scenarios import Scenario, scenario_table_types, with_payload_scale
from .sim.scenarios import scenario as make_scenario
from .sim.sensors import SensorConfig
from .sim.simulation import MAX_TIP_ERROR_M, SampleLoop, act_analytic, prepare, run_result

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # pragma: no cover - exercised only without the extra
    raise ImportError("nnsmc.envs needs Gymnasium, the [gym] extra: pip install 'nnsmc[gym]'") from None

ENV_ID = _gym_registration.ENV_ID         # registered by `import nnsmc`
OBSERVED = ("q", "qd", "q_ref", "qd_ref", "qdd_ref")      # the observation's rows
AGENT = {"name": "gymnasium agent"}     # the controller named in an episode's Result
OBSERVATIONS = ("vector", "rows")       # the observation's layouts: flat float32, or (5, n) float64
ACTIONS = ("normalized", "torque")      # the action's units: [-1, 1] of the motor limits, or N m
MISMATCH_KEYS = (*MISMATCH, ARMATURE)   # the plant's mismatch, as in an experiment's [plant] table
RENDER_SIZE = (480, 360)                # a frame's width and height in pixels
SPEED_BOUND = 10.0                      # the vector observation's velocities: within 10 x the joint speed limits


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


def _choice(name: str, value: object, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"{name} must be one of {list(choices)}, got {value!r}")
    return value


def _arm(robot: Robot | str | os.PathLike | None, tip: str | None, freeze: Mapping[str, float] | None) -> Robot:
    """The nominal arm: a Robot, or a built-in name or an MJCF/URDF file as `--robot` takes them."""
    if robot is None or isinstance(robot, Robot):
        if tip is not None or freeze:
            raise ConfigError("tip and freeze apply to the arm of a robot file; give robot as a path")
        return default_robot() if robot is None else robot
    typed("robot", robot, (str, os.PathLike), "an nnsmc.Robot, a built-in arm's name or an MJCF or URDF file")
    return load_robot(robot, tip=tip, freeze=freeze)


def _scenario_table(scenario: str | os.PathLike) -> tuple[str, dict[str, Any]]:
    """(name, options) of a scenario name, or of the [scenario] table of an experiment file (.toml)."""
    if isinstance(scenario, str) and not scenario.lower().endswith(".toml"):
        return scenario, {}
    path = Path(scenario)
    table = read_toml(path, "experiment file").get("scenario")
    if not isinstance(table, dict):
        raise ConfigError(f"{path} has no [scenario] table (the experiment file's format, README.md)")
    options = dict(table)
    name = typed(f"name in [scenario] of {path}", options.pop("name", "paper"), str, "a string")
    check_table("scenario", table, scenario_table_types(name), str(path))
    return name, options


class ArmPayloadEnv(gym.Env):
    """The arm through a scenario (default `paper`: PTP, then payload changes at rest).

    scenario: a name (`nnsmc.scenario_names()`), a Scenario, or an experiment file (.toml) whose
    [scenario] table is used; scenario_options: that scenario's options (over the file's), e.g. the
    payload schedule `duration_s`, `n_changes`, `payload_kg`. robot: an nnsmc.Robot, a built-in arm's
    name or an MJCF/URDF file, with `tip` and `freeze` for a file, as `--robot` takes them (default
    the paper's arm). mismatch: the plant's difference from that nominal arm, the keys of an
    experiment's [plant] table (`mass_scale`, `friction_scale`, `payload_scale`, `armature_ratio`).
    observation, tip_error_observed, action: the layouts of the module's docstring. stop_penalty:
    subtracted from the reward of the step at which a stop rule ends the run. render_mode:
    None or "rgb_array" (sim.rendering.ArmRenderer, headless EGL unless MUJOCO_GL says otherwise).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 500}

    def __init__(self, scenario: str | os.PathLike | Scenario = "paper",
                 scenario_options: dict[str, Any] | None = None, *,
                 robot: Robot | str | os.PathLike | None = None, tip: str | None = None,
                 freeze: Mapping[str, float] | None = None, mismatch: Mapping[str, float] | None = None,
                 sensor: SensorConfig | None = None, observation: str = "vector", tip_error_observed: bool = False,
                 action: str = "normalized", torque_penalty: float = 0.0, stop_penalty: float = 0.0,
                 max_tip_error_m: float = MAX_TIP_ERROR_M, plant_substeps: int = 2,
                 render_mode: str | None = None) -> None:
        self.torque_penalty = finite_float("torque_penalty", torque_penalty, low=0.0)
        self.stop_penalty = finite_float("stop_penalty", stop_penalty, low=0.0)
        self.max_tip_error_m = positive_float("max_tip_error_m", max_tip_error_m)
        self.plant_substeps = integer("plant_substeps", plant_substeps, low=1)
        self.observation = _choice("observation", observation, OBSERVATIONS)
        self.action = _choice("action", action, ACTIONS)
        self.tip_error_observed = typed("tip_error_observed", tip_error_observed, bool, "True or False")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or one of {self.metadata['render_modes']}, "
                              f"got {render_mode!r}")
        self.render_mode = render_mode
        self.robot = _arm(robot, tip, freeze)
        mismatch = str_mapping("mismatch", mismatch)
        reject_unknown("mismatch key", mismatch, MISMATCH_KEYS)
        self.plant_robot = true_robot(self.robot, mismatch) if mismatch else self.robot
        self.sensor = SensorConfig() if sensor is None else typed("sensor", sensor, SensorConfig, "a SensorConfig")
        scenario_options = typed("scenario_options", scenario_options or {}, Mapping, "a mapping of options")
        if not isinstance(scenario, Scenario):
            name, options = _scenario_table(typed("scenario", scenario, (str, os.PathLike),
                                                  "a Scenario, the name of one or an experiment file"))
            scenario = make_scenario(name, self.robot, **{**options, **scenario_options})
        payload_scale = mismatch.get("payload_scale", 1.0)
        self.scenario = with_payload_scale(scenario, payload_scale) if payload_scale != 1.0 else scenario
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.scenario.sample_time_s)}
        self._limits = limits = self.robot.torque_limits_Nm
        n = self.robot.n_joints
        self._observed = (len(OBSERVED), n)
        if self.action == "normalized":
            self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(-limits, limits, dtype=np.float64)
        if self.observation == "rows":
            if self.tip_error_observed:
                raise ConfigError('tip_error_observed needs observation="vector" (the rows are the controllers\' '
                                  'inputs)')
            self.observation_space = spaces.Box(-np.inf, np.inf, shape=self._observed, dtype=np.float64)
        self._prepared = prepared = prepare(self.scenario, self.plant_robot)   # references, events, record, once
        self._references = np.stack((prepared.q_ref, prepared.qd_ref, prepared.qdd_ref), axis=1)
        if self.observation == "vector":
            low, high = self._vector_bounds()
            self.observation_space = spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)
            self._low = self.observation_space.low.astype(np.float64)
            self._high = self.observation_space.high.astype(np.float64)
        # each sample's info["t"] and info["payload_kg"] as Python floats, read once a step
        self._t = prepared.t.tolist()
        payload_kg = [float(p.mass_kg) for p in prepared.payloads]
        self._payload_kg = [payload_kg[i] for i in prepared.plant_index.tolist()]
        self._shape = (n,)
        self._worst = -1e3 * max_tip_error_m        # the reward of a non-finite tip error
        self._loop: SampleLoop | None = None
        self._act = None                            # _act_observe's machine code (_jit.entry), at the first reset
        self._seed = 0
        self._renderer = None                       # sim.rendering.ArmRenderer, at the first render()

    def _info(self) -> dict[str, Any]:
        loop = self._loop
        return {"t": self._t[loop.k], "payload_kg": self._payload_kg[loop.k], "message": loop.message}

    def _vector_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The vector observation's box: the angles within the joint ranges widened by a tenth of each
        range on either side, the velocities within SPEED_BOUND times the speed limits, the reference
        accelerations within 1 rad/s^2 more than the scenario's largest, the tip error within
        [0, max_tip_error_m] in mm."""
        limits = self.plant_robot.position_limits_rad
        margin = 0.1 * (limits[:, 1] - limits[:, 0])
        angle = (limits[:, 0] - margin, limits[:, 1] + margin)
        speed = SPEED_BOUND * self.plant_robot.speed_limits_rad_s
        accel = np.abs(self._references[:, 2]).max(axis=0) + 1.0
        low = [angle[0], -speed, angle[0], -speed, -accel]
        high = [angle[1], speed, angle[1], speed, accel]
        if self.tip_error_observed:
            low, high = low + [[0.0]], high + [[1e3 * self.max_tip_error_m]]
        return np.concatenate(low), np.concatenate(high)

    def _rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(buffer, rows): a fresh float64 buffer of the observation and its (5, n) rows, a view of it
        (for a vector with the tip error, the buffer holds one value more)."""
        if self.observation == "rows":
            rows = np.empty(self._observed)
            return rows, rows
        buffer = np.empty(self.observation_space.shape)
        return buffer, buffer[:self._low.size - self.tip_error_observed].reshape(self._observed)

    def _observation(self, buffer: np.ndarray) -> np.ndarray:
        """The observation of the buffer whose rows _observe wrote, in the layout of `observation` (a
        vector clipped to its box: only a run that leaves its joint ranges, or moves faster than
        SPEED_BOUND times its speed limits, or diverges, reaches the box's faces)."""
        if self.observation == "rows":
            return buffer
        if self.tip_error_observed:
            error_mm = 1e3 * self._loop.tip_error_m
            buffer[-1] = error_mm if math.isfinite(error_mm) else -self._worst
        np.maximum(buffer, self._low, out=buffer)
        np.minimum(buffer, self._high, out=buffer)
        return buffer.astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._seed = seed if seed is not None else int(self.np_random.integers(2 ** 31))
        if self._loop is None:          # the plant and the record are kept across episodes
            plant = AnalyticPlant(self.plant_robot.with_payload(self.scenario.initial_payload),
                                  substeps=self.plant_substeps)
            self._loop = SampleLoop(self.plant_robot, self.scenario, plant, self.sensor, self._seed,
                                    self.max_tip_error_m, self._prepared)
            self._act = entry(_act_observe, 0, np.zeros(self._shape), np.empty(self._observed), self._references,
                              *self._loop.acting)
        else:
            self._loop.restart(self._seed)
        if not self._loop.sense():
            raise ConfigError(f"the scenario cannot start: {self._loop.message}")
        buffer, rows = self._rows()
        _observe(0, self._prepared.record, self._references, rows)
        return self._observation(buffer), self._info()

    def step(self, action):
        loop = self._loop
        if loop is None or loop.message or loop.at_end:
            raise RuntimeError("call reset() before step(): the episode has ended or not begun")
        k = loop.k
        action = np.ascontiguousarray(action, dtype=np.float64)    # the machine code converts nothing
        if action.shape != self._shape:
            action = action.reshape(self._shape)
        if self.action == "normalized":
            action = action * self._limits
        buffer, rows = self._rows()                 # fresh: an agent may keep it
        going = loop.acted(*self._act(k, action, rows, self._references, *loop.acting))
        if loop.k == k:                         # a non-finite torque: the run stops at this sample
            return self._observation(buffer), self._worst - self.stop_penalty, True, False, self._info()
        penalty = (self.torque_penalty * float(np.sum((loop.run.rec["tau"][k] / self._limits) ** 2))
                   if self.torque_penalty else 0.0)
        error_mm = 1e3 * loop.tip_error_m
        reward = (-error_mm if math.isfinite(error_mm) else self._worst) - penalty - (0.0 if going else
                                                                                        self.stop_penalty)
        # a stop rule: terminated, and the observation is the last measurement (_act_observe)
        return self._observation(buffer), float(reward), not going, going and loop.at_end, self._info()

    def render(self) -> np.ndarray | None:
        """With render_mode="rgb_array", the arm at the current sample's true joint angles, an RGB frame
        (RENDER_SIZE's height, width, 3) uint8; None without a render mode (Gymnasium's convention)."""
        if self.render_mode is None:
            return None
        if self._loop is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from .sim.rendering import ArmRenderer

            self._renderer = ArmRenderer(self.plant_robot, *RENDER_SIZE)
        return self._renderer.frame(self._loop.run.rec["q"][self._loop.k])

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()

    def result(self) -> Result:
        """The episode so far as the Result `simulate` records of the plant's arm (controller named
        "gymnasium agent"); the last sample's torque is not commanded by a step, so it is NaN unless
        the run stopped there."""
        if self._loop is None:
            raise RuntimeError("call reset() first")
        loop = self._loop
        run = replace(loop.run, record=loop.run.record.copy())
        return run_result(self.plant_robot, AGENT, self.scenario, loop.plant, self.sensor, self._seed, run, loop.k,
                          loop.message, None, "python", self.max_tip_error_m)

