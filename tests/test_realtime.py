"""The real-time rehearsal (nnsmc.realtime): message format, links, faults, watchdog, signals,
clean-up. Short runs and loose bounds: no timing is asserted as a speed claim."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given
from hypothesis import strategies as st

import nnsmc
from nnsmc.cli import main
from nnsmc.model.mjcf import to_mjcf
from nnsmc.realtime import plant_loop, protocol
from nnsmc.realtime.clock import now_ns, period_ns, sleep_until
from nnsmc.realtime.faults import Faults
from nnsmc.realtime.load import start_idle_poll, start_load, stop_load
from nnsmc.realtime.rehearsal import ControllerProcess, RehearsalConfig, rehearse
from nnsmc.realtime.shm import ShmLink
from nnsmc.realtime.timing import PeriodLog
from nnsmc.realtime.udp import UdpLink, parse_address

pytestmark = pytest.mark.slow  # controller processes at the plant's clock

# 250 Hz with the torque due at 90 % of the 4 ms period: room for a machine that is busy with other work
HOLD = {"scenario": "hold", "duration_s": 0.5, "rate_hz": 250.0, "deadline_fraction": 0.9, "realtime": False}


@pytest.fixture(scope="module")
def weightless_arm(tmp_path_factory) -> str:
    """The default arm without gravity, as an MJCF file: a torque held over missed periods cannot make it
    fall, so a test of what follows a fault does not depend on how busy the machine was before it."""
    path = tmp_path_factory.mktemp("robot") / "weightless.xml"
    path.write_text(to_mjcf(dataclasses.replace(nnsmc.default_robot(), gravity_m_s2=0.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", nnsmc.errors.NnsmcWarning)     # the file has no speed or position limits
        nnsmc.load_robot(path)
    return str(path)

# PD at a tenth of its design gains: held torques over missed periods on a busy machine cannot make it unstable
GENTLE_PD = {"controller": "pd", "controller_options": {"kp": [250.0, 250.0, 90.0], "kd": [12.0, 10.0, 3.0]}}


def _children(pid: int | None = None) -> list[int]:
    """Process ids of the live children of process `pid` (default: this one) that are the rehearsal's
    (the controller's process, --load's), not multiprocessing's resource tracker."""
    pids = []
    for task in Path(f"/proc/{pid or os.getpid()}/task").iterdir():
        for child in (task / "children").read_text().split():
            try:
                cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
            except FileNotFoundError:
                continue
            if b"nnsmc.realtime.controller_process" in cmdline or b"multiprocessing.spawn" in cmdline:
                pids.append(int(child))
    return pids


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def _run(tmp_path: Path, **options):
    """A rehearsal into tmp_path; returns timing.json, the per-period log and the started process."""
    started = []
    timing = rehearse(RehearsalConfig(**{**HOLD, **options}), tmp_path, on_start=started.append)
    assert _gone(started[0].pid), "the controller process outlived the rehearsal"
    return timing, PeriodLog.load(tmp_path / "periods.npz"), started[0]


# --- message format -------------------------------------------------------------------------------

finite = st.floats(-1e6, 1e6, allow_nan=False)


@given(n=st.integers(1, 12), seq=st.integers(0, 2**63), data=st.data())
def test_every_message_round_trips_exactly(n, seq, data):
    arrays = [np.array(data.draw(st.lists(finite, min_size=n, max_size=n))) for _ in range(5)]
    m = protocol.Measurement(seq, 11, 12, 2_000_000, *arrays)
    back = protocol.decode(protocol.encode(m))
    assert isinstance(back, protocol.Measurement) and back.n_joints == n
    assert (back.seq, back.t_sample_ns, back.t_sent_ns, back.period_ns) == (seq, 11, 12, 2_000_000)
    for name, original in zip(protocol.MEASUREMENT_FIELDS, arrays):
        np.testing.assert_array_equal(getattr(back, name), original)
    t = protocol.Torque(seq, 5, 6, 1_000_000, arrays[0])
    assert len(protocol.encode(t)) == protocol.size(protocol.KIND_TORQUE, n)
    back_t = protocol.decode(protocol.encode(t))
    np.testing.assert_array_equal(back_t.tau, arrays[0])
    assert protocol.decode(protocol.encode(protocol.Stop(protocol.STOP_REFUSED, n, 7, seq))) == \
        protocol.Stop(protocol.STOP_REFUSED, n, 7, seq)


