"""The command-line contract every Python program of the project keeps: --help lists each option with its default
and unit, and the exit statuses; a bad command line is one line on stderr (the program, the option, the value and
what was expected) and exit status 2, never a traceback or the usage text.

    ap = cliargs.Parser(prog="hapticsim.x", description="...", exit_codes=cliargs.EXIT_CODES)
    ap.add_argument("--rate", type=cliargs.number(1, 1000, integer=True), default=50, help="updates (Hz)")
"""
from __future__ import annotations

import argparse
import math
import re
import sys
import textwrap
from typing import Any, Callable, NoReturn, Sequence

EXIT_USAGE = 2
_NEGATIVE = re.compile(r"^-\d+$|^-\d*\.\d+$")  # argparse's own test for a negative number
# The usual statuses; a program with others passes its own text.
EXIT_CODES = "0 done, 1 failed at run time (one line on stderr), 2 bad command line (one line on stderr)"


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and epilog's line breaks and appends "(default: X)" to an option's help unless
    the help already names its default or the default is None/False (a flag, an optional value)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


class Parser(argparse.ArgumentParser):
    """argparse with the project's contract: exit statuses in the epilog, one-line errors with status 2."""

    def __init__(self, *args: Any, exit_codes: str = EXIT_CODES, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        epilog = kwargs.pop("epilog", None)
        status = textwrap.fill(f"exit status: {exit_codes}", 110, subsequent_indent="  ")
        kwargs["epilog"] = (f"{epilog}\n\n" if epilog else "") + status
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: {message} (see --help)\n")

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None) -> tuple[argparse.Namespace, list[str]]:
        # An unknown option is named before anything else (argparse would first report missing required ones).
        argv = sys.argv[1:] if args is None else list(args)
        known = self._option_string_actions
        for token in argv:
            if token == "--":
                break
            if not token.startswith("-") or token == "-" or " " in token or _NEGATIVE.match(token):
                continue
            name = token.split("=", 1)[0]
            if name not in known and not (name.startswith("--") and any(o.startswith(name) for o in known)):
                self.error(f"unknown option {name!r}")
        return super().parse_known_args(argv, namespace)


def number(lo: float = -math.inf, hi: float = math.inf, *, integer: bool = False, lo_open: bool = False,
           unit: str = "") -> Callable[[str], Any]:
    """An argparse type: a finite number in [lo, hi] ((lo, hi] with lo_open), an integer with integer=True."""
    what = "an integer" if integer else "a finite number"
    if lo != -math.inf and hi != math.inf:
        bounds = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    elif lo != -math.inf:
        bounds = f"{'>' if lo_open else '>='} {lo:g}"
    else:
        bounds = f"<= {hi:g}" if hi != math.inf else ""
    expected = f"{what}{' ' + bounds if bounds else ''}{' ' + unit if unit else ''}"

    def convert(text: str) -> Any:
        try:
            value: float = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {expected}") from None
        if not math.isfinite(value) or value < lo or value > hi or (lo_open and value == lo):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {expected}")
        return value

    convert.__name__ = "integer" if integer else "number"
    return convert
