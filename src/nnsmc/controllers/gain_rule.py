"""The default-gain rule of every controller on an arm without tuned presets (docs/CONTROLLERS.md).

The tuned defaults and presets of the controllers are for the 3-joint arms they were tuned and checked
on (direct-drive, puma560: base.PRESET_ARMS; docs/TUNING.md). On any other arm, of any number of
joints, the values left unset come from one per-joint bandwidth w_j (rad/s), taken from the nominal
model:

    M_jj  = diag M(q_mid)_j,  q_mid the middle of the position limits      (kg m^2)
    w_j   = min( sqrt(tau_max_j / (M_jj E_SAT)),  W_TS / Ts )             (rad/s)

the bandwidth at which the stiffness M_jj w_j^2 reaches the torque limit tau_max_j at a position
error of E_SAT = 0.1 rad, capped at W_TS / Ts (w Ts <= 0.1: ten samples per time constant). On the
direct-drive arm the rule gives w = (28.7, 23.4, 49.0), the bandwidths behind the 3-joint PD
design (kp = 2500, 2500, 900). Each law then places its poles at w_j (critical damping):

    PD         kp = M_jj w^2,   kd = 2 M_jj w                  (N m/rad, N m s/rad)
    CTC        kp = w^2,        kd = 2 w                       (1/s^2, 1/s)
    SMC        lam = w,  kd = M_jj w,  k = K_FRACTION tau_max   (s decays at w on the surface)
    adaptive   lam = w / 2,  kv = 2 M_jj w (Kv r a PD of stiffness M_jj w^2, damping 2 M_jj w);
               f = F_FRACTION f_3 (the 3-joint arm's tuned f), g and hidden as on the 3-joint arm
    NNSMC      kv = 1,  kp = w / 2 (the surface e_dot + (w/2) e),  d = 2 w  (d = 2 (M_jj / mu) w for
               the simplified laws, whose input matrix is mu I),
               eta_j = ETA_FRACTION L r_j / (kappa^KAPPA_POWER |(kp_j, kv_j)| kp_j d_j), per law,
               r_j = M_jj / mu for the simplified laws (RATE_PER_INERTIA), 1 for the full ones;
               the full laws keep the paper's constant Mhat = M(q_mid) (or its diagonal) where its
               kappa <= KAPPA_CONSTANT, and take M(q) (its diagonal) at the measured q elsewhere
               (nominal_inertia = "configuration"); the simplified ones mu = min_j M_jj
               (identity_inertia)

so that, with the network's estimate exact, the law is a PD of stiffness M_jj w^2 and damping
2 M_jj w (critical) about the reference. L is the learning-signal magnitude of the controller's tuned
3-joint preset per radian of error at rest: the output signals of joint j, eta_j (kp_j, kv_j)
(d_j sigma_j + sigma_dot_j), have for a unit error at rest the norm eta_j |(kp_j, kv_j)| d_j kp_j, and
L is its mean over the preset's joints. At the full magnitude the networks diverge on the test arms
of 2 and 7 joints (the rule's surface, w / 2 = 12..25 1/s, is far steeper than the presets' 1.7..9
1/s). ETA_FRACTION, KAPPA_POWER and RATE_PER_INERTIA were chosen per law on generated arms of the
tuning seeds, mismatched (examples/gain_rule_search.py; docs/TUNING.md, "The default-gain rule"):
the candidate with the largest share at the law's target (within 0.1 mm for the full laws, a run
counting only if it completed; within 1 mm for the simplified ones, among the candidates that
complete 95 %) that keeps the aim on every built-in arm that reached it. CNNSMC keeps 0.1 and
kappa^2; DNNSMC, whose best learning rate on those arms fell only about as 1/kappa, takes 0.15 and
kappa^0.5; both simplified laws learn M_jj / mu times faster on their heavier joints, whose outputs
must be M_jj / mu times larger (the input matrix is mu I), at 0.03. On the Panda, whose `paper`
reference passes kappa = 13-32 (joints 1 and 3 aligned near q2 = 0), DNNSMC and SCNNSMC miss the aim
at every rate tried: they leave the arm at these rates, and saturated its motors for most of the
run, 17-130 mm off, at the slower ones (SCNNSMC takes the Panda's own tuned gains there,
nnsmc_options.ARM_PRESETS).

kappa, the coupling factor, is the median over N_POSES poses drawn uniformly in the position limits
(seeded) of the largest eigenvalue of M(q)^-1 Mhat(q), Mhat the law's input matrix at q: 1 for the
centralized law with a configuration inertia on its exact nominal model, above 1 where a constant,
the diagonal or mu I misses the arm's variation or coupling. KAPPA_CONSTANT = 2 is the stability
condition of time-delay estimation, |I - M^-1 Mhat| < 1, i.e. eig(M^-1 Mhat) in (0, 2): the error of
an estimate made with Mhat does not grow from one sample to the next.
A change dN of the network's estimate changes the learning signal by -Kv M^-1 Mhat Kv^-1 dN (the
estimate also stands in for dB u, Eq. 12), so a learning rate safe at kappa = 1 is kappa times too
fast along the most coupled direction, whose error then also feeds kappa times back.
"""

