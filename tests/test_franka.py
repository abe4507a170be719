"""The Franka driver (realtime/franka.py) against franky-sim's simulated FR3 (realtime/franka_sim.py),
each test on a loopback address of its own: a drive completes and writes the record of any run, the
payload changes reach the simulator's physics, the simulator dying mid-run ends the run with a status,
bad hosts are one error line, nothing is left running; the gravity-compensated nominal model; the
built-in fr3 against franky-sim's own MJCF."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import nnsmc
from nnsmc.analysis.result import Result
from nnsmc.errors import ConfigError

franky_sim = pytest.importorskip("franky_sim")
pytest.importorskip("pylibfranka")

from nnsmc.model.dynamics import gravity_torque, mass_matrix  # noqa: E402
from nnsmc.realtime.franka import DriveConfig, _controller, _loop, compensated_arm, drive, simulated_drive  # noqa: E402
from nnsmc.realtime.franka_plant import CompensatedPlant  # noqa: E402
from nnsmc.realtime.franka_safety import check_real_robot, confirm_real_robot  # noqa: E402
from nnsmc.realtime.franka_sim import PERIOD_S, Simulator, fr3_scenario  # noqa: E402
from nnsmc.sim.mujoco_plant import MuJoCoPlant  # noqa: E402
from nnsmc.sim.sensors import SensorConfig  # noqa: E402
from nnsmc.sim.simulation import prepare  # noqa: E402

SHORT = {"first_change_s": 1.5, "change_interval_s": 0.75, "n_changes": 2}    # 3 s: a move, two payload changes
_HOSTS = iter(range(1, 250))


def _host() -> str:
    """A loopback address of this test process's own (parallel runs do not collide)."""
    return f"127.{os.getpid() % 250 + 1}.{os.getpid() // 250 % 250}.{next(_HOSTS)}"


def _gone(proc: subprocess.Popen) -> bool:
    return proc.poll() is not None


def test_a_drive_completes_writes_the_record_and_moves_the_payload(tmp_path):
    host = _host()
    with Simulator(host, "paper", duration_s=3.0, scenario_options=SHORT) as sim:
        timing = drive(DriveConfig(host, "pd", "paper", 3.0, SHORT), tmp_path)
    assert _gone(sim.proc)
    assert timing["status"] == "completed", timing["message"]
    assert timing["periods"] + timing["lost_periods"] == 3000 + 1
    commanded = timing["commanded_fraction"]
    assert commanded["periods_elapsed"] == commanded["periods_commanded"] + timing["lost_periods"]
    # the driver commands most periods (the robot's own success rate, franky-sim's, is always 1.0); the
    # aim of 0.99 is a figure of the machine's load as much as of the driver: benchmarks/franka.py
    # measures it (it fell to 0.89 in this test at a load average of 4-5)
    assert commanded["value"] >= 0.5
    assert {p["t_s"] for p in sim.payloads} == {1.5, 2.25}
    assert [p["mass_kg"] for p in sim.payloads] == [nnsmc.builtin_robot("fr3").rated_payload_kg, 0.0]
    for name in ("pd.npz", "pd_simulated.npz", "summary.json", "summary.md", "timing.json", "report.html",
                 "pd_tip_error.png", "pd_sim_to_sim.png"):
        assert (tmp_path / name).is_file(), name
    result = Result.load(tmp_path / "pd.npz")
    assert result.meta["engine"] == "libfranka" and result.meta["status"] == "completed"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["controllers"]["pd"]["status"] == "completed"
    # the payload's weight is not compensated by the robot (it was not told): the PD rests lower while it is on
    rest = timing["rest_errors_mm"]
    assert len(rest) == 3 and rest[1] > 3 * max(rest[0], rest[2])
    # nnsmc's own simulation of the FR3 as the driver commands it rests where franky-sim's does
    simulated = timing["simulated"]
    assert simulated["status"] == "completed" and simulated["samples_compared"] == 3001
    np.testing.assert_allclose(simulated["rest_errors_mm"], rest, rtol=0.5)


