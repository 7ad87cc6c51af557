"""Rendering a report table as markdown, LaTeX or CSV.

Markdown and LaTeX get the table's ``display`` strings with its title (a heading, or the
caption of a booktabs table float labelled ``tab:<name>``) and notes; CSV gets ``data``,
the numbers. :data:`FILE_SUFFIXES` names each format's file suffix.
"""

from __future__ import annotations

from tabulate import tabulate

from lunarexp.report.tables.common import ReportTable

_LATEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\^{}",
}


def _latex_escape(value: object) -> str:
    escaped = "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(value))
    return escaped.replace("±", r"$\pm$")


def render(table: ReportTable, fmt_name: str) -> str:
    """The table as markdown (with its title as a heading), LaTeX (booktabs tabular in a
    table float with its title as caption) or CSV (of ``data``)."""
    if fmt_name == "csv":
        return table.data.to_csv(index=False)
    frame = table.display.reset_index()
    if fmt_name == "markdown":
        body = (
            tabulate(
                frame, headers="keys", tablefmt="github", showindex=False, disable_numparse=True
            )
            if len(frame)
            else ""
        )
        notes = "".join(f"\n{n}\n" for n in table.notes)
        return f"## {table.title}\n\n{body}\n{notes}"
    if fmt_name == "latex":
        # tabulate escapes LaTeX's special characters; ± then becomes math mode.
        body = (
            tabulate(
                frame,
                headers="keys",
                tablefmt="latex_booktabs",
                showindex=False,
                disable_numparse=True,
            )
            if len(frame)
            else ""
        )
        body = body.replace("±", r"$\pm$")
        notes = "".join(f"{_latex_escape(n)}\n" for n in table.notes)
        return (
            f"\\begin{{table}}[!ht]\n\\centering\n\\caption{{{_latex_escape(table.title)}}}\n"
            f"\\label{{tab:{table.name}}}\n{body}\n{notes}\\end{{table}}\n"
        )
    raise ValueError(f"unknown format {fmt_name!r}; use markdown, latex or csv")


FILE_SUFFIXES = {"markdown": ".md", "latex": ".tex", "csv": ".csv"}
