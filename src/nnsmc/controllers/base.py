"""The controller contract and the controller registry.

A controller is built by `make_controller(name, robot=None, seed=0, **options)` from its nominal
robot model (never the plant's), runs at a fixed sampling time, and is called once per sample:
`step(q, qd, q_ref, qd_ref, qdd_ref) -> tau`, all float64 arrays of shape (n,) for an arm of n joints,
tau in N m, with the measured position and the estimated velocity. Per-joint options left unset are
filled when the controller is built, for its robot (`resolve`): the tuned 3-joint values on the arms
they were tuned on (PRESET_ARMS), the default-gain rule (gain_rule.py) on any other. It may keep
internal state; `reset()` restores the state it had when built (same seed, same weights). A law that needs the time
between samples uses `period_s` (the nominal sample time, unless `set_period` gave the period measured in a real-time
run).

`step` and `reset` are template methods; a subclass implements the law, `_step` and `_reset`.
`step` refuses inputs of another shape (ConfigError naming the argument) and screens out a sample
with a non-finite input (_screen.py: the law does not see it, the last torque is held, the sample is
counted in `rejected_samples`). A learned controller names its state arrays (`_state_arrays`,
`learned`, `state_options`); `save_state` / `load_state` write and read them (state_file.py).
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from .. import _plugins
from .._validation import as_tuple, integer, per_joint, positive_float, reject_unknown, require_memory, typed
from ..errors import ConfigError
from ..model.robot import Robot
from ..model.robots import default_robot
from ..sampling import DEFAULT_SAMPLE_TIME_S
from . import _screen, state_file

INPUTS = ("q", "qd", "q_ref", "qd_ref", "qdd_ref")
_F8 = np.dtype(np.float64)
_empty = np.empty       # read once a step from module globals, not looked up on numpy's module each time


class Controller(ABC):
    """Base class of the controllers: subclasses declare `name`, an `Options` frozen dataclass,
    `_reset` and `_step`; a learned controller also `_state_arrays`, `learned` and `state_options`.

    Built by make_controller rather than directly; step is called once a sample (the module's text
    gives the contract).

    Parameters
    ----------
    robot : Robot
        The nominal model the law is built on (never the plant's).
    options : Options
        An instance of the subclass's Options dataclass; values left unset are filled for the robot
        (resolve).
    seed : int, default 0
        Seed of the initial weights, >= 0.
    sample_time_s : float, default DEFAULT_SAMPLE_TIME_S (0.002)
        The control period, s, > 0.

    Raises
    ------
    ConfigError
        If seed is not an integer >= 0, sample_time_s is not positive, or an option is invalid.
    """

    name: ClassVar[str]
    Options: ClassVar[type]
    tuned_options: ClassVar[tuple[str, ...]] = ()   # options `nnsmc tune` searches (plug-ins declare theirs)
    gain_options: ClassVar[tuple[str, ...]] = ()    # the gains a preset or the gain rule fills when not given
    screens_inputs: ClassVar[bool] = False   # True: _step applies _screen.py itself, in its kernel
    learned: ClassVar[tuple[str, ...]] = ()  # the state arrays a warm start keeps (reset() after load_state)
    state_options: ClassVar[tuple[str, ...]] = ()   # options a state file must share to be loaded
    # A compiled (mem, q, qd, q_ref, qd_ref, qdd_ref, tau) -> bool over the law's `mem` that step tries
    # first: it checks the inputs' lengths and screens them itself (one call from Python); False, or
    # a TypeError for inputs other than float64 arrays, sends step the long way. None: no such entry.
    _entry: Callable[..., bool] | None = None

    def __init__(self, robot: Robot, options: Any, *, seed: int = 0,
                 sample_time_s: float = DEFAULT_SAMPLE_TIME_S) -> None:
        self.robot = robot
        self.seed = integer("seed", seed, low=0)
        self.sample_time_s = positive_float("sample_time_s", sample_time_s)
        self.period_s = self.sample_time_s
        self.gains = self._gains_label(options)
        self.options = self.resolve(options)
        self._shape = (robot.n_joints,)
        self._held = np.zeros(robot.n_joints + 1)   # _screen.py: last torque, rejected samples
        self._warm_start: dict[str, np.ndarray] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        for method in ("step", "reset"):
            if method in vars(cls):
                raise ConfigError(f"controller class {cls.__name__} defines {method}(); implement _{method}() "
                                  f"instead (Controller.{method} screens the inputs and calls it)")

    def _gains_label(self, options: Any) -> str:
        """Where the gains come from, in words, for titles and records: "given", the source of those
        not given (gains_from), or both."""
        if not self.gain_options:
            return "its own options"
        given = [name for name in self.gain_options if getattr(options, name, None) is not None]
        if len(given) == len(self.gain_options):
            return "given"
        source = self.gains_from(options)
        return f"{source} ({', '.join(given)} given)" if given else source

    def gains_from(self, options: Any) -> str:
        """The source of the gains not given, on this arm: the tuned preset on the arms it was tuned
        on (has_presets), the default-gain rule on any other."""
        return "the tuned preset" if has_presets(self.robot) else "the gain rule"

    def resolve(self, options: Any) -> Any:
        """The options with every value left unset filled for this robot and sample time, validated
        (a subclass with per-joint options overrides this; the base keeps them as given)."""
        return options

    def set_period(self, period_s: float) -> None:
        """The time since the previous sample, for the next step: a real-time run passes the measured
        period (nnsmc.realtime); laws that need no time ignore it. reset() keeps it."""
        self.period_s = period_s

    def set_applied_torque(self, tau_Nm: np.ndarray) -> None:
        """The torque the plant applied for the last step's command, when its limits (a torque-rate
        limit, saturation) changed it: a law that learns from its torque uses it; the others ignore it."""

    def reset(self) -> None:
        """Return to the initial state: the law's (_reset), with the learned arrays of the last
        load_state in place of the initial ones; no torque held, no sample rejected."""
        self._reset()
        self._held[:] = 0.0
        if self._warm_start:
            arrays = self._state_arrays()
            for name, values in self._warm_start.items():
                arrays[name][...] = values

    def step(self, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray,
             qdd_ref: np.ndarray) -> np.ndarray:
        """Joint torque command (n,) N m for this sample: the law's, or the held torque if an input
        is not finite (_screen.py). ConfigError if an input is not n numbers."""
        entry = self._entry
        if entry is not None:     # the fastest path: one compiled call (docs/PERFORMANCE.md)
            tau = _empty(self._shape)
            try:
                if entry(self.mem, q, qd, q_ref, qd_ref, qdd_ref, tau):
                    return tau
            except TypeError:
                pass
        try:     # the fast path, inline: a few attribute reads (docs/PERFORMANCE.md)
            fits = (q.shape == qd.shape == q_ref.shape == qd_ref.shape == qdd_ref.shape == self._shape
                    and q.dtype is qd.dtype is q_ref.dtype is qd_ref.dtype is qdd_ref.dtype is _F8)
        except AttributeError:   # not arrays
            fits = False
        if not fits:
            q, qd, q_ref, qd_ref, qdd_ref = self._converted(q, qd, q_ref, qd_ref, qdd_ref)
        if self.screens_inputs:
            return self._step(q, qd, q_ref, qd_ref, qdd_ref)
        return self._screened(self._step, q, qd, q_ref, qd_ref, qdd_ref)

    @property
    def rejected_samples(self) -> int:
        """Samples since the last reset() whose inputs were not finite (the law did not see them)."""
        return int(self._held[-1])

    @abstractmethod
    def _reset(self) -> None:
        """Return the law to its initial internal state."""

    @abstractmethod
    def _step(self, q: np.ndarray, qd: np.ndarray, q_ref: np.ndarray, qd_ref: np.ndarray,
              qdd_ref: np.ndarray) -> np.ndarray:
        """The law: joint torque (n,) N m for these inputs, float64 arrays (n,) (finite unless
        screens_inputs)."""

    def _converted(self, *inputs: Any) -> tuple[np.ndarray, ...]:
        """The five inputs as float64 arrays (n,); ConfigError naming the first that is not n numbers."""
        return tuple(_as_input(name, value, self._shape) for name, value in zip(INPUTS, inputs))

    def _admit(self, q, qd, q_ref, qd_ref, qdd_ref) -> tuple[np.ndarray, ...]:
        """The inputs as step takes them, for another entry to the law (a reference path)."""
        return self._converted(q, qd, q_ref, qd_ref, qdd_ref)

    def _screened(self, law: Callable[..., np.ndarray], *inputs: np.ndarray) -> np.ndarray:
        """law(*inputs) if every input is finite, its torque held; else the held torque, counted."""
        held = self._held
        if _screen.finite(*inputs):
            tau = law(*inputs)
            held[:-1] = tau
            return tau
        held[-1] += 1.0
        return held[:-1].copy()

    def _state_arrays(self) -> dict[str, np.ndarray]:
        """The learned state: named arrays the law reads and updates in place (none by default)."""
        return {}

    def state_dict(self) -> dict[str, np.ndarray]:
        """A copy of the state arrays (docs/CONTROLLERS.md), `held` included: what save_state writes."""
        return {**{name: np.array(values) for name, values in self._state_arrays().items()},
                state_file.HELD: self._held.copy()}

    def save_state(self, path: str | Path) -> Path:
        """Write the learned state (weights, filters, the held torque) to an .npz file (state_file.py);
        returns the path written. ConfigError for a controller without learned state."""
        self._require_learned("save")
        return state_file.write(path, self._state_meta(), self.state_dict())

    def load_state(self, path: str | Path) -> None:
        """Continue from the state in `path` (save_state of a controller of the same name, joint count
        and state_options): the next step is the one the saver would have made. reset() then keeps
        the learned arrays (a warm start) and clears the rest. ConfigError for a mismatched file."""
        self._require_learned("load")
        arrays = state_file.read(path, self._state_meta(), self.state_options,
                                 {name: values.shape for name, values in self.state_dict().items()})
        for name, target in self._state_arrays().items():
            target[...] = arrays[name]
        self._held[:] = arrays[state_file.HELD]
        self._warm_start = {name: arrays[name] for name in self.learned}

    def _require_learned(self, what: str) -> None:
        if not self.learned:
            raise ConfigError(f"controller {self.name!r} has no learned state to {what}: its torque is a fixed "
                              f"function of the sample (state files are for {learned_controllers()})")

    def _state_meta(self) -> dict[str, Any]:
        return {"robot": self.robot.name, "n_joints": self.robot.n_joints, "controller": self.describe()}

    @classmethod
    def memory_bytes(cls, options: Any, n_joints: int) -> float:
        """Bytes the controller will allocate (weights, per-step work) with these options on an arm
        of n_joints, estimated before it is built; small and fixed unless a subclass says otherwise."""
        return 0.0

    def compiled(self) -> tuple[int, np.ndarray, np.ndarray, Any] | None:
        """(kind, state array, parameter array, nominal robot arrays) for the compiled loop (sim/compiled_loop.py),
        or None if this controller only runs in the Python loop."""
        return None

    def describe(self) -> dict[str, Any]:
        """Name, seed, where the gains come from and the options, as plain data (result metadata)."""
        return {"name": self.name, "seed": self.seed, "sample_time_s": self.sample_time_s,
                "gains": self.gains, "options": _plain(dataclasses.asdict(self.options))}


def _as_input(name: str, value: Any, shape: tuple[int]) -> np.ndarray:
    """`value` as a float64 array of `shape`; ConfigError naming the argument otherwise."""
    values = np.asarray(value)
    if values.dtype.kind not in "biuf":
        raise ConfigError(f"{name} must be {shape[0]} real numbers (one per joint), got {value!r}")
    if values.shape != shape:
        raise ConfigError(f"{name} must have shape {shape} (one value per joint), got shape {values.shape}")
    return np.ascontiguousarray(values, dtype=np.float64)


# The arms the tuned presets and defaults were found and checked on (docs/TUNING.md); every other arm,
# of any number of joints, takes the default-gain rule (gain_rule.py, docs/CONTROLLERS.md).
PRESET_ARMS = ("direct-drive", "puma560")


def has_presets(robot: Robot) -> bool:
    """Whether the tuned 3-joint presets are this robot's defaults: a 3-joint arm named in PRESET_ARMS."""
    return robot.n_joints == 3 and robot.name in PRESET_ARMS