from __future__ import annotations

import numpy as np

from ..model.dynamics import mass_matrix
from ..model.robot import Robot

E_SAT_RAD = 0.1        # position error at which the stiffness M_jj w^2 reaches the torque limit
W_TS = 0.1             # the cap on w Ts
K_FRACTION = 0.01      # SMC switching gain, a fraction of the torque limit
F_FRACTION = 0.1       # adaptive output-layer learning rate, a fraction of the 3-joint arm's tuned f
# NNSMC learning rate: a fraction of the 3-joint presets' learning-signal magnitude, and the power of
# the coupling factor it is divided by, per law (docs/TUNING.md, "The default-gain rule")
ETA_FRACTION = {"cnnsmc": 0.1, "dnnsmc": 0.15, "scnnsmc": 0.03, "sdnnsmc": 0.03}
KAPPA_POWER = {"cnnsmc": 2.0, "dnnsmc": 0.5, "scnnsmc": 2.0, "sdnnsmc": 2.0}
RATE_PER_INERTIA = ("scnnsmc", "sdnnsmc")   # laws whose eta_j keeps d_j's M_jj / mu: heavier joints learn faster
N_POSES = 64           # poses of the coupling factor's median
KAPPA_CONSTANT = 2.0   # the largest coupling factor at which the rule keeps the paper's constant Mhat


def nominal_inertia(robot: Robot) -> np.ndarray:
    """(n,) M_jj at the middle of the position limits, kg m^2 (kg for a prismatic joint)."""
    return np.diag(mass_matrix(robot, robot.position_limits_rad.mean(axis=1))).copy()


def bandwidth(robot: Robot, sample_time_s: float) -> np.ndarray:
    """(n,) w_j = min(sqrt(tau_max_j / (M_jj E_SAT)), W_TS / Ts), rad/s."""
    return np.minimum(np.sqrt(robot.torque_limits_Nm / (nominal_inertia(robot) * E_SAT_RAD)),
                      W_TS / sample_time_s)


def pd_gains(robot: Robot, sample_time_s: float) -> dict[str, tuple[float, ...]]:
    m, w = nominal_inertia(robot), bandwidth(robot, sample_time_s)
    return {"kp": _t(m * w * w), "kd": _t(2.0 * m * w)}


def ctc_gains(robot: Robot, sample_time_s: float) -> dict[str, tuple[float, ...]]:
    w = bandwidth(robot, sample_time_s)
    return {"kp": _t(w * w), "kd": _t(2.0 * w)}


def smc_gains(robot: Robot, sample_time_s: float) -> dict[str, tuple[float, ...]]:
    m, w = nominal_inertia(robot), bandwidth(robot, sample_time_s)
    return {"lam": _t(w), "kd": _t(m * w), "k": _t(K_FRACTION * robot.torque_limits_Nm)}


def adaptive_gains(robot: Robot, sample_time_s: float) -> dict[str, tuple[float, ...]]:
    m, w = nominal_inertia(robot), bandwidth(robot, sample_time_s)
    return {"lam": _t(w / 2.0), "kv": _t(2.0 * m * w)}


