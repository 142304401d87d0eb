"""The Markdown tables of the reports and the text of their cells: one helper each, so that every table is written alike."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence


def number_text(value: float | None, spec: str = ".0f", missing: str = "n/a", unit: str = "") -> str:
    """``value`` in format ``spec`` followed by ``unit``; ``missing`` for ``None`` or a value that is not finite."""
    return missing if value is None or not math.isfinite(value) else format(value, spec) + unit


def interval_text(point: float, low: float, high: float) -> str:
    """A point and its interval, ``0.87 [0.77, 0.94]``."""
    return f"{point:.2f} [{low:.2f}, {high:.2f}]"


def markdown_row(cells: Sequence[object]) -> str:
    """One line of a Markdown table (each cell as ``f"{cell}"`` writes it)."""
    return "| " + " | ".join(f"{cell}" for cell in cells) + " |"


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> list[str]:
    """A Markdown table's lines: the header, the ``---`` separator, one line per row (a short row ends in blank cells)."""
    lines = [markdown_row(row) + " |" * (len(header) - len(row)) for row in rows]
    return [markdown_row(header), "|" + "---|" * len(header), *lines]
