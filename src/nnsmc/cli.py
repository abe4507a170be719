"""The `nnsmc` command line. Bad input exits with status 2 and a one-line message, no traceback."""

from __future__ import annotations

import sys
from datetime import datetime
from pathlib import Path

import click

from .errors import NnsmcError


def _default_out(kind: str) -> Path:
    return Path("results") / f"{kind}-{datetime.now().strftime('%Y%m%d-%H%M%S')}"


class _Group(click.Group):
    """Turns the package's own errors into `error: ...` and exit status 2."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except NnsmcError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)


@click.group(cls=_Group)
@click.version_option(package_name="nnsmc")
def main() -> None:
    """Neural-network sliding-mode control of a simulated direct-drive PUMA-like arm."""


@main.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Output folder (default: results/demo-TIMESTAMP).")
@click.option("--duration", type=float, default=None, help="Simulated seconds (default: the scenario's).")
def demo(out: Path | None, duration: float | None) -> None:
    """PD control through a PTP move to 1 rad on all joints and a payload step; writes a plot."""
    from .experiment import run_demo

    out = out if out is not None else _default_out("demo")
    report = run_demo(out, duration_s=duration)
    click.echo(report)
    click.echo(f"wrote {out}")


if __name__ == "__main__":  # pragma: no cover
    main()