def fill_per_joint(options: Any, robot: Robot, names: tuple[str, ...], tuned_3: Mapping[str, Any],
                   rule: Callable[[], Mapping[str, Any]]) -> Any:
    """`options` with each per-joint option of `names` left as None taken from tuned_3 (an arm with
    presets, has_presets) or rule() (any other), each checked to be n values > 0 (a number: one for
    every joint)."""
    n = robot.n_joints
    source = tuned_3 if has_presets(robot) else None
    values = {}
    for name in names:
        value = getattr(options, name)
        if value is None:
            source = source if source is not None else rule()
            value = source[name]
        values[name] = as_tuple(per_joint(name, value, n, positive=True))
    return dataclasses.replace(options, **values)


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


_REGISTRY: dict[str, type[Controller]] = {}


def register_controller(cls: type[Controller]) -> type[Controller]:
    """Class decorator: make a controller class available to make_controller under its name.

    Parameters
    ----------
    cls : type
        A Controller subclass; its `name` attribute is the name it is registered under (an earlier
        class of that name is replaced).

    Returns
    -------
    type
        `cls` itself, registered.
    """
    _REGISTRY[cls.name] = cls
    return cls


def _plugin(name: str, cls: Any) -> type[Controller]:
    """The class of a controller plug-in named `name` (ConfigError if it is not one)."""
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ConfigError(f"{cls!r} is not a Controller subclass")
    if getattr(cls, "name", None) != name:
        raise ConfigError(f"the entry point is named {name!r} but the class is named {getattr(cls, 'name', None)!r}")
    return cls