@given(n=st.integers(1, 12), seq=st.integers(0, 2**63), data=st.data())
def test_a_frame_writes_and_reads_the_bytes_of_encode_and_decode(n, seq, data):
    arrays = [np.array(data.draw(st.lists(finite, min_size=n, max_size=n))) for _ in range(5)]
    frame = protocol.Frame(n)
    frame.q[:], frame.qd[:], frame.q_ref[:], frame.qd_ref[:], frame.qdd_ref[:] = arrays
    wire = bytes(frame.pack(protocol.KIND_MEASUREMENT, seq, 11, 12, 2_000_000))
    assert wire == protocol.encode(protocol.Measurement(seq, 11, 12, 2_000_000, *arrays))
    back = protocol.Frame(n, capacity=4096)
    back.buf[:len(wire)] = np.frombuffer(wire, np.uint8)
    assert back.read(len(wire)) == (protocol.KIND_MEASUREMENT, n, seq, 11, 12, 2_000_000, 0)
    for name, original in zip(protocol.MEASUREMENT_FIELDS, arrays):
        np.testing.assert_array_equal(getattr(back, name), original)
    frame.tau[:] = arrays[1]
    assert bytes(frame.pack(protocol.KIND_TORQUE, seq, 5, 6, 7)) == \
        protocol.encode(protocol.Torque(seq, 5, 6, 7, arrays[1]))


def test_anything_else_is_refused_as_not_a_message():
    good = protocol.encode(protocol.Torque(1, 0, 0, 0, np.zeros(3)))
    for bad, match in ((b"", "at least"), (b"XXXX" + good[4:], "magic"), (good[:-8], "bytes"),
                       (good[:5] + b"\x09" + good[6:], "kind")):
        with pytest.raises(protocol.ProtocolError, match=match):
            protocol.decode(bad)


def test_a_rate_whose_period_is_not_whole_nanoseconds_is_refused():
    assert period_ns(500) == 2_000_000 and period_ns(1000.0) == 1_000_000
    for rate in (700, 0, -5, float("nan"), 2e6):
        with pytest.raises(nnsmc.ConfigError):
            period_ns(rate)


# --- links ----------------------------------------------------------------------------------------

def test_both_links_carry_messages_in_order_and_time_out_empty():
    udp_controller = UdpLink()
    udp_plant = UdpLink(peer=parse_address(udp_controller.address))
    shm_plant = ShmLink(capacity=protocol.size(protocol.KIND_MEASUREMENT, 3))
    shm_controller = ShmLink(shm_plant.address)
    for plant, controller in ((udp_plant, udp_controller), (shm_plant, shm_controller)):
        assert plant.receive(now_ns() + 1_000_000) is None
        for seq in range(3):
            plant.send(protocol.encode(protocol.Stop(0, 3, 0, seq)))
            assert protocol.decode(controller.receive(now_ns() + 10**9)).seq == seq
            controller.send(protocol.encode(protocol.Torque(seq, 0, 0, 0, np.full(3, seq))))
            assert protocol.decode(plant.receive(now_ns() + 10**9)).tau[0] == seq
    for link in (udp_plant, udp_controller, shm_controller, shm_plant):
        link.close()
    assert not Path("/dev/shm", shm_plant.address.lstrip("/")).exists()


