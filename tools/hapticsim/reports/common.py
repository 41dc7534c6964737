"""Shared helpers of the physics reports: CSV loading with clear errors and Markdown tables."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Iterable, Sequence


class ReportInputError(ValueError):
    """A report input file is missing, malformed or lacks a column (the message names file, row, column)."""


def read_csv(path: Path, required: Sequence[str]) -> list[dict[str, str]]:
    """Rows of ``path`` as dicts; raises ReportInputError naming the file and the missing columns."""
    if not path.is_file():
        raise ReportInputError(f"{path}: file not found (run hapticsim-physics-report first)")
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames or []
        missing = [c for c in required if c not in header]
        if missing:
            raise ReportInputError(f"{path}: missing column(s) {', '.join(missing)}; header is {', '.join(header)}")
        return list(reader)


def number(row: dict[str, str], key: str, path: Path, index: int) -> float:
    """Float value of ``row[key]``; empty means NaN. Raises ReportInputError naming file, row and column."""
    text = row.get(key, "")
    if text is None or text == "":
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise ReportInputError(f"{path}: row {index + 2}, column {key!r} = {text!r}: expected a number") from None


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines) + "\n"


def fmt(value: float, digits: int = 3) -> str:
    """Compact number formatting for the tables; NaN as a dash."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if value == 0:
        return "0"
    if abs(value) >= 1e4 or abs(value) < 1e-3:
        return f"{value:.{digits - 1}e}"
    return f"{value:.{digits}g}"
