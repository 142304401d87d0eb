"""The Markdown tables of the reports: one helper, so that every table is written the same way."""

from __future__ import annotations

from collections.abc import Iterable, Sequence


def markdown_row(cells: Sequence[object]) -> str:
    """One line of a Markdown table (each cell as ``f"{cell}"`` writes it)."""
    return "| " + " | ".join(f"{cell}" for cell in cells) + " |"


def markdown_table(header: Sequence[object], rows: Iterable[Sequence[object]]) -> list[str]:
    """A Markdown table's lines: the header, the ``---`` separator, one line per row."""
    return [markdown_row(header), "|" + "---|" * len(header), *(markdown_row(row) for row in rows)]