@pytest.mark.parametrize("spin", [False, True])
@pytest.mark.parametrize("transport", ["udp", "shm"])
def test_a_waiting_link_sleeps_or_spins_and_takes_the_message_when_it_comes(transport, spin, monkeypatch):
    """A waiting end blocks in the kernel until its deadline (select, or the futex); made with spin=True
    it never blocks and polls instead (rehearse --spin). Counted by calls, not by CPU time, which a
    busy machine takes away."""
    blocking = {"calls": 0}
    if transport == "udp":
        from nnsmc.realtime import udp

        receiver = UdpLink(spin=spin)
        sender = UdpLink(peer=parse_address(receiver.address))
        real_select = udp.select.select

        def counted_select(*args):
            blocking["calls"] += 1
            return real_select(*args)

        monkeypatch.setattr(udp.select, "select", counted_select)
    else:
        from nnsmc.realtime.futex import Futex

        sender = ShmLink(capacity=protocol.size(protocol.KIND_MEASUREMENT, 3))
        receiver = ShmLink(sender.address, spin=spin)
        real_wait = Futex.wait

        def counted_wait(self, value, deadline_ns):
            blocking["calls"] += 1
            return real_wait(self, value, deadline_ns)

        monkeypatch.setattr(Futex, "wait", counted_wait)
    buf = np.zeros(receiver.capacity, np.uint8)
    wall = now_ns()
    assert receiver.receive_into(buf, now_ns() + 200_000_000) == 0
    assert (now_ns() - wall) / 1e9 >= 0.2               # nothing came: it returned at its deadline, not before
    if spin:
        assert blocking["calls"] == 0, blocking           # it polled, never blocked
    else:
        assert 1 <= blocking["calls"] <= 3, blocking      # one wait to the deadline (a spurious wake-up or two)
    message = protocol.encode(protocol.Torque(4, 0, 0, 0, np.ones(3)))
    timer = threading.Timer(0.05, sender.send, (message,))
    timer.start()
    nbytes = receiver.receive_into(buf, now_ns() + 5_000_000_000)
    timer.join()
    assert buf[:nbytes].tobytes() == message
    for link in (sender, receiver):
        link.close()


@pytest.mark.parametrize("transport", ["udp", "shm"])
def test_a_controller_that_fell_behind_takes_the_newest_measurement(transport):
    """Measurements sent while the controller was busy: it reads the last of them, on UDP (the queued
    datagrams) as on shared memory (the overwritten slot); the plant hears every reply in order."""
    if transport == "udp":
        controller = UdpLink()
        plant = UdpLink(peer=parse_address(controller.address))
    else:
        plant = ShmLink(capacity=protocol.size(protocol.KIND_MEASUREMENT, 3))
        controller = ShmLink(plant.address)
    for seq in range(4):
        plant.send(protocol.encode(protocol.Stop(0, 3, 0, seq)))
    time.sleep(0.05)
    assert protocol.decode(controller.receive(now_ns() + 10**9)).seq == 3
    assert controller.receive(now_ns() + 10_000_000) is None
    for seq in (5, 6):
        controller.send(protocol.encode(protocol.Torque(seq, 0, 0, 0, np.ones(3))))
        assert protocol.decode(plant.receive(now_ns() + 10**9)).seq == seq
    for link in (plant, controller):
        link.close()


def test_a_busy_udp_port_is_a_config_error():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        with pytest.raises(nnsmc.ConfigError, match="busy"):
            UdpLink("127.0.0.1", taken.getsockname()[1])


# --- rehearsals -----------------------------------------------------------------------------------

TWO_CPUS = hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) >= 2


@pytest.mark.parametrize("transport, spin", [
    ("udp", False), ("shm", False),
    *[pytest.param(transport, True, marks=pytest.mark.skipif(not TWO_CPUS, reason="--spin needs two CPUs"))
      for transport in ("udp", "shm")]])
