"""The FR3 simulator of `nnsmc drive franka`: franky-sim's MuJoCo simulator, which speaks the Franka
network protocol on a loopback address, started in its own process at a scenario's first pose, with
the scenario's payload changes applied to its physics. A body welded at the flange (the tip of the
built-in `fr3`) takes each payload's mass and inertia in MuJoCo's model (sim/mujoco_plant.py's
write_payload), timed from the start of the torque motion; libfranka's set_load would change only
the robot's internal model, not the mass the simulator moves.

`python -m nnsmc.realtime.franka_sim --host 127.0.0.2 --scenario paper` serves until SIGINT or
SIGTERM; it prints `ready {json}` once its port is bound and `payload {json}` at each change.
`Simulator` starts it from another process and always ends it, by its pid (tests, docs/FRANKA.md).
"""

from __future__ import annotations

import json
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from typing import Any

import click

from ..errors import ConfigError
from ..interrupts import die_with_parent
from ..model.robots import builtin_robot
from ..sim.scenarios import Scenario, scenario

PERIOD_S = 0.001                  # franky-sim steps MuJoCo 1 ms a command cycle
LINK7 = "robot0_fr3_link7"        # franky-sim's name for the first robot's link 7
FLANGE_M = "0 0 0.107"            # the flange in link 7's frame (data/robots/fr3.xml's tip)
READY_TIMEOUT_S = 120.0
EXIT_TIMEOUT_S = 5.0


def fr3_scenario(name: str, duration_s: float | None = None, **options: Any) -> Scenario:
    """Scenario `name` on the built-in fr3 at the robot's 1 ms period (its payloads sized to the fr3)."""
    opts = {**options, "sample_time_s": PERIOD_S, **({} if duration_s is None else {"duration_s": duration_s})}
    return scenario(name, robot=builtin_robot("fr3"), **opts)


def serve(host: str, scen: Scenario) -> None:
    """Run franky-sim's server for one FR3 at scen's first pose on `host` until a signal."""
    from franky_sim import SimulationServer
    from franky_sim.mujoco_simulator import MujocoSimulator

    from ..sim.mujoco_plant import write_payload

    def stop(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, stop)
    changes = [(c.time_s, c.payload) for c in scen.payload_changes]
    clock = {"step": 0, "start": None, "next": 0}

    def apply_schedule(sim) -> None:       # before each 1 ms step
        clock["step"] += 1
        if clock["start"] is None:
            if not robot.server.current_motion_id:
                return
            clock["start"] = clock["step"]
        t = (clock["step"] - clock["start"]) * PERIOD_S
        while clock["next"] < len(changes) and t + 1e-9 >= changes[clock["next"]][0]:
            payload = changes[clock["next"]][1]
            write_payload(sim.model, sim.data, body, payload)
            _say("payload", {"t_s": round(t, 6), "mass_kg": payload.mass_kg})
            clock["next"] += 1

    with MujocoSimulator() as sim:
        robot = sim.add_robot(initial_q=tuple(float(v) for v in scen.q0_rad))
        link7 = sim.worldbody.find(f".//body[@name='{LINK7}']")
        payload_body = ET.SubElement(link7, "body", name="payload", pos=FLANGE_M)
        ET.SubElement(payload_body, "inertial", pos="0 0 0", mass="0", diaginertia="0 0 0")
        sim.register_pre_step_callback(apply_schedule)
        try:
            server = SimulationServer(sim, hostname_candidates=[host])
            server.init()
        except OSError as exc:
            raise ConfigError(f"cannot serve the simulated FR3 on {host}: {exc.strerror or exc}") from None
        import mujoco
        body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "payload")
        write_payload(sim.model, sim.data, body, scen.initial_payload)
        _say("ready", {"host": host, "pid": os.getpid(), "payload_changes": len(changes)})
        try:
            server.run_forever()
        except KeyboardInterrupt:
            pass
        finally:
            server.cleanup()


def _say(kind: str, data: dict[str, Any]) -> None:
    click.echo(f"{kind} {json.dumps(data)}")
    sys.stdout.flush()


class Simulator:
    """The simulator's process for one drive: started on `host` at the scenario's first pose, ready
    once its port is bound, ended by its pid (SIGTERM, then SIGKILL: franky-sim can outlive a SIGTERM).
    `payloads` holds its `payload {json}` lines once it has ended."""

    def __init__(self, host: str, scenario: str = "paper", duration_s: float | None = None,
                 scenario_options: dict[str, Any] | None = None) -> None:
        args = [sys.executable, "-m", "nnsmc.realtime.franka_sim", "--host", host, "--scenario", scenario,
                "--options", json.dumps(scenario_options or {}), "--parent-pid", str(os.getpid())]
        if duration_s is not None:
            args += ["--duration", repr(float(duration_s))]
        self.host = host
        self.payloads: list[dict[str, Any]] = []
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self._stderr, start_new_session=True)
        try:
            self.ready = self._wait_ready()
        except BaseException:
            self.end()
            raise

    @property
    def pid(self) -> int:
        return self.proc.pid

    def _wait_ready(self) -> dict[str, Any]:
        with selectors.DefaultSelector() as sel:
            sel.register(self.proc.stdout, selectors.EVENT_READ)
            while sel.select(READY_TIMEOUT_S):
                line = self.proc.stdout.readline().decode()
                if not line:
                    break
                if line.startswith("ready "):
                    return json.loads(line[len("ready "):])
        self.proc.wait(EXIT_TIMEOUT_S)
        raise ConfigError(self._error() or "the FR3 simulator did not start")

    def _error(self) -> str:
        self._stderr.seek(0)
        lines = self._stderr.read().decode(errors="replace").strip().splitlines()
        errors = [line.removeprefix("error: ") for line in lines if line.startswith("error: ")]
        return errors[-1] if errors else (lines[-1] if lines else "")

    def end(self) -> int:
        """SIGTERM, then SIGKILL to its process group; its exit code."""
        code = None
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                code = self.proc.wait(EXIT_TIMEOUT_S)
                break
            except subprocess.TimeoutExpired:
                continue
        if not self.proc.stdout.closed:
            for line in self.proc.stdout.read().decode(errors="replace").splitlines():
                if line.startswith("payload "):
                    self.payloads.append(json.loads(line[len("payload "):]))
            self.proc.stdout.close()
        self._stderr.close()
        return code

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc_info) -> None:
        self.end()


@click.command()
@click.option("--host", required=True, help="The loopback address to serve on (127.x.y.z).")
@click.option("--scenario", "scenario_name", default="paper", show_default=True,
              help="The scenario whose first pose and payload changes the simulated FR3 takes.")
@click.option("--duration", type=float, default=None, help="Seconds of the scenario (default: its own).")
@click.option("--options", default="{}", help="The scenario's options as a JSON object.")
@click.option("--parent-pid", type=int, default=None, help="End when this process, which started this one, ends.")
def main(host: str, scenario_name: str, duration: float | None, options: str, parent_pid: int | None) -> None:
    """Serve a simulated FR3 (franky-sim, MuJoCo) that takes a scenario's payload changes."""
    if parent_pid is not None:
        die_with_parent(parent_pid)
    try:
        opts = json.loads(options)
        if not isinstance(opts, dict):
            raise ConfigError(f"--options must be a JSON object, got {options!r}")
        serve(host, fr3_scenario(scenario_name, duration, **opts))
    except (ConfigError, json.JSONDecodeError) as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except ImportError as exc:
        click.echo(f"error: the FR3 simulator needs the franka extra (pip install 'nnsmc[franka]'): {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
