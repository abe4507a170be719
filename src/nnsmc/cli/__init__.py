"""The `nnsmc` command line. Bad input exits with status 2 and a one-line message, no traceback.

The group and its error handling are here; the commands, by concern, in experiments.py (demo,
reproduce, compare, run), studies.py (sweep, tune, bench) and realtime.py (rehearse); the options,
parsers and progress bar they share in options.py.
"""

from __future__ import annotations

import errno
import sys
import warnings
from typing import NoReturn

import click

from ..errors import NnsmcError
from ..interrupts import stop_requests
from .experiments import compare, demo, reproduce, run
from .realtime import drive, rehearse
from .studies import bench, sweep, tune


class _Group(click.Group):
    """Every refusal is one line `error: ...` on stderr with exit status 2: click's own usage errors,
    the package's errors, and an operating system's refusal (a folder that cannot be written).
    The first SIGINT or SIGTERM stops any command (interrupts.stop_requests; later ones are
    ignored), with one line `interrupted` and status 130 unless the command reports its own stop.
    Warnings are one line `warning: ...`."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        warnings.showwarning = _show_warning
        try:
            with stop_requests():
                status = super().main(*args, standalone_mode=False, **kwargs)
        except click.UsageError as exc:
            hint = f"; see '{exc.ctx.command_path} --help'" if exc.ctx is not None else ""
            _refuse(exc.format_message().rstrip(".") + hint)
        except click.ClickException as exc:
            _refuse(exc.format_message())
        except NnsmcError as exc:
            _refuse(str(exc))
        except OSError as exc:
            if exc.errno == errno.EPIPE:    # the reader of our output went away
                sys.exit(1)
            _refuse(f"{exc.filename}: {exc.strerror}" if exc.filename else str(exc))
        except (click.Abort, KeyboardInterrupt):
            click.echo("interrupted", err=True)
            sys.exit(130)
        sys.exit(status if isinstance(status, int) else 0)


def _refuse(message: str) -> NoReturn:
    click.echo(f"error: {' '.join(message.split())}", err=True)
    sys.exit(2)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    click.echo(f"warning: {message}", err=True)


@click.group(cls=_Group)
@click.version_option(package_name="nnsmc")
def main() -> None:
    """Neural-network sliding-mode control of any fixed-base serial robot arm, simulated: built-in arms,
    URDF or MJCF files, generated arms; the paper's direct-drive 3-DOF arm by default."""


for _command in (demo, reproduce, compare, run, sweep, tune, rehearse, drive, bench):
    main.add_command(_command)