def test_without_faults_the_rehearsal_is_the_in_process_run_up_to_its_first_missed_period(tmp_path, transport, spin):
    """With the nominal period the controller computes what it computes in-process, float64 for float64:
    the records are equal bit for bit until the first period whose torque came late (then the plant
    held the previous torque, which the in-process loop never does). Spinning changes the waiting only."""
    timing, log, _ = _run(tmp_path, transport=transport, scenario="ptp", duration_s=0.8, rate_hz=250.0,
                          period="nominal", deadline_fraction=0.9, spin=spin,
                          scenario_options={"move_duration_s": 0.3, "payload_time_s": 0.5})
    assert timing["spin"] is spin
    if spin:
        affinity = {side: timing["realtime_settings"][side]["cpu_affinity"] for side in ("plant", "controller")}
        if all(a["granted"] for a in affinity.values()):
            assert affinity["plant"]["cpu"] != affinity["controller"]["cpu"]
        assert not timing["realtime_settings"]["plant"]["sched_fifo"]["granted"]
    # a run of missed periods on a busy machine may trip the watchdog: the records agree up to the first
    assert (timing["status"] == "completed" and timing["periods"] == 201) or log.missed.any()
    rehearsed = nnsmc.Result.load(tmp_path / "cnnsmc.npz")
    in_process = nnsmc.Result.load(tmp_path / "cnnsmc_in_process.npz")
    assert rehearsed.meta["engine"] == "rehearsal" and len(rehearsed.t) == timing["periods"]
    assert in_process.meta["status"] == "completed" and len(in_process.t) == 201
    first_miss = int(np.argmax(log.missed)) if log.missed.any() else len(log.missed)
    same = slice(0, first_miss + 1)       # row k's state is before period k's torque is applied
    for name in ("q", "qd", "q_meas", "qd_meas"):
        np.testing.assert_array_equal(getattr(rehearsed, name)[same], getattr(in_process, name)[same])
    np.testing.assert_array_equal(rehearsed.tau[:first_miss], in_process.tau[:first_miss])
    if first_miss == len(log.missed):
        assert timing["metrics"]["difference"]["max_tip_error_difference_mm"] == 0.0
    assert timing["controller_process"]["rejected_samples"] == 0


@pytest.mark.parametrize("transport", ["udp", "shm"])
def test_with_the_measured_period_a_late_waking_plant_still_gives_the_in_process_run(tmp_path, monkeypatch,
                                                                                    transport):
    """The simulated arm advances exactly Ts a period however late the plant wakes, so the period the
    law is told must be Ts too: with every fifth wake-up 2 ms late (the torque still due in time, at
    125 Hz) the records equal the in-process run bit for bit up to the first missed period, as with the
    nominal period. (The plant once stamped measurements with its wake-up time: the law then took its
    acceleration estimate over 10 ms and 6 ms periods of an arm that had moved 8 ms in each.)"""
    wake_ups = []

    def late_every_fifth(target_ns: int) -> None:
        wake_ups.append(target_ns)
        sleep_until(target_ns + (2_000_000 if len(wake_ups) % 5 == 0 else 0))

    monkeypatch.setattr(plant_loop, "sleep_until", late_every_fifth)
    # the real-time settings where granted, and up to three attempts: a busy machine may miss a deadline
    # early, and the comparison needs late wake-ups before the first miss
    for attempt in range(3):
        out = tmp_path / str(attempt)
        wake_ups.clear()
        _, log, _ = _run(out, transport=transport, scenario="ptp", duration_s=0.8, rate_hz=125.0,
                         period="measured", deadline_fraction=0.9, realtime=True,
                         scenario_options={"move_duration_s": 0.3, "payload_time_s": 0.5})
        first_miss = int(np.argmax(log.missed)) if log.missed.any() else len(log.missed)
        late = (log.t_sample_ns - log.t_target_ns)[:first_miss] > 1_900_000
        if late.sum() >= 2:
            break
    assert late.sum() >= 2, f"every attempt missed a deadline within {first_miss} periods"
    rehearsed = nnsmc.Result.load(out / "cnnsmc.npz")
    in_process = nnsmc.Result.load(out / "cnnsmc_in_process.npz")
    same = slice(0, first_miss + 1)
    for name in ("q", "qd", "q_meas", "qd_meas"):
        np.testing.assert_array_equal(getattr(rehearsed, name)[same], getattr(in_process, name)[same])
    np.testing.assert_array_equal(rehearsed.tau[:first_miss], in_process.tau[:first_miss])


