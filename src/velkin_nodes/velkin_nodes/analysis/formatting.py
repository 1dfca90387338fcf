"""Numbers and tables as the analysis prints and writes them: ``number``, the one number formatter of the summary
on stdout (single.print_summary), report.md, the fleet table and fleet.md, and ``markdown_table``.

A value that is missing or not finite (None, NaN, ±inf: no sample yet, or a bound the model does not set) is shown
as ``missing``, the placeholder each output has always used: "–" in report.md (the default), "n/a" on the summary,
"-" in the fleet table and fleet.md.
"""

import math


def number(x, spec=".4g", missing="–"):
    """``x`` formatted with the format ``spec``, or ``missing`` when ``x`` is None, NaN or infinite."""
    return missing if x is None or not math.isfinite(x) else format(x, spec)


def markdown_table(header, rows):
    """The lines of a Markdown table: the header, its rule, then one line per row (each cell through str)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
