"""What every ``tandem`` command shares: the exit codes, the one-line error, JSON output."""

from __future__ import annotations

import json
import re
from typing import TYPE_CHECKING, Annotated

import typer
from typer.core import TyperCommand

if TYPE_CHECKING:
    # The click that typer vendors: TyperCommand's methods take its Context.
    from typer._click import Context

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "Command",
    "Json",
    "Quiet",
    "emit",
    "fail",
]

EXIT_OK = 0  # completed and passed its own criteria
EXIT_FAILED = 1  # completed, or diverged and stopped, but failed them
EXIT_BAD_INPUT = 2  # a bad file, value or option
EXIT_INTERRUPTED = 130  # Ctrl-C

Json = Annotated[bool, typer.Option("--json", help="Print the results as JSON on stdout.")]
Quiet = Annotated[
    bool, typer.Option("--quiet", "-q", help="No progress bar or table: only the verdict line.")
]


def fail(message: str, code: int) -> typer.Exit:
    """Print one line ``error: …`` on stderr and return the exit to raise."""
    typer.echo("error: " + " ".join(str(message).split()), err=True)
    return typer.Exit(code)


def emit(data: object) -> None:
    """Print ``data`` as JSON on stdout (non-finite numbers as null)."""
    from tandem.results import json_value

    typer.echo(json.dumps(json_value(data), indent=2, allow_nan=False, default=str))


class Command(TyperCommand):
    """A command whose help reads in the conventional form: ``FILE`` rather than typer's
    ``{FILE}``, and no ``<path>`` or ``<text>`` type tag after an argument's name."""

    def collect_usage_pieces(self, ctx: Context) -> list[str]:
        pieces = super().collect_usage_pieces(ctx)
        return [re.sub(r"^\{(.*)\}$", r"\1", piece) for piece in pieces]

    def get_help(self, ctx: Context) -> str:
        text = super().get_help(ctx)
        return re.sub(r"^(  [^\s-]\S*) <[^>\n]+>", r"\1", text, flags=re.MULTILINE)