@pytest.fixture(scope="module")
def learned_state(tmp_path_factory) -> Path:
    """CNNSMC's state after the 3 s scenario on nnsmc's own simulation of the FR3, without the rate limit."""
    cold, learned = simulated_drive(DriveConfig("127.0.0.1", "cnnsmc", "paper", 3.0, SHORT, torque_rate_Nm_s=None),
                                    fr3_scenario("paper", 3.0, **SHORT), nnsmc.builtin_robot("fr3"), SensorConfig())
    assert cold.meta["status"] == "completed", cold.meta["message"]
    return learned.save_state(tmp_path_factory.mktemp("learned") / "cnnsmc_state.npz")


def test_a_warm_start_lets_cnnsmc_complete_with_the_fr3s_torque_rate_limit(tmp_path, learned_state):
    """The state learned on nnsmc's simulation of the FR3 without the limit starts the drive with it."""
    host, warm = _host(), tmp_path / "warm"
    with Simulator(host, "paper", duration_s=3.0, scenario_options=SHORT):
        timing = drive(DriveConfig(host, "cnnsmc", "paper", 3.0, SHORT, compare=False, state=learned_state), warm)
    assert timing["status"] == "completed", timing["message"]
    assert max(timing["rest_errors_mm"]) < 0.5
    result = Result.load(warm / "cnnsmc.npz")
    assert np.abs(np.diff(result.tau, axis=0)).max() <= 1.0 + 1e-9       # 1000 N m/s at 1 ms


@pytest.mark.parametrize("name", ["cnnsmc", "dnnsmc"])
def test_a_cold_start_completes_with_the_fr3s_torque_rate_limit(tmp_path, name):
    """The limit holds the torque back (by up to 235 N m for CNNSMC, 21 N m for DNNSMC): the driver tells
    the law the torque it sent (set_applied_torque), so the law does not learn the shortfall as a
    disturbance and wind up (without, CNNSMC left the joint limits at 0.43 s)."""
    host = _host()
    with Simulator(host, "paper", duration_s=3.0, scenario_options=SHORT):
        timing = drive(DriveConfig(host, name, "paper", 3.0, SHORT, compare=False), tmp_path)
    assert timing["status"] == "completed", timing["message"]
    assert max(timing["rest_errors_mm"]) < 0.5
    result = Result.load(tmp_path / f"{name}.npz")
    assert np.abs(np.diff(result.tau, axis=0)).max() <= 1.0 + 1e-9
    assert np.abs(result.tau_cmd - result.tau).max() > 10.0          # the limit did hold the command back


class _SkippingRobot:
    """libfranka's torque loop on nnsmc's own plant of the FR3 (the robot's gravity compensation, the
    scenario's payloads), whose clock skips the periods in `skipped`: the command is held over two."""

    def __init__(self, scen, skipped: set[int]) -> None:
        arm = nnsmc.builtin_robot("fr3")
        self.plant = CompensatedPlant(MuJoCoPlant(arm.with_payload(scen.initial_payload), sample_time_s=PERIOD_S),
                                      arm, None)
        self.plant.reset(scen.q0_rad, np.zeros(7))
        self.run, self.skipped, self.k = prepare(scen, arm), skipped, 0

    def start_torque_control(self):
        return self

    def readOnce(self):
        q, qd = self.plant.state
        clock = SimpleNamespace(to_sec=lambda t=self.k * PERIOD_S: t)
        return SimpleNamespace(time=clock, q=q.copy(), dq=qd.copy(), control_command_success_rate=1.0), None

    def writeOnce(self, command) -> None:
        for _ in range(2 if self.k + 1 in self.skipped else 1):
            index = self.run.plant_index[min(self.k, len(self.run.plant_index) - 1)]
            self.plant.set_payload(self.run.payloads[index])
            self.plant.advance(np.array(command.tau_J), PERIOD_S)
            self.k += 1


