"""The robot files shipped in nnsmc/data/robots, checked with MuJoCo alone against their published
models: the Pelican against Kelly, Santibanez and Loria's closed-form model, the Panda against an
independent Lagrangian from Franka's modified DH table and Gaz et al.'s parameter tables, and
against Gaz et al.'s own generated code, the UR5's kinematics against Universal Robots' DH table.
Sources and choices: the comments in the files, docs/ROBOT.md."""

from __future__ import annotations

from importlib.resources import files

import mujoco
import numpy as np
import pytest
from _helpers import close_rel

FILES = ("pelican", "panda", "ur5", "fr3")
G = 9.81


def _model(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(files("nnsmc") / "data" / "robots" / f"{name}.xml"))


def _dynamics(model: mujoco.MjModel, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo's M(q) (armature included), gravity g(q) and bias c(q, qd) + g(q) = qfrc_bias."""
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = q, 0.0
    mujoco.mj_forward(model, data)
    m = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m)
    gravity = data.qfrc_bias.copy()
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    return m, gravity, data.qfrc_bias.copy()


@pytest.mark.parametrize("name", FILES)
def test_file_follows_the_loader_conventions(name):
    model = _model(name)
    n = model.njnt
    assert model.nv == n and model.nbody == n + 1                      # a fixed-base chain, one joint a body
    assert list(model.jnt_bodyid) == list(range(1, n + 1))
    assert list(model.body_parentid[1:]) == list(range(n))
    assert np.all(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE) and np.all(model.jnt_limited == 1)
    assert np.all(model.jnt_range[:, 0] < model.jnt_range[:, 1])
    assert np.all(model.body_mass[1:] > 0) and model.ngeom == 0
    assert model.nu == n and list(model.actuator_trnid[:, 0]) == list(range(n))
    assert np.all(model.actuator_gear[:, 0] == 1.0) and np.all(model.actuator_ctrllimited == 1)
    assert np.all(model.actuator_ctrlrange[:, 0] == -model.actuator_ctrlrange[:, 1])
    speed = model.numeric("speed_limit_rad_s")
    assert speed.size == n and np.all(speed.data > 0)
    assert model.site("tip").bodyid[0] == n
    np.testing.assert_array_equal(model.opt.gravity, [0.0, 0.0, -G])


# --- Pelican: Kelly, Santibanez, Loria (2005), Table 5.1 and the model of Sec. 5.3 -----------------

L1, LC1, LC2, M1, M2, I1, I2 = 0.26, 0.0983, 0.0229, 6.5225, 2.0458, 0.1213, 0.0116


def _pelican_book(q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The book's M(q), g(q) and C(q, qd) qd + g(q)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    m11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m = np.array([[m11, m12], [m12, M2 * LC2**2 + I2]])
    h = M2 * L1 * LC2 * s2
    coriolis = np.array([[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]])
    s12 = np.sin(q[0] + q[1])
    g = np.array([(M1 * LC1 + M2 * L1) * G * np.sin(q[0]) + M2 * LC2 * G * s12, M2 * LC2 * G * s12])
    return m, g, coriolis @ qd + g


def test_pelican_matches_the_books_model_at_random_states():
    model = _model("pelican")
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-6.0, 6.0, 2)
        ours, book = _dynamics(model, q, qd), _pelican_book(q, qd)
        for what, a, b in zip(("M", "g", "bias"), ours, book):
            assert close_rel(a, b, 1e-10), (what, q, qd, a, b)


def test_pelican_limits_and_friction_are_the_books():
    model = _model("pelican")
    np.testing.assert_array_equal(model.actuator_ctrlrange[:, 1], [150.0, 15.0])
    np.testing.assert_array_equal(model.dof_damping, [2.288, 0.175])
    np.testing.assert_array_equal(model.dof_frictionloss, [7.17, 1.734])
    np.testing.assert_array_equal(model.dof_armature, 0.0)


# --- Panda: Franka's modified DH table, Gaz et al. (2019) supplementary Tables VIII and IX ----------

DH = ((0.0, 0.333, 0.0), (0.0, 0.0, -np.pi / 2), (0.0, 0.316, np.pi / 2), (0.0825, 0.0, np.pi / 2),
      (-0.0825, 0.384, -np.pi / 2), (0.0, 0.0, np.pi / 2), (0.088, 0.0, np.pi / 2))      # (a, d, alpha)
FLANGE_D = 0.107
MASS = (4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522)
COM = ((3.875e-03, 2.081e-03, 0.0), (-3.141e-03, -2.872e-02, 3.495e-03), (2.7518e-02, 3.9252e-02, -6.6502e-02),
       (-5.317e-02, 1.04419e-01, 2.7454e-02), (-1.1953e-02, 4.1065e-02, -3.8437e-02),
       (6.0149e-02, -1.4117e-02, -1.0517e-02), (1.0517e-02, -4.252e-03, 6.1597e-02))