def adaptive_rate(tuned_f: float) -> float:
    """f = F_FRACTION f_3: on the generated arms of the tuning seeds, mismatched, the 3-joint arm's
    tuned f completed 88 % of the runs (the output layer's torque estimate overshooting on the 6- and
    7-joint arms), a tenth of it every one, a hundredth 88 % (docs/TUNING.md, "The default-gain rule")."""
    return F_FRACTION * tuned_f


def learning_signal(kp, kv, d, eta) -> float:
    """L = mean_j eta_j |(kp_j, kv_j)| d_j kp_j: the output signals' norm per radian of error at rest."""
    kp, kv, d, eta = (np.asarray(x, dtype=float) for x in (kp, kv, d, eta))
    return float(np.mean(eta * np.hypot(kp, kv) * d * kp))


def identity_inertia(robot: Robot) -> float:
    """mu = min_j M_jj, the simplified laws' input matrix mu I, kg m^2."""
    return float(nominal_inertia(robot).min())


def sampled_inertias(robot: Robot) -> np.ndarray:
    """(N_POSES, n, n) M(q) at the coupling factor's poses, drawn uniformly in the position limits
    (seeded)."""
    low, high = robot.position_limits_rad.T
    poses = np.random.default_rng(0).uniform(low, high, (N_POSES, robot.n_joints))
    return np.array([mass_matrix(robot, q) for q in poses])


def coupling(robot: Robot, *, centralized: bool, simplified: bool, nominal_inertia: str = "configuration",
             inertias: np.ndarray | None = None) -> float:
    """kappa = median over N_POSES seeded poses q of max eig(M(q)^-1 Mhat(q)), Mhat the law's input
    matrix at q: M (centralized) or diag M (decentralized) at q ("configuration") or at the middle of
    the limits ("constant"), mu I (simplified); `inertias`: sampled_inertias(robot), if already known."""
    inertias = sampled_inertias(robot) if inertias is None else inertias
    mu = identity_inertia(robot)
    middle = mass_matrix(robot, robot.position_limits_rad.mean(axis=1))
    largest = []
    for m in inertias:
        nominal = m if nominal_inertia == "configuration" else middle
        m_hat = mu * np.eye(robot.n_joints) if simplified else nominal if centralized else np.diag(np.diag(nominal))
        largest.append(np.linalg.eigvals(np.linalg.solve(m, m_hat)).real.max())
    return float(np.median(largest))


def law_name(*, centralized: bool, simplified: bool) -> str:
    """The NNSMC law of the two choices: "cnnsmc", "dnnsmc", "scnnsmc" or "sdnnsmc"."""
    return f"{'s' if simplified else ''}{'c' if centralized else 'd'}nnsmc"


def nnsmc_gains(robot: Robot, sample_time_s: float, signal: float, *, centralized: bool,
                simplified: bool) -> dict[str, object]:
    """kp, kv, d, eta and the input matrix's reading of the rule, eta from the preset's
    learning-signal magnitude `signal` (L)."""
    law = law_name(centralized=centralized, simplified=simplified)
    w = bandwidth(robot, sample_time_s)
    kv = np.ones_like(w)
    kp = w / 2.0
    mu = identity_inertia(robot)
    d = 2.0 * w * (nominal_inertia(robot) / mu if simplified else 1.0)
    inertias = sampled_inertias(robot)
    if simplified:
        reading = {"identity_inertia": mu}
        kappa = coupling(robot, centralized=centralized, simplified=True, inertias=inertias)
    else:
        kappa = coupling(robot, centralized=centralized, simplified=False, nominal_inertia="constant",
                         inertias=inertias)
        reading = {"nominal_inertia": "constant" if kappa <= KAPPA_CONSTANT else "configuration"}
        if reading["nominal_inertia"] == "configuration":
            kappa = coupling(robot, centralized=centralized, simplified=False, inertias=inertias)
    per_inertia = nominal_inertia(robot) / mu if law in RATE_PER_INERTIA else 1.0
    eta = ETA_FRACTION[law] * signal * per_inertia / (kappa ** KAPPA_POWER[law] * np.hypot(kp, kv) * kp * d)
    return {"kp": _t(kp), "kv": _t(kv), "d": _t(d), "eta": _t(eta), **reading}


def _t(x: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in x)
