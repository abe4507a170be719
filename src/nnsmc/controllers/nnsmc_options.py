"""The options of the four neural-network sliding-mode controllers (nnsmc.py): their presets
("tuned", "paper", "paper-si", and a built-in arm's corrections) and their resolution for an arm:
values left unset filled from the preset or the default-gain rule (gain_rule.py), then checked.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from .._validation import as_tuple, finite_float, integer, per_joint, positive_float, vector
from ..errors import ConfigError
from ..model.robot import Robot
from . import gain_rule
from .base import has_presets
from .nn import OUTPUT_ACTIVATIONS

GAIN_FIELDS = ("kp", "kv", "d", "eta")
COMPUTE_DELAYS = (0, 1)
LEARNING_ORDERS = ("control_first", "learn_first")
NOMINAL_INERTIAS = ("constant", "configuration")
ACCELERATION_ESTIMATES = ("filtered", "raw")


@dataclass(frozen=True)
class NNSMCOptions:
    """Options of the four controllers (docs/CONTROLLERS.md). Values left as None come from `preset`
    ("tuned", "paper" or "paper-si"), then from the defaults below; an option given explicitly that
    has no effect in the resulting configuration is a ConfigError. The presets' gains are for the
    3-joint arms; "tuned" holds on the arms it was tuned on (direct-drive, puma560: base.has_presets) and
    takes kp, kv, d, eta and the input matrix's reading from the default-gain rule (gain_rule.py) on any
    other; "paper" / "paper-si" keep only their reading on an arm of n != 3 joints (the gains must then
    be given).

    Gains: kp, kv, d (n,) > 0: G = [Kp Kv] and D of Eq. (20) / (30); eta (3,) > 0: learning rate per
    joint (n: the arm's joints); hidden: hidden neurons per network (CNNSMC 60 in Eq. 23-24, 80 in
    Section 2.2; DNNSMC 5).
    The reading of what the paper leaves open (its units and scalings):
      output_activation "linear" or "tanh": N = s net or N = s tanh(net) (g of Eq. 23, 33);
      output_scale (s_p, s_v) > 0 (a number: both): the scale of the position block N_p and of the
        velocity block N_v (default (1, 1); (1000, 1000) with tanh);
      input_scale (3,) > 0: divisors of the network inputs, angle q [rad], velocity qd [rad/s] and
        position error q_ref - q [rad] (default (1, 1, 1): SI units);
      learning_order "control_first" (u from the sample's network pass, then one learning step) or
        "learn_first" (the learning step, then u from the updated weights) (Fig. 1);
      acceleration "filtered" (backward difference of the estimated velocity, first-order low-pass
        at accel_cutoff_hz, default 40 Hz) or "raw" (the backward difference alone), for sigma_dot.
      nominal_inertia "constant" (the paper: Mhat = M(nominal_pose_rad)) or "configuration" (Mhat =
        M(q) of the nominal model at the measured q, each period); full controllers only;
      identity_inertia mu > 0: the simplified laws' input matrix mu I, kg m^2 (default 1: SI units);
      compute_delay_samples 0 or 1: 1 applies the torque computed from sample k at sample k + 1 (zero
        torque at the first sample), the computation taking most of a period (the paper's 1.05-1.75 ms
        of 2 ms); default 0: applied at once.
    nominal_pose_rad (n,): the pose whose M(q) gives the constant Mhat / Jhat_k (default 0.5 rad each
    on the preset arms, the middle of the position limits on any other; full controllers, constant
    nominal inertia only); learning: False freezes the initial random weights; init_range: weights
    uniform in +-init_range.
    """

    preset: str = "tuned"
    kp: tuple[float, ...] | None = None
    kv: tuple[float, ...] | None = None
    d: tuple[float, ...] | None = None
    eta: tuple[float, ...] | None = None
    hidden: int | None = None
    output_activation: str | None = None
    output_scale: float | tuple[float, float] | None = None
    input_scale: tuple[float, float, float] | None = None
    learning_order: str | None = None
    acceleration: str | None = None
    accel_cutoff_hz: float | None = None
    nominal_inertia: str | None = None
    identity_inertia: float | None = None
    compute_delay_samples: int | None = None
    nominal_pose_rad: tuple[float, ...] | None = None
    learning: bool = True
    init_range: float = 1.0


_PAPER_CENTRALIZED = {"kp": (100.0, 100.0, 100.0), "kv": (60.0, 60.0, 60.0), "d": (20.0, 30.0, 30.0),
                      "eta": (1e-8, 1e-8, 1e-8), "hidden": 60}
_PAPER_DECENTRALIZED = {"kp": (115.0, 150.0, 180.0), "kv": (25.0, 40.0, 20.0), "d": (15.0, 23.0, 20.0),
                        "eta": (4e-7, 6e-6, 6e-6), "hidden": 5}

# The reading in SI units: inputs in rad, rad/s, rad, linear unscaled outputs, control then learning,
# the acceleration filtered at 40 Hz: the defaults of every option left open.
SI_READING: dict[str, Any] = {"output_activation": "linear", "input_scale": (1.0, 1.0, 1.0),
                              "learning_order": "control_first", "acceleration": "filtered",
                              "accel_cutoff_hz": 40.0, "nominal_inertia": "constant", "identity_inertia": 1.0,
                              "compute_delay_samples": 0}
_DEFAULT_OUTPUT_SCALE = {"linear": (1.0, 1.0), "tanh": (1000.0, 1000.0)}
# The reading under which the published gains are used ("paper"), chosen by the reading search
# (examples/study-readings*.toml, docs/RESULTS.md): inputs normalised, learning before control, the
# raw acceleration, linear outputs scaled per block, with output scales per controller (no common
# scale serves both families' published learning rates, and SCNNSMC, whose input matrix is the
# identity rather than CNNSMC's Mhat, is broken by CNNSMC's: its initial output saturates every joint).
# CNNSMC's and DNNSMC's were chosen by stages 2-3 of the search; SDNNSMC keeps DNNSMC's; SCNNSMC's by
# the same two stages run for it (examples/study-readings-scnnsmc*.toml: the lowest mean distance to
# the paper over seeds 0-9 of the ten closest of stage 2's grid).
PAPER_READING: dict[str, Any] = {"output_activation": "linear", "input_scale": (1.0, 2.0, 0.1),
                                 "learning_order": "learn_first", "acceleration": "raw",
                                 "nominal_inertia": "constant", "identity_inertia": 1.0,
                                 "compute_delay_samples": 0}
PAPER_OUTPUT_SCALE: dict[str, tuple[float, float]] = {"cnnsmc": (3.0, 50.0), "dnnsmc": (1.0, 5.0),
                                                      "scnnsmc": (0.1, 15.0), "sdnnsmc": (1.0, 5.0)}


def _preset(gains: dict[str, Any], reading: dict[str, Any], **tuned: Any) -> dict[str, Any]:
    return {**gains, **reading, **tuned}


# "paper": the published gains of Section 2.1 under the reading PAPER_READING, each controller with
# its own output scale (PAPER_OUTPUT_SCALE); the paper reports no gains for the simplified
# controllers, which take their full counterpart's. "paper-si": the same gains in
# SI units, unscaled (SI_READING). "tuned": Kp, Kv and hidden of the paper, D and eta found by
# `nnsmc tune`, the one procedure of every controller's defaults (docs/TUNING.md), written to the last
# digit: a learning controller's runs can change at rounding level (docs/PERFORMANCE.md).
PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {name: _preset(gains, PAPER_READING, output_scale=PAPER_OUTPUT_SCALE[name])
              for name, gains in (("cnnsmc", _PAPER_CENTRALIZED), ("scnnsmc", _PAPER_CENTRALIZED),
                                  ("dnnsmc", _PAPER_DECENTRALIZED), ("sdnnsmc", _PAPER_DECENTRALIZED))},
    "paper-si": {"cnnsmc": _preset(_PAPER_CENTRALIZED, SI_READING),
                 "scnnsmc": _preset(_PAPER_CENTRALIZED, SI_READING),
                 "dnnsmc": _preset(_PAPER_DECENTRALIZED, SI_READING),
                 "sdnnsmc": _preset(_PAPER_DECENTRALIZED, SI_READING)},
    "tuned": {
        "cnnsmc": _preset(_PAPER_CENTRALIZED, SI_READING,
                          d=(60.0606959125436, 184.18613413180037, 640.6474230671317),
                          eta=(7.615770236481167e-07, 7.615770236481167e-07, 3.8078851182405835e-07)),
        "dnnsmc": _preset(_PAPER_DECENTRALIZED, SI_READING,
                          d=(43.771042011107674, 134.2311955007302, 466.89111478514855),
                          eta=(7.021736060408792e-06, 4.388585037755493e-06, 5.485731297194366e-07)),
        "scnnsmc": _preset(_PAPER_CENTRALIZED, SI_READING, d=(80.0, 480.0, 64.0), eta=(1e-6, 1e-6, 1.2e-7)),
        "sdnnsmc": _preset(_PAPER_DECENTRALIZED, SI_READING,
                           d=(15.000000000000002, 184.0, 80.0),
                           eta=(1.28e-05, 5.656854249492381e-06, 1.4142135623730952e-07)),
    },
}


# "tuned" on a built-in arm without presets: the default-gain rule's values but these, where the rule's
# do not complete the `paper` scenario (docs/CONTROLLERS.md). On the Pelican the rule's learning rate
# diverges SCNNSMC at the first payload step for seeds 0-3; 0.03 times it, the largest of 1, 0.3, 0.1,
# 0.03 that completed seeds 0-3, is written to the last digit. On the Panda the rule's SCNNSMC leaves the
# arm at 0.63 s; `nnsmc tune --robot panda --controllers scnnsmc` (defaults: seeds 0-2, 30 draws, 2
# descents of 80) found these d and eta, as it prints them, which complete seeds 3-22 it did not see.
ARM_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "pelican": {"scnnsmc": {"eta": (3.5800695378837714e-09, 1.0160275841529747e-07)}},
    "panda": {"scnnsmc": {"d": (5578.0, 1.604e4, 1372.0, 4585.0, 867.5, 274.8, 42.49),
                          "eta": (6.451e-06, 9.553e-06, 1.538e-06, 8.966e-07, 1.018e-06, 5.089e-07, 1.018e-06)}},
}


def _choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return value


def _reject_without_effect(given: dict[str, Any], values: dict[str, Any], simplified: bool) -> None:
    """ConfigError for an option given explicitly that the resolved configuration does not use."""
    unused = []
    if not values["learning"]:
        unused += [(n, "learning = false") for n in ("eta", "learning_order", "acceleration", "accel_cutoff_hz")]
    if values["acceleration"] == "raw":
        unused.append(("accel_cutoff_hz", "acceleration = 'raw'"))
    if simplified:
        unused += [(n, "a simplified controller (its input matrix is the identity)")
                   for n in ("nominal_pose_rad", "nominal_inertia")]
    else:
        unused.append(("identity_inertia", "a full controller (its input matrix is the nominal inertia)"))
        if values["nominal_inertia"] == "configuration":
            unused.append(("nominal_pose_rad", "nominal_inertia = 'configuration'"))
    for name, why in unused:
        if given.get(name) is not None:
            raise ConfigError(f"option {name!r} has no effect with {why}; remove it")


def _preset_values(options: NNSMCOptions, controller: str, robot: Robot, sample_time_s: float,
                   centralized: bool, simplified: bool) -> dict[str, Any]:
    """The preset's values for this arm. "tuned": as written on the arms it was tuned on (has_presets),
    on any other the gains of the default-gain rule (and ARM_PRESETS' for a built-in arm). "paper" /
    "paper-si": as written on a 3-joint arm, without gains on any other (they must be given)."""
    if options.preset not in PRESETS:
        raise ConfigError(f"preset must be one of {sorted(PRESETS)}, got {options.preset!r}")
    base = PRESETS[options.preset][controller]
    n = robot.n_joints
    if options.preset == "tuned" and not has_presets(robot):
        signal = gain_rule.learning_signal(*(base[name] for name in GAIN_FIELDS))
        return {**base, **gain_rule.nnsmc_gains(robot, sample_time_s, signal, centralized=centralized,
                                                simplified=simplified),
                **ARM_PRESETS.get(robot.name, {}).get(controller, {})}
    if n == 3:
        return base
    missing = [name for name in GAIN_FIELDS if getattr(options, name) is None]
    if missing:
        raise ConfigError(f"preset {options.preset!r} holds the paper's gains of a 3-joint arm, and this arm has "
                          f"{n} joints: give {missing} (one value per joint), or use preset 'tuned' (the "
                          f"default-gain rule, docs/CONTROLLERS.md)")
    return {name: value for name, value in base.items() if name not in GAIN_FIELDS}


def resolve_options(options: NNSMCOptions, controller: str, robot: Robot, sample_time_s: float, *,
                    centralized: bool = True, simplified: bool = False) -> NNSMCOptions:
    """Fill values left as None from the controller's preset for this arm, then the defaults, and
    validate them."""
    base = _preset_values(options, controller, robot, sample_time_s, centralized, simplified)
    n = robot.n_joints
    given = {f.name: getattr(options, f.name) for f in fields(options)}
    values = {name: base.get(name) if value is None else value for name, value in given.items()}
    for name in GAIN_FIELDS:
        values[name] = as_tuple(per_joint(name, values[name], n, positive=True))
    values["hidden"] = integer("hidden", values["hidden"], low=1)
    if not isinstance(values["learning"], bool):
        raise ConfigError(f"learning must be true or false, got {values['learning']!r}")
    values["output_activation"] = _choice("output_activation", values["output_activation"], OUTPUT_ACTIVATIONS)
    if values["output_scale"] is None:
        values["output_scale"] = _DEFAULT_OUTPUT_SCALE[values["output_activation"]]
    values["output_scale"] = as_tuple(vector("output_scale", values["output_scale"], 2, positive=True))
    values["input_scale"] = as_tuple(vector("input_scale", values["input_scale"], 3, positive=True))
    values["learning_order"] = _choice("learning_order", values["learning_order"], LEARNING_ORDERS)
    values["nominal_inertia"] = _choice("nominal_inertia", values["nominal_inertia"], NOMINAL_INERTIAS)
    values["identity_inertia"] = positive_float("identity_inertia", values["identity_inertia"])
    delay = 0 if values["compute_delay_samples"] is None else values["compute_delay_samples"]
    if isinstance(delay, bool) or delay not in COMPUTE_DELAYS:
        raise ConfigError(f"compute_delay_samples must be one of {list(COMPUTE_DELAYS)}, got {delay!r}")
    values["compute_delay_samples"] = int(delay)
    values["acceleration"] = _choice("acceleration", values["acceleration"], ACCELERATION_ESTIMATES)
    if values["acceleration"] == "raw":
        values["accel_cutoff_hz"] = None
    else:
        values["accel_cutoff_hz"] = positive_float("accel_cutoff_hz", values["accel_cutoff_hz"]
                                                   if values["accel_cutoff_hz"] is not None else 40.0)
    if values["nominal_pose_rad"] is None:
        values["nominal_pose_rad"] = 0.5 if has_presets(robot) else robot.position_limits_rad.mean(axis=1)
    values["nominal_pose_rad"] = as_tuple(per_joint("nominal_pose_rad", values["nominal_pose_rad"], n))
    values["init_range"] = finite_float("init_range", values["init_range"], low=0.0)
    _reject_without_effect(given, values, simplified)
    return NNSMCOptions(**values)


def _hidden(options: NNSMCOptions, controller: str) -> int:
    """Hidden neurons per network: given, or the preset's (the same for every arm)."""
    if options.preset not in PRESETS:
        raise ConfigError(f"preset must be one of {sorted(PRESETS)}, got {options.preset!r}")
    hidden = options.hidden if options.hidden is not None else PRESETS[options.preset][controller]["hidden"]
    return integer("hidden", hidden, low=1)
