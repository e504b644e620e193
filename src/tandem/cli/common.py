"""What every ``tandem`` command shares: the exit codes, the one-line error, JSON output."""

from __future__ import annotations

import json
import math
import os
import re
from typing import TYPE_CHECKING, Annotated, Any

import typer
from typer._click.exceptions import ClickException, NoArgsIsHelpError, UsageError
from typer.core import TyperCommand, TyperGroup

if TYPE_CHECKING:
    # The click that typer vendors: TyperCommand's methods take its Context.
    from typer._click import Context

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "MUJOCO_GL_VALUES",
    "Command",
    "Group",
    "Json",
    "Quiet",
    "check_environment",
    "emit",
    "fail",
    "log_stride",
]

EXIT_OK = 0  # completed and passed its own criteria
EXIT_FAILED = 1  # completed, or diverged and stopped, but failed them
EXIT_BAD_INPUT = 2  # a bad file, value or option
EXIT_INTERRUPTED = 130  # Ctrl-C

Json = Annotated[bool, typer.Option("--json", help="Print the results as JSON on stdout.")]
Quiet = Annotated[
    bool, typer.Option("--quiet", "-q", help="No progress bar or table: only the verdict line.")
]


MUJOCO_GL_VALUES = ("egl", "osmesa", "glfw", "glx", "disable", "off")
"""The values of ``MUJOCO_GL`` tandem accepts (the first four are MuJoCo's renderers);
MuJoCo itself raises a RuntimeError at import for any other."""
_MUJOCO_GL_ALSO = ("", "enable", "enabled", "on", "true", "1", "disabled", "false", "0")


def _one_line(message: str) -> str:
    return "error: " + " ".join(str(message).split())


def fail(message: str, code: int) -> typer.Exit:
    """Print one line ``error: …`` on stderr and return the exit to raise."""
    typer.echo(_one_line(message), err=True)
    return typer.Exit(code)


def check_environment() -> None:
    """Refuse, in one line, what the environment holds that would end a run in a
    traceback: ``MUJOCO_GL`` set to no renderer MuJoCo knows."""
    value = os.environ.get("MUJOCO_GL")
    if value is not None and value.lower().strip() not in MUJOCO_GL_VALUES + _MUJOCO_GL_ALSO:
        raise fail(
            f"MUJOCO_GL={value[:40]!r}: not a MuJoCo renderer; set it to one of "
            f"{', '.join(MUJOCO_GL_VALUES[:3])} (or unset it)",
            EXIT_BAD_INPUT,
        )


def log_stride(log_dt: float | None, control_dt: float, duration: float) -> int:
    """The control periods between two rows of ``timeseries.csv`` for ``--log-dt``: a
    finite, positive whole multiple of ``control_dt`` no longer than ``duration``.

    Raises:
        typer.Exit: after one line ``error: --log-dt …`` (exit 2).
    """
    if log_dt is None:
        return 1
    from tandem.sim.common.timing import whole_multiple  # the time grid's one rule

    inside = math.isfinite(log_dt) and control_dt <= log_dt <= duration
    stride = whole_multiple(log_dt, control_dt) if inside else None
    if not stride:
        raise fail(
            f"--log-dt {log_dt:g}: must be a whole multiple of the scenario's control_dt "
            f"({control_dt:g} s) from {control_dt:g} s to its duration ({duration:g} s), "
            f"such as {10 * control_dt:g}",
            EXIT_BAD_INPUT,
        )
    return stride


class _OneLineError(ClickException):
    """Click's usage error as tandem's one line (exit 2), without the usage text."""

    exit_code = EXIT_BAD_INPUT

    def show(self, file: Any = None) -> None:
        typer.echo(_one_line(self.message), err=True)


def _usage_error(exc: UsageError) -> _OneLineError:
    message = exc.format_message().rstrip(".")
    command = exc.ctx.command_path if exc.ctx is not None else "tandem"
    return _OneLineError(f"{command}: {message[:1].lower()}{message[1:]} (see {command} --help)")


def emit(data: object) -> None:
    """Print ``data`` as JSON on stdout (non-finite numbers as null)."""
    from tandem.results import json_value

    typer.echo(json.dumps(json_value(data), indent=2, allow_nan=False, default=str))


class Command(TyperCommand):
    """A command whose help reads in the conventional form: ``FILE`` rather than typer's
    ``{FILE}``, and no ``<path>`` or ``<text>`` type tag after an argument's name; the
    environment is checked (:func:`check_environment`) before it runs."""

    def invoke(self, ctx: Context) -> Any:
        check_environment()
        return super().invoke(ctx)

    def collect_usage_pieces(self, ctx: Context) -> list[str]:
        pieces = super().collect_usage_pieces(ctx)
        return [re.sub(r"^\{(.*)\}$", r"\1", piece) for piece in pieces]

    def get_help(self, ctx: Context) -> str:
        text = super().get_help(ctx)
        return re.sub(r"^(  [^\s-]\S*) <[^>\n]+>", r"\1", text, flags=re.MULTILINE)


class Group(TyperGroup):
    """The ``tandem`` group: a usage error (an unknown command or option, a missing
    argument, a value out of an option's range) is one line ``error: …`` and exit 2, as
    every other refusal, instead of Click's usage text."""

    def make_context(self, *args: Any, **kwargs: Any) -> Context:
        try:
            return super().make_context(*args, **kwargs)
        except NoArgsIsHelpError:
            raise
        except UsageError as exc:
            raise _usage_error(exc) from None

    def invoke(self, ctx: Context) -> Any:
        try:
            return super().invoke(ctx)
        except NoArgsIsHelpError:
            raise
        except UsageError as exc:
            raise _usage_error(exc) from None
