"""How hx.analysis renders a table (terminal, Markdown, CSV; number and float formatting), and the order
methods are listed in. The tables themselves: paper_tables.py (Tables 1 and 2), chain_coverage_table.py."""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from dataclasses import field as dc_field

METHOD_ORDER = ("ours", "max", "disagreement", "disagreement_diff", "icm", "rnd", "rnd_bonus", "psne", "sac", "random")


def method_sort_key(method: str | None) -> tuple:
    return (METHOD_ORDER.index(method) if method in METHOD_ORDER else len(METHOD_ORDER), str(method))


@dataclass
class Table:
    """A table to print and save: a header, rows of strings, notes under it; ``records`` (dicts) are what
    the CSV holds when the cells are composite (Table 2), else the CSV is the displayed table."""

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]
    notes: list[str] = dc_field(default_factory=list)
    records: list[dict] | None = None

    def cell(self, row: str, column: str) -> str:
        """The cell in the row whose first entry is ``row`` and the column headed ``column``."""
        j = self.header.index(column)
        for r in self.rows:
            if r[0] == row:
                return r[j]
        raise KeyError(row)

    def text(self) -> str:
        widths = [max(len(str(r[j])) for r in [self.header, *self.rows]) for j in range(len(self.header))]
        line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths, strict=True)).rstrip()  # noqa: E731
        out = [self.title, "", line(self.header), "  ".join("-" * w for w in widths)]
        out += [line(r) for r in self.rows]
        if self.notes:
            out += [""] + [f"  {n}" for n in self.notes]
        return "\n".join(out) + "\n"

    def markdown(self) -> str:
        esc = lambda c: str(c).replace("|", "\\|")  # noqa: E731
        out = [f"### {self.title}", "", "| " + " | ".join(esc(c) for c in self.header) + " |",
               "|" + "---|" * len(self.header)]
        out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in self.rows]
        if self.notes:
            out += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(out) + "\n"

    def csv(self) -> str:
        buf = io.StringIO()
        if self.records:
            writer = csv.DictWriter(buf, fieldnames=list(self.records[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(self.records)
        else:
            rows = csv.writer(buf, lineterminator="\n")
            rows.writerow(self.header)
            rows.writerows(self.rows)
        return buf.getvalue()


def csv_float(value: float):
    return "" if math.isnan(value) else round(value, 6)


def number_text(value) -> str:
    """A number as the supplement writes it (1e-3, 256, 0.99); lists bracketed."""
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(number_text(v) for v in value) + "]"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if float(value).is_integer() and abs(value) >= 1:
        return str(int(value))
    if 0 < abs(value) < 0.01:  # the supplement's notation: 1e-3, 5e-3, 3e-4
        mantissa, exponent = f"{value:.6e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return f"{value:g}"