INERTIA = ((7.0337e-01, -1.3900e-04, 6.7720e-03, 7.0661e-01, 1.9169e-02, 9.1170e-03),      # xx xy xz yy yz zz
           (7.9620e-03, -3.9250e-03, 1.0254e-02, 2.8110e-02, 7.0400e-04, 2.5995e-02),
           (3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02),
           (2.5853e-02, 7.7960e-03, -1.3320e-03, 1.9552e-02, 8.6410e-03, 2.8323e-02),
           (3.5549e-02, -2.1170e-03, -4.0370e-03, 2.9474e-02, 2.2900e-04, 8.6270e-03),
           (1.9640e-03, 1.0900e-04, -1.1580e-03, 4.3540e-03, 3.4100e-04, 5.4330e-03),
           (1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03))


def _link_frames(q) -> list[np.ndarray]:
    """(4, 4) base-to-link-i transforms, T_i = T_{i-1} RotX(alpha_i) TransX(a_i) RotZ(q_i) TransZ(d_i)."""
    frames, t = [], np.eye(4)
    for (a, d, alpha), qi in zip(DH, q):
        ca, sa, cq, sq = np.cos(alpha), np.sin(alpha), np.cos(qi), np.sin(qi)
        t = t @ np.array([[cq, -sq, 0, a], [sq * ca, cq * ca, -sa, -sa * d],
                          [sq * sa, cq * sa, ca, ca * d], [0, 0, 0, 1]])
        frames.append(t)
    return frames


def _panda_lagrangian_m_g(q) -> tuple[np.ndarray, np.ndarray]:
    """M(q) = sum_i m_i Jv_i^T Jv_i + Jw_i^T R_i I_i R_i^T Jw_i and g(q) = -sum_i m_i Jv_i^T g0."""
    frames = _link_frames(q)
    m, g = np.zeros((7, 7)), np.zeros(7)
    for i, t in enumerate(frames):
        r = t[:3, :3]
        com = t[:3, :3] @ np.array(COM[i]) + t[:3, 3]
        jv, jw = np.zeros((3, 7)), np.zeros((3, 7))
        for j in range(i + 1):
            z, o = frames[j][:3, 2], frames[j][:3, 3]
            jv[:, j], jw[:, j] = np.cross(z, com - o), z
        xx, xy, xz, yy, yz, zz = INERTIA[i]
        inertia = r @ np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]) @ r.T
        m += MASS[i] * jv.T @ jv + jw.T @ inertia @ jw
        g -= MASS[i] * jv.T @ np.array([0.0, 0.0, -G])
    return m, g


def _coriolis(q, qd, h: float = 1e-5) -> np.ndarray:
    """c(q, qd) = Mdot qd - 1/2 d/dq (qd^T M qd), by central differences of the Lagrangian M."""
    mass = lambda x: _panda_lagrangian_m_g(x)[0]
    mdot_qd = (mass(q + h * qd) - mass(q - h * qd)) @ qd / (2 * h)
    grad = np.array([qd @ (mass(q + h * e) - mass(q - h * e)) @ qd for e in np.eye(7)]) / (2 * h)
    return mdot_qd - 0.5 * grad


def test_panda_matches_an_independent_lagrangian_of_the_published_tables():
    model = _model("panda")
    rng = np.random.default_rng(7)
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    for _ in range(10):
        q, qd = rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, 7)
        m, g, bias = _dynamics(model, q, qd)
        m_ref, g_ref = _panda_lagrangian_m_g(q)
        assert close_rel(m, m_ref, 1e-10), (q, m - m_ref)
        assert close_rel(g, g_ref, 1e-10), (q, g - g_ref)
        assert close_rel(bias - g, _coriolis(q, qd), 1e-7), q


def test_panda_tip_is_the_flange():
    model = _model("panda")
    data = mujoco.MjData(model)
    q = np.array([0.3, -0.4, 0.5, -2.0, 0.6, 1.8, -0.7])
    data.qpos[:] = q
    mujoco.mj_kinematics(model, data)
    flange = _link_frames(q)[-1] @ np.array([0.0, 0.0, FLANGE_D, 1.0])
    np.testing.assert_allclose(data.site("tip").xpos, flange[:3], atol=1e-12)