def test_seeded_faults_hit_exactly_the_drawn_periods_with_no_real_time_setting_granted(tmp_path):
    faults = Faults(delay_us=400.0, jitter_us=100.0, loss=0.2, seed=7)
    for attempt in range(3):      # again while the watchdog ended the run: the machine too busy for 50 periods
        timing, log, _ = _run(tmp_path, transport="udp", faults=faults, watchdog_misses=50)
        if timing["status"] != "watchdog":
            break
    expected = faults.lost(126)
    np.testing.assert_array_equal(log.lost, expected)
    assert timing["lost_packets"] == int(expected.sum()) > 10
    assert log.missed[expected].all() and (log.t_sent_ns[expected] == -1).all()
    result = nnsmc.Result.load(tmp_path / "cnnsmc.npz")
    lost = np.nonzero(expected[1:-1])[0] + 1
    np.testing.assert_array_equal(result.tau_cmd[lost], result.tau_cmd[lost - 1])   # the last torque held
    assert timing["latency_us"]["p50"] >= 300.0 and np.all(log.latency_ns() >= 300_000)
    for side in ("plant", "controller"):
        settings = timing["realtime_settings"][side]
        assert set(settings) == {"cpu_affinity", "sched_fifo", "memory_locked", "timer_slack", "gc_frozen"}
        assert not any(s["granted"] for s in settings.values())
    for key in ("periods", "rate_hz", "transport", "latency_us", "period_error_us", "deadline_misses",
                "max_consecutive_misses", "lost_packets", "status", "metrics"):
        assert key in timing
    assert set(timing["latency_us"]) == {"p50", "p99", "p999", "max"}


def _rehearse_with_fault(config: RehearsalConfig, out: Path, fault_at: int, sig: signal.Signals) -> tuple[dict, int]:
    """A rehearsal whose controller process gets `sig` after period fault_at; returns timing.json and the
    process id. Run again (at most three times) while the watchdog tripped before the fault: that is the
    machine too busy to answer 20 periods in a row, not the behaviour under test."""
    for attempt in range(3):
        started = []

        def fault(k, n):
            if k == fault_at:
                os.kill(started[0].pid, sig)

        timing = rehearse(config, out, on_start=started.append, on_period=fault)
        if not (timing["status"] == "watchdog" and "has exited" not in timing["message"]):
            break
    assert _gone(started[0].pid), "the controller process outlived the rehearsal"
    return timing, started[0].pid


@pytest.mark.parametrize("transport", ["udp", "shm"])
@pytest.mark.filterwarnings("ignore::nnsmc.errors.NnsmcWarning")
def test_a_killed_controller_trips_the_watchdog_within_k_periods_and_the_record_is_kept(tmp_path, transport,
                                                                                        weightless_arm):
    k_misses, kill_at = 20, 100
    timing, _ = _rehearse_with_fault(RehearsalConfig(**{**HOLD, "duration_s": 1.5}, robot=weightless_arm,
                                                     **GENTLE_PD, transport=transport,
                                                     watchdog_misses=k_misses),
                                     tmp_path, kill_at, signal.SIGKILL)
    log = PeriodLog.load(tmp_path / "periods.npz")
    run = np.convolve(log.missed, np.ones(k_misses, int), "valid")
    tripped_at = int(np.argmax(run == k_misses)) + k_misses - 1
    assert timing["status"] == "watchdog" and "SIGKILL" in timing["message"], timing["message"]
    assert tripped_at - kill_at <= k_misses + 1
    result = nnsmc.Result.load(tmp_path / "pd.npz")
    assert result.meta["status"] == "watchdog" and len(result.t) > tripped_at
    # after the trip the damping law brakes the arm: tau = -D qd_meas
    after = slice(tripped_at, len(result.t))
    assert np.all(np.sign(result.tau_cmd[after]) == -np.sign(result.qd_meas[after]))


@pytest.mark.filterwarnings("ignore::nnsmc.errors.NnsmcWarning")
def test_a_signal_to_the_controller_ends_both_with_everything_written(tmp_path, weightless_arm):
    timing, _ = _rehearse_with_fault(RehearsalConfig(**{**HOLD, "duration_s": 8.0}, robot=weightless_arm,
                                                     **GENTLE_PD, transport="udp"),
                                     tmp_path, 100, signal.SIGTERM)
    assert timing["status"] == "interrupted" and "interrupted by a signal" in timing["message"], timing["message"]
    assert 100 <= timing["periods"] < 1000
    assert nnsmc.Result.load(tmp_path / "pd.npz").meta["status"] == "interrupted"
    assert (tmp_path / "timing.png").stat().st_size > 10_000