def test_a_period_the_robots_clock_skips_is_measured_over_the_two(learned_state):
    """A lost period (the machine's load) moves the arm for 2 ms before the next state: the velocity
    estimate divides by the 2 ms the clock says, so it does not jump by the joint speed (as it did when
    it divided by 1 ms, which made this warm drive and the one against franky-sim above leave the
    speed guard under load)."""
    import pylibfranka
    scen, skipped = fr3_scenario("paper", 3.0, **SHORT), {300, 500, 676, 900}
    config = DriveConfig("127.0.0.1", "cnnsmc", "paper", 3.0, SHORT, state=learned_state)
    nominal = compensated_arm(nnsmc.builtin_robot("fr3"))
    robot = _SkippingRobot(scen, skipped)
    outcome = _loop(pylibfranka, robot, _controller(config, nominal), nominal, scen, robot.run, SensorConfig(),
                    config.seed, config.torque_rate_Nm_s, None)
    assert outcome.status == "completed", outcome.message
    assert outcome.periods.summary(1.0)["lost_periods"] == len(skipped)
    rec = robot.run.rec
    assert np.abs(rec["qd_meas"] - rec["qd"]).max() < 0.05      # rad/s; the move's joints reach 1.9 rad/s


def test_the_simulator_dying_mid_run_ends_the_run_with_a_status(tmp_path):
    host = _host()
    with Simulator(host, "paper", duration_s=3.0, scenario_options=SHORT) as sim:
        def kill(k, n):
            if k == 300:
                os.killpg(sim.pid, signal.SIGKILL)
        timing = drive(DriveConfig(host, "pd", "paper", 3.0, SHORT, compare=False), tmp_path, on_period=kill)
    assert timing["status"] == "communication_error", timing
    assert "libfranka" in timing["message"]
    assert Result.load(tmp_path / "pd.npz").meta["status"] == "communication_error"
    assert _gone(sim.proc)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "nnsmc", *args], capture_output=True, text=True, timeout=120)


def test_a_refused_port_is_one_error_line(tmp_path):
    done = _cli("drive", "franka", "--host", _host(), "--out", str(tmp_path / "out"))
    assert done.returncode == 2 and done.stderr.startswith("error: cannot use the robot at")
    assert len(done.stderr.strip().splitlines()) == 1


def test_a_server_that_is_not_a_franka_is_one_error_line(tmp_path):
    host = _host()
    listener = socket.create_server((host, 1337))

    def answer():
        conn, _ = listener.accept()
        conn.sendall(b"HTTP/1.0 200 OK\r\n\r\nhello")
        conn.close()
    threading.Thread(target=answer, daemon=True).start()
    try:
        done = _cli("drive", "franka", "--host", host, "--out", str(tmp_path / "out"))
    finally:
        listener.close()
    assert done.returncode == 2 and done.stderr.startswith("error: cannot use the robot at"), done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_a_real_robot_needs_a_simulated_drive_and_a_confirmation(tmp_path):
    config = DriveConfig("192.0.2.10", "cnnsmc", "paper")
    with pytest.raises(ConfigError, match="not a loopback address: a real robot"):
        check_real_robot(config, None)
    with pytest.raises(ConfigError, match="torque rate limit of at most 1000"):
        check_real_robot(DriveConfig("192.0.2.10", torque_rate_Nm_s=None), tmp_path)
    with pytest.raises(ConfigError, match="holds no drive's record"):
        check_real_robot(config, tmp_path)
    asked = []
    with pytest.raises(ConfigError, match="not confirmed"):
        confirm_real_robot(config, False, lambda q: asked.append(q) or False)
    assert "REAL robot" in asked[0] and "stop" in asked[0]
    confirm_real_robot(config, True, lambda q: pytest.fail("--yes asks nothing"))
    confirm_real_robot(DriveConfig("127.0.0.1"), False, lambda q: pytest.fail("a simulator asks nothing"))


def test_the_controllers_model_has_no_gravity_and_the_same_gains():
    arm = nnsmc.builtin_robot("fr3")
    bare = compensated_arm(arm)
    q = nnsmc.scenario("paper", robot=arm).q0_rad
    assert np.abs(gravity_torque(arm, q)).max() > 1.0
    np.testing.assert_array_equal(gravity_torque(bare, q), 0.0)
    np.testing.assert_array_equal(mass_matrix(bare, q), mass_matrix(arm, q))
    for name in ("cnnsmc", "dnnsmc", "pd"):
        assert nnsmc.make_controller(name, bare, sample_time_s=0.001).describe()["options"] == \
            nnsmc.make_controller(name, arm, sample_time_s=0.001).describe()["options"]
    pd = nnsmc.make_controller("pd", bare, sample_time_s=0.001)       # at rest on its reference: no torque
    zeros = np.zeros(7)
    np.testing.assert_array_equal(pd.step(q, zeros, q, zeros, zeros), 0.0)