def _load_plugins() -> None:
    _plugins.load(_plugins.CONTROLLER_GROUP, _REGISTRY, _plugin)


def controller_names() -> list[str]:
    """The names of the registered controllers, plug-ins (the nnsmc.controllers entry points) included.

    Returns
    -------
    list of str
        The names make_controller takes, in registration order ("pd" first, then the paper's four,
        the other baselines, the plug-ins).
    """
    _load_plugins()
    return list(_REGISTRY)


def learned_controllers() -> list[str]:
    """The registered controllers with a learned state (save_state / load_state)."""
    return [name for name in controller_names() if _REGISTRY[name].learned]


def controller_options(name: str) -> type:
    """The Options dataclass of a registered controller."""
    return controller_class(name).Options


def controller_class(name: str) -> type[Controller]:
    _load_plugins()
    if name not in _REGISTRY:
        raise ConfigError(f"unknown controller {name!r}; known: {controller_names()}")
    return _REGISTRY[name]


def build_options(options_type: type, given: dict[str, Any], *, what: str) -> Any:
    """Instantiate an Options dataclass, rejecting unknown keys with the list of allowed ones."""
    reject_unknown("option", given, [f.name for f in dataclasses.fields(options_type)], f" for {what}")
    return options_type(**given)


def make_controller(name: str, robot: Robot | None = None, seed: int = 0, *,
                    sample_time_s: float = DEFAULT_SAMPLE_TIME_S, **options: Any) -> Controller:
    """Build a registered controller on a nominal model.

    Parameters
    ----------
    name : str
        A registered controller's name (controller_names()).
    robot : Robot, optional
        The nominal model the law is built on (never the plant's); default default_robot().
    seed : int, default 0
        Seed of the initial weights (the learned controllers), >= 0.
    sample_time_s : float, default DEFAULT_SAMPLE_TIME_S (0.002)
        The control period, s, > 0.
    **options
        Fields of the controller's Options dataclass (docs/CONTROLLERS.md gives each controller's
        gains and their units); gains not given come from its preset or the default-gain rule.

    Returns
    -------
    Controller
        The controller, in its initial state.

    Raises
    ------
    ConfigError
        If the name is not registered, an option is unknown or invalid, robot is not a Robot, or the
        controller would need more memory than is available.
    """
    cls = controller_class(name)
    opts = build_options(cls.Options, options, what=f"controller {name!r}")
    robot = default_robot() if robot is None else typed("robot", robot, Robot, "an nnsmc.Robot")
    require_memory(f"controller {name!r} with these options", cls.memory_bytes(opts, robot.n_joints))
    return cls(robot, opts, seed=seed, sample_time_s=sample_time_s)

