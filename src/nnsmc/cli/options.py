"""The options, parsers and progress bar the commands share."""

from __future__ import annotations

import sys
import threading
from datetime import datetime
from pathlib import Path

import click

from .._click_types import PLANT_NAME


def _default_out(kind: str) -> Path:
    return Path("results") / f"{kind}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


def _figure_options(command):
    """--format and --dpi: how a command writes its figures (nnsmc.analysis.plotting.FigureStyle)."""
    command = click.option("--dpi", type=click.IntRange(min=10, max=2400), default=120, show_default=True,
                           help="Resolution of raster figures (png).")(command)
    return click.option("--format", "figure_format", type=click.Choice(["png", "pdf", "svg"]), default="png",
                        show_default=True, help="File format of the figures.")(command)


def _plant_options(command):
    """--plant and --mismatch: the simulated arm (a registered plant) and how it differs from the
    controllers' nominal model."""
    command = click.option("--mismatch", default="", metavar="mass=F,friction=F,payload=F,armature=R",
                           help="Scale the plant's masses, friction and payloads against the controllers' nominal "
                                "model, and add an armature it does not know (a share of each joint's own "
                                "inertia).")(command)
    return click.option("--plant", type=PLANT_NAME, default="analytic", show_default=True,
                        help="The simulated arm, a registered plant: analytic (this package's dynamics), mujoco, "
                             "or a plug-in's.")(command)


def _paper_options(command):
    """--duration, --n-changes and --payload-kg: the `paper` scenario shortened (its payload changes
    past the duration dropped), with other changes, or with a payload of its own."""
    command = click.option("--payload-kg", type=click.FloatRange(min=0.0, min_open=True), default=None,
                           help="The payload of `paper` (default: sized to the arm, docs/ROBOT.md).")(command)
    command = click.option("--n-changes", type=click.IntRange(min=0), default=None,
                           help="Payload changes of `paper` (default: its 4, or those before --duration).")(command)
    return click.option("--duration", type=float, default=None,
                        help="Simulated seconds of `paper` (default: its 25 s); the payload changes after it are "
                             "dropped.")(command)


def _paper_table(duration: float | None, n_changes: int | None, payload_kg: float | None = None) -> dict[str, object]:
    """The [scenario] table of `paper` for --duration, --n-changes and --payload-kg."""
    from ..sim.scenarios import paper_changes_before

    table: dict[str, object] = {"name": "paper"}
    if duration is not None:
        table["duration_s"] = duration
    if n_changes is not None or duration is not None:
        table["n_changes"] = n_changes if n_changes is not None else paper_changes_before(duration)
    if payload_kg is not None:
        table["payload_kg"] = payload_kg
    return table


def _style(figure_format: str, dpi: int):
    from ..analysis.plotting import FigureStyle

    return FigureStyle(figure_format, dpi)


def _controller_list(text: str | None) -> list[str] | None:
    """The names given to --controllers (None if the option was not given); an empty list or an
    unknown name is a usage error (exit status 2)."""
    if text is None:
        return None
    from ..controllers import controller_names

    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise click.BadParameter("give at least one controller", param_hint="--controllers")
    unknown = [n for n in names if n not in controller_names()]
    if unknown:
        raise click.BadParameter(f"unknown controller(s) {unknown}; known: {controller_names()}",
                                 param_hint="--controllers")
    return names


class _ProgressBar:
    """A tqdm bar over all samples of all runs, labelled with the running one; `update(label, k, n)`
    needs a label per run (compare's are SCENARIO/CONTROLLER), and k = n - 1 completes the run. It
    appears at the first sample, so that a refusal before any run prints nothing but its error line.
    A second bar under it counts the figures written of those queued (`figures`), which go on being
    drawn after the last sample."""

    def __init__(self, total: int) -> None:
        self.total = total
        self._bar = None
        self._figures = None
        self._figures_lock = threading.Lock()      # `figures` is told from the figure pool's thread
        self._done: dict[str, int] = {}

    def update(self, label: str, k: int, n: int) -> None:
        if k % 250 == 0 or k == n - 1:
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(total=self.total, unit="sample", unit_scale=True, dynamic_ncols=True,
                                 mininterval=0.5)
            reached = n if k == n - 1 else k
            self._bar.set_description(label)
            self._bar.update(reached - self._done.get(label, 0))
            self._done[label] = reached
            if k == n - 1:
                self._bar.refresh()     # a finished run shows at once, not at the next sample's update

    def figures(self, written: int, queued: int) -> None:
        with self._figures_lock:
            if self._figures is None:
                from tqdm import tqdm

                self._figures = tqdm(total=queued, unit="figure", desc="figures written", position=1,
                                     dynamic_ncols=True, mininterval=0.5)
            self._figures.total = queued
            self._figures.update(written - self._figures.n)

    def note(self, line: str) -> None:
        """One line on stderr, above the bar once it is shown."""
        if self._bar is None:
            click.echo(line, err=True)
        else:
            self._bar.write(line, file=sys.stderr)

    @property
    def n(self) -> int:
        """Samples counted so far."""
        return 0 if self._bar is None else self._bar.n

    def close(self) -> None:
        for bar in (self._figures, self._bar):
            if bar is not None:
                bar.close()


def _robot_given(robot: str | None, tip: str | None, freeze: dict[str, float] | None, instead: str) -> bool:
    """True when --robot replaces `instead`; --tip or --freeze without it is a usage error."""
    if robot is None and (tip is not None or freeze):
        raise click.UsageError(f"--tip and --freeze apply to the arm of --robot FILE, which replaces {instead}; "
                               f"give --robot, or set tip and freeze in the file")
    return robot is not None


_MISMATCH_KEYS = {"mass": "mass_scale", "friction": "friction_scale", "payload": "payload_scale",
                  "armature": "armature_ratio"}     # --mismatch KEY=F: the plant options they set


def _parse_mismatch(text: str) -> dict[str, float]:
    """"mass=1.3,friction=0.7,armature=0.2" -> {"mass_scale": 1.3, "friction_scale": 0.7,
    "armature_ratio": 0.2}; scale factors > 0, the armature ratio >= 0 (docs/SIMULATION.md)."""
    out: dict[str, float] = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or key.strip() not in _MISMATCH_KEYS:
            raise click.BadParameter(f"{item!r}: expected mass=F, friction=F, payload=F or armature=R",
                                     param_hint="--mismatch")
        try:
            factor = float(value)
        except ValueError:
            raise click.BadParameter(f"{item!r}: {value!r} is not a number", param_hint="--mismatch") from None
        ratio = key.strip() == "armature"
        if not (factor >= 0 if ratio else factor > 0) or factor == float("inf"):
            raise click.BadParameter(f"{item!r}: the {'ratio' if ratio else 'factor'} must be a finite number "
                                     f"{'>= 0' if ratio else '> 0'}", param_hint="--mismatch")
        out[_MISMATCH_KEYS[key.strip()]] = factor
    return out


def _takes_preset(name: str, options_type: type) -> bool:
    from ..controllers import controller_options

    return controller_options(name) is options_type