def test_the_builtin_fr3_is_the_arm_franky_sim_simulates():
    import mujoco
    src = Path(franky_sim.__file__).parent / "assets" / "fr3.xml"
    text = src.read_text().replace('meshdir="assets"', f'meshdir="{src.parent / "meshes"}"')
    theirs = mujoco.MjModel.from_xml_string(text)
    data = mujoco.MjData(theirs)
    arm = nnsmc.builtin_robot("fr3")
    dofs = [theirs.joint(f"fr3_joint{i}").dofadr[0] for i in range(1, 8)]
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(*arm.position_limits_rad.T)
        data.qpos[:] = 0.0
        data.qpos[dofs] = q
        for finger in ("finger_joint1", "finger_joint2"):
            data.qpos[theirs.joint(finger).qposadr[0]] = 0.02
        data.qvel[:] = 0.0
        mujoco.mj_forward(theirs, data)
        full = np.zeros((theirs.nv, theirs.nv))
        mujoco.mj_fullM(theirs, data, full)
        np.testing.assert_allclose(mass_matrix(arm, q), full[np.ix_(dofs, dofs)], rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(gravity_torque(arm, q), data.qfrc_bias[dofs], rtol=1e-4, atol=1e-4)


def test_a_robot_of_another_libfranka_version_is_one_error_line(tmp_path):
    from franky_sim.franka_server import Command, ConnectStatus, MessageHeader
    host = _host()
    listener = socket.create_server((host, 1337))

    def refuse():                  # a Franka whose protocol version is not this libfranka's
        conn, _ = listener.accept()
        request = conn.recv(64)
        command_id = int.from_bytes(request[4:8], "little")
        header = MessageHeader(Command.kConnect, command_id, 8).to_bytes()
        conn.sendall(header + ConnectStatus.kIncompatibleLibraryVersion.to_bytes(2, "little")
                     + (3).to_bytes(2, "little") + bytes(4))
        conn.recv(64)
        conn.close()
    threading.Thread(target=refuse, daemon=True).start()
    try:
        done = _cli("drive", "franka", "--host", host, "--out", str(tmp_path / "out"))
    finally:
        listener.close()
    assert done.returncode == 2 and "cannot use the robot at" in done.stderr, done.stderr
    assert "version" in done.stderr.lower()
    assert len(done.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_ctrl_c_mid_run_ends_the_motion_and_writes_the_record(tmp_path):
    import selectors

    import pylibfranka
    host, out = _host(), tmp_path / "out"
    with Simulator(host, "paper", duration_s=3.0, scenario_options=SHORT) as sim:
        proc = subprocess.Popen([sys.executable, "-m", "nnsmc", "drive", "franka", "--host", host, "--duration", "3",
                                 "--options", json.dumps(SHORT), "--controller", "pd", "--out", str(out)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            seen = b""
            with selectors.DefaultSelector() as sel:       # the progress bar's periods: the torque loop runs
                sel.register(proc.stderr, selectors.EVENT_READ)
                while b"period" not in seen:
                    assert sel.select(120), f"no progress within 120 s: {seen!r}"
                    chunk = os.read(proc.stderr.fileno(), 4096)
                    assert chunk, f"the drive ended before its loop: {seen!r}"
                    seen += chunk
            proc.send_signal(signal.SIGINT)
            _, stderr = proc.communicate(timeout=120)
            stderr = seen + stderr
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert proc.returncode == 130, stderr.decode()
        timing = json.loads((out / "timing.json").read_text())
        assert timing["status"] == "interrupted" and "SIGINT" in timing["message"]
        state = pylibfranka.Robot(host, pylibfranka.RealtimeConfig.kIgnore).read_once()
        assert state.robot_mode == pylibfranka.RobotMode.Idle      # the motion ended: the robot holds its pose
        assert np.abs(state.dq).max() < 0.05
    assert _gone(sim.proc)