def test_sigint_to_the_command_ends_both_processes_with_everything_written(tmp_path, weightless_arm):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "nnsmc", "rehearse", "--robot", weightless_arm, "--scenario", "hold",
           "--duration", "30", "--no-rt", "--transport", "shm", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    said = ""
    while "the clock runs" not in said:   # the controller is ready and the clocked loop has begun
        said = proc.stderr.readline()
        assert said or proc.poll() is None, "the command ended before its clock started"
    children = _children(proc.pid)
    assert children
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    timing = json.loads((out / "timing.json").read_text())
    assert timing["status"] == "interrupted" and "SIGINT" in timing["message"], timing["message"]
    assert all(_gone(pid) for pid in children)
    assert nnsmc.Result.load(out / "cnnsmc.npz").meta["status"] == "interrupted"
    assert "wrote" in stdout


def test_the_controller_process_refuses_a_plant_at_another_period():
    proc = subprocess.Popen([sys.executable, "-m", "nnsmc.realtime.controller_process", "--no-rt", "--rate", "500",
                             "--controller", "pd"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready = json.loads(proc.stdout.readline().removeprefix("ready "))
    with UdpLink(peer=parse_address(ready["address"])) as plant:
        zeros = np.zeros(3)
        plant.send(protocol.encode(protocol.Measurement(0, now_ns(), now_ns(), 1_000_000, zeros, zeros, zeros,
                                                        zeros, zeros)))
        reply = protocol.decode(plant.receive(now_ns() + 10 * 10**9))
    _, stderr = proc.communicate(timeout=30)
    assert reply == protocol.Stop(protocol.STOP_REFUSED, 3, 2_000_000, 0)
    assert proc.returncode == 2 and stderr.startswith("error:")


def test_the_controller_process_holds_the_torque_for_a_non_finite_measurement_and_reports_it():
    """A robot driver's NaN (a failed encoder read) gets the last torque back and is counted; the
    network's state is untouched, so the next sample's torque is the one it would have been."""
    proc = subprocess.Popen([sys.executable, "-m", "nnsmc.realtime.controller_process", "--no-rt", "--rate", "500",
                             "--controller", "cnnsmc", "--period", "nominal"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    ready = json.loads(proc.stdout.readline().removeprefix("ready "))
    q, bad = np.full(3, 0.5), np.array([0.5, np.nan, 0.5])
    zeros = np.zeros(3)
    replies = []
    with UdpLink(peer=parse_address(ready["address"])) as plant:
        for seq, angle in enumerate((q, bad, q)):
            plant.send(protocol.encode(protocol.Measurement(seq, now_ns(), now_ns(), 2_000_000, angle, zeros, q,
                                                            zeros, zeros)))
            replies.append(protocol.decode(plant.receive(now_ns() + 10 * 10**9)).tau)
        plant.send(protocol.encode(protocol.Stop(protocol.STOP_ENDED, 3, 2_000_000)))
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 0, stderr
    assert json.loads(stdout.strip().splitlines()[-1].removeprefix("ended ")) == {"outcome": "ended",
                                                                                  "rejected_samples": 1}
    local = nnsmc.make_controller("cnnsmc")
    np.testing.assert_array_equal(replies[1], replies[0])
    np.testing.assert_array_equal(replies[0], local.step(q, zeros, q, zeros, zeros))
    np.testing.assert_array_equal(replies[2], local.step(q, zeros, q, zeros, zeros))


def test_the_rehearsal_reads_the_count_of_rejected_samples_from_the_controllers_ended_line():
    process = ControllerProcess(RehearsalConfig(period="nominal", realtime=False), "127.0.0.1:0", None)
    q, bad, zeros = np.full(3, 0.5), np.array([np.nan, 0.5, 0.5]), np.zeros(3)
    with UdpLink(peer=parse_address(process.ready["address"])) as plant:
        for seq, angle in enumerate((q, bad, bad, q)):
            plant.send(protocol.encode(protocol.Measurement(seq, now_ns(), now_ns(), 2_000_000, angle, zeros, q,
                                                            zeros, zeros)))
            assert plant.receive(now_ns() + 10 * 10**9) is not None
        plant.send(protocol.encode(protocol.Stop(protocol.STOP_ENDED, 3, 2_000_000)))
    assert process.end() == 0
    assert process.ended == {"outcome": "ended", "rejected_samples": 2}


def test_load_processes_start_and_are_all_ended():
    procs = start_load([0])
    assert all(p.is_alive() for p in procs)
    stop_load(procs)
    assert not any(p.is_alive() for p in procs)


def test_the_idle_poll_spinner_runs_at_the_lowest_priority_on_its_cpu_and_is_ended():
    cpu = max(os.sched_getaffinity(0))
    procs, granted = start_idle_poll(cpu)
    assert granted["granted"] and granted["cpu"] == cpu
    assert os.sched_getscheduler(procs[0].pid) == os.SCHED_IDLE and os.sched_getaffinity(procs[0].pid) == {cpu}
    stop_load(procs)
    assert not procs[0].is_alive()


# --- the command's bad input ------------------------------------------------------------------------

@pytest.mark.parametrize("args, match", [
    (["--rate", "700"], "whole number of"),
    (["--transport", "tcp"], "unknown transport"),
    (["--loss", "1.5"], "loss"),
    (["--controller", "nope"], "unknown controller"),
    (["--transport", "shm", "--port", "5000"], "udp transport only"),
    (["--spin", "--idle-poll"], "exclude each other"),
])
def test_bad_input_is_one_error_line_and_nothing_is_left_running(tmp_path, args, match):
    result = CliRunner().invoke(main, ["rehearse", "--out", str(tmp_path / "o"), *args])
    assert result.exit_code == 2
    assert result.stderr.startswith("error:") and match in result.stderr and len(result.stderr.splitlines()) == 1
    assert _children() == []


@pytest.mark.parametrize("cpus, args, match", [({0}, ["--spin"], "--spin needs two CPUs"),
                                               ({0, 1}, ["--spin", "--load"], "needs a third CPU")])
def test_spinning_without_the_cpus_it_needs_is_one_error_line_and_nothing_is_left_running(tmp_path, monkeypatch,
                                                                                          cpus, args, match):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(cpus), raising=False)
    result = CliRunner().invoke(main, ["rehearse", "--scenario", "hold", "--duration", "0.2", *args,
                                       "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error:") and match in result.stderr and len(result.stderr.splitlines()) == 1
    assert _children() == [] and not (tmp_path / "o").exists()


def test_a_busy_port_is_one_error_line_and_nothing_is_left_running(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        result = CliRunner().invoke(main, ["rehearse", "--scenario", "hold", "--duration", "0.2", "--no-rt",
                                           "--port", str(port), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("error:") and "busy" in result.stderr
    assert _children() == []


# --- the docs match the code ----------------------------------------------------------------------

DOC = Path(__file__).resolve().parents[1] / "docs" / "REALTIME.md"


def test_the_docs_name_every_option_of_the_command():
    command = main.commands["rehearse"]
    text = DOC.read_text()
    for param in command.params:
        for flag in param.opts:
            assert f"`{flag}`" in text, flag


def test_the_documented_header_is_the_one_on_the_wire():
    rows = [line.split("|")[1:5] for line in DOC.read_text().splitlines()
            if line.startswith("| ") and line.split("|")[1].strip().isdigit()]
    layout = {name.strip(): (int(offset), int(size)) for offset, size, name, _ in rows}
    assert sum(size for _, size in layout.values()) == protocol.HEADER.size == 48
    m = protocol.Measurement(0x0102030405, -7, 9, 2_000_000, *np.arange(15.0).reshape(5, 3))
    data = protocol.encode(m)

    def field(name, fmt):
        offset, size = layout[name]
        return int.from_bytes(data[offset:offset + size], "little", signed=fmt == "i") if fmt != "s" \
            else data[offset:offset + size]

    assert field("magic", "s") == b"NSMC" and field("version", "u") == 1 and field("kind", "u") == 1
    assert field("n_joints", "u") == 3 and field("seq", "u") == 0x0102030405
    assert (field("t0_ns", "i"), field("t1_ns", "i"), field("period_ns", "i")) == (-7, 9, 2_000_000)
    np.testing.assert_array_equal(np.frombuffer(data[48:], "<f8"), np.arange(15.0))