# Gaz et al.'s generated model: cpp/panda_dyn_model_example/src/MassMatrix.cpp and GravityVector.cpp
# of github.com/marcocognetti/FrankaEmikaPandaDynModel at commit 24d85ce, compiled outside this
# repository with a stand-in for Eigen's fixed-size types and evaluated at these three states (drawn
# with numpy default_rng(20190815) within the joint limits, rounded to 4 decimals). Printed with 9
# significant digits; M as its upper triangle, row by row.
GAZ_CODE = (
    ((2.3285, 0.5892, -0.473, -2.508, 2.1557, 1.0281, 1.2213),
     (1.03925599, -0.0748359979, 0.830914659, 0.101144114, -0.0543247907, -0.0493335552, -0.000935121271,
      1.23984077, 0.128579553, -0.505043797, -0.033818369, 0.0705857308, 0.00122314485, 0.826996726,
      -0.0322480373, -0.0630645508, -0.0449463676, -0.00066585654, 0.772636439, 0.0435846244,
      -0.0483088472, -0.00341925264, 0.016740739, -0.00202850334, 0.000221588733, 0.0247103287,
      0.00144801069, 0.00127224301),
     (0.0, -27.68986, -5.17087185, 7.55768888, 0.399624777, -1.19752802, 0.0450393162)),
    ((-0.1103, -0.8925, 1.1878, -1.6864, -0.5867, 0.9079, -0.4158),
     (1.3053718, -0.745891505, 0.424284355, 0.636995494, 0.0285546528, 0.012229161, -0.00283371345,
      1.25956541, -0.768630738, -0.35340232, -0.0309628194, -0.00899861026, 0.00159827882, 1.05870997,
      -0.00595913947, 0.0843191688, 0.038296116, -0.00518819317, 0.709266232, -0.0167250028,
      0.0370971968, 0.00058792951, 0.018363207, 0.00261707148, -4.04717563e-06, 0.0248602049,
      -0.00125647109, 0.00127224301),
     (0.0, 18.8004825, -17.898522, 10.9888542, -1.29199861, 0.471821255, 0.0544094197)),
    ((-1.2466, -1.5, -0.4515, -0.6025, 0.4587, 1.5237, 2.5001),
     (2.67175901, 0.145085796, -0.779875124, -0.594249227, -0.0469595126, 0.00446776467, -0.00356995477,
      3.03736835, 0.310917605, -1.26795904, -0.0481382503, -0.11722759, -0.00204277166, 0.326073255,
      0.0294402718, 0.0243541619, -0.0215685438, -0.000729376515, 0.774430973, 0.0356676809,
      0.0678353989, 0.00222457137, 0.0121468869, 0.000774174265, -0.00109106595, 0.0224516453,
      0.00153068743, 0.00127224301),
     (0.0, 47.1485882, 4.80900914, -15.4402376, -0.534857808, -0.849013531, -0.0207255396)),
)


@pytest.mark.parametrize("q, m_upper, g_code", GAZ_CODE)
def test_panda_agrees_with_gaz_generated_model(q, m_upper, g_code):
    """Gaz et al.'s code is generated from their identified dynamic coefficients (supplementary
    Table III, column pi^_R-E), the file holds the feasible parameters p^ retrieved from them (Tables
    VIII-IX), which reproduce those coefficients only to the column pi(p^): e.g. the wrist's J_7zz is
    0.0013 against 0.0049 kg m^2 and c_7y m_7 -0.0005 against -0.0031 kg m. So the two agree to the
    identification residual (measured: M 1.3-2.4 %, g 0.25-0.34 % in norm), not to rounding."""
    m, g, _ = _dynamics(_model("panda"), np.array(q), np.zeros(7))
    m_code = np.zeros((7, 7))
    m_code[np.triu_indices(7)] = m_upper
    m_code = m_code + np.triu(m_code, 1).T
    assert close_rel(m, m_code, 0.03), np.linalg.norm(m - m_code) / np.linalg.norm(m_code)
    assert close_rel(g, g_code, 0.01), np.linalg.norm(g - g_code) / np.linalg.norm(g_code)


# --- UR5: Universal Robots' DH table (standard DH), the flange at d6 ---------------------------------

UR5_DH = ((0.089159, 0.0, np.pi / 2), (0.0, -0.425, 0.0), (0.0, -0.39225, 0.0), (0.10915, 0.0, np.pi / 2),
          (0.09465, 0.0, -np.pi / 2), (0.0823, 0.0, 0.0))          # (d, a, alpha) per joint


def _ur5_flange(q) -> np.ndarray:
    """The flange by Universal Robots' DH rows, in ur_description's base_link frame (its DH base turned
    by pi about z)."""
    frame = np.diag([-1.0, -1.0, 1.0, 1.0])
    for theta, (d, a, alpha) in zip(q, UR5_DH):
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        frame = frame @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                                  [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])
    return frame[:3, 3]


def test_ur5_tip_is_the_flange_of_the_makers_dh_table():
    model = _model("ur5")
    data = mujoco.MjData(model)
    for q in np.random.default_rng(5).uniform(-3.0, 3.0, (20, 6)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(data.site("tip").xpos, _ur5_flange(q), atol=1e-12)


def test_ur5_limits_and_masses_are_the_descriptions():
    model = _model("ur5")
    np.testing.assert_array_equal(model.actuator_ctrlrange[:, 1], [150, 150, 150, 28, 28, 28])
    np.testing.assert_array_equal(model.numeric("speed_limit_rad_s").data, [3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
    np.testing.assert_allclose(model.body_mass[1:], [3.7, 8.393, 2.275, 1.219, 1.219, 0.1879])
