"""A table of its own in the benchmark's report: a title, a header, rows and a note."""

from __future__ import annotations

from dataclasses import dataclass


def aligned(table: list[tuple[str, ...]]) -> list[str]:
    """A header and rows as text lines: the first column to the left, the others to the right."""
    widths = [max(len(row[column]) for row in table) for column in range(len(table[0]))]
    lines = []
    for number, row in enumerate(table):
        cells = [row[0].ljust(widths[0])] + [cell.rjust(width) for cell, width in zip(row[1:], widths[1:], strict=True)]
        lines.append("  ".join(cells))
        if number == 0:
            lines.append("  ".join("-" * width for width in widths))
    return lines


@dataclass(frozen=True)
class Section:
    title: str
    header: tuple[str, ...]
    rows: list[tuple[str, ...]]
    note: str = ""

    def text(self) -> str:
        return "\n".join([self.title, *aligned([self.header, *self.rows])])

    def markdown(self) -> str:
        lines = [
            f"## {self.title}",
            "",
            f"| {' | '.join(self.header)} |",
            f"|{'---|' * len(self.header)}",
            *(f"| {' | '.join(row)} |" for row in self.rows),
            "",
        ]
        if self.note:
            lines += [self.note, ""]
        return "\n".join(lines)
