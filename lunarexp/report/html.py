"""One self-contained HTML page of a report (``lunarexp-report --html``).

The page is a list of sections, each made by a builder of :data:`SECTIONS` from one
:class:`PageInput`. A builder returns None when the record has nothing for it (no
training rows, no gait), so the page never shows an empty placeholder, and a new section
is one more builder.

Self-contained: figures are base64 PNGs, the style sheet is inline, there is no script,
and a Content-Security-Policy forbids any fetch, so the file shows the same offline, from
a mail attachment or an archive. Database passwords are masked wherever the URL appears.
"""

from __future__ import annotations

import base64
import html
import shlex
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime

import pandas as pd
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError

from lunarexp.analysis.plots import PNG_DPI
from lunarexp.db.models import utc_now
from lunarexp.db.provenance import code_version, code_version_label
from lunarexp.report import Report, ReportTable, published_tables
from lunarexp.report.experiments import scale_text
from lunarexp.report.figures import ReportFigure
from lunarexp.report.runs import (
    config_differences,
    listing_display,
    machine_label,
    package_differences,
)

CONTENT_SECURITY_POLICY = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"


@dataclass
class PageInput:
    """Everything a section may show."""

    report: Report
    runs: pd.DataFrame
    """:func:`lunarexp.report.runs.run_listing` of the runs behind the report's rollouts."""
    figures: list[ReportFigure]
    db_url: str
    where: str | None = None
    generated_at: datetime = field(default_factory=utc_now)
    cross_tables: list[ReportTable] = field(default_factory=list)
    """Transfer-matrix and soil-sensitivity tables (:mod:`lunarexp.report.cross`); their
    figures are among ``figures``."""
    stills: list[Still] = field(default_factory=list)
    """One frame per clip of ``lunarexp-report --videos`` (contact model x scenario)."""

    @property
    def shown_url(self) -> str:
        """The database URL with any password masked."""
        try:
            return make_url(self.db_url).render_as_string(hide_password=True)
        except ArgumentError:
            return self.db_url

    def table(self, name: str) -> ReportTable | None:
        return next((t for t in self.report.tables if t.name == name), None)


@dataclass(frozen=True)
class Still:
    """A frame of a replayed traversal's video, as PNG file bytes, and what it shows."""

    label: str
    png: bytes
    video: str
    """The video's file name, beside the page."""


@dataclass(frozen=True)
class Section:
    id: str
    """Anchor of the section (``#provenance``)."""
    title: str
    body: str
    """HTML."""


SectionBuilder = Callable[[PageInput], "Section | None"]


# --- HTML pieces -------------------------------------------------------------------------


def esc(value: object) -> str:
    """``value`` as HTML-escaped text; None as the empty string."""
    return html.escape("" if value is None else str(value))


def table_html(
    frame: pd.DataFrame,
    caption: str | None = None,
    raw_columns: Sequence[str] = (),
    css_class: str = "report",
) -> str:
    """``frame`` (its index reset into columns when named) as an HTML table; cells are
    escaped except those of ``raw_columns`` (already HTML)."""
    if any(name is not None for name in frame.index.names):
        frame = frame.reset_index()
    head = "".join(f"<th>{esc(c)}</th>" for c in frame.columns)
    rows = []
    for values in frame.itertuples(index=False):
        cells = "".join(
            f"<td>{v if c in raw_columns else esc(v)}</td>"
            for c, v in zip(frame.columns, values, strict=True)
        )
        rows.append(f"<tr>{cells}</tr>")
    cap = f'<p class="caption">{esc(caption)}</p>' if caption else ""
    return (
        f'{cap}<div class="scroll"><table class="{css_class}"><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


def report_table_html(table: ReportTable, raw_columns: Sequence[str] = ()) -> str:
    """A report table as an HTML block: its display table captioned by its title (the title alone
    when empty), then its notes."""
    notes = "".join(f'<p class="note">{esc(n)}</p>' for n in table.notes)
    body = (
        table_html(table.display, table.title, raw_columns)
        if len(table.display)
        else (f'<p class="caption">{esc(table.title)}</p>')
    )
    return f'<div class="table" id="table-{esc(table.name)}">{body}{notes}</div>'


def figure_html(figure: ReportFigure, number: int) -> str:
    """The figure as an embedded PNG with its numbered caption."""
    data = base64.b64encode(figure.png()).decode("ascii")
    width, height = (int(round(v * PNG_DPI)) for v in figure.figure.get_size_inches())
    return (
        f'<figure id="figure-{esc(figure.name)}"><img src="data:image/png;base64,{data}" '
        f'width="{width}" height="{height}" alt="{esc(figure.name)}">'
        f"<figcaption><b>Figure {number}.</b> {esc(figure.caption)}</figcaption></figure>"
    )


# --- sections ----------------------------------------------------------------------------


def provenance_section(page: PageInput) -> Section:
    """Runs and provenance: database, filter, the runs listed, and the configs and package versions
    that differ."""
    runs = page.runs
    traversals = page.report.rollouts.groupby("run_id").size()
    listing = listing_display(runs)
    listing["traversals"] = [str(int(traversals.get(i, 0))) for i in runs["id"]]
    listing["code version"] = runs["code_version"].fillna("").to_list()
    listing["host"] = runs["host"].fillna("").to_list()
    listing["CPU"] = [machine_label(m) for m in runs["machine"]]
    if not listing["error"].astype(bool).any():
        listing = listing.drop(columns="error")
    rollouts = page.report.rollouts
    selection = page.report.selection
    facts = [
        ("database", page.shown_url),
        ("filter", page.where or "none (every rollout)"),
        *([("experiment", " ".join(selection.notes))] if selection is not None else []),
        ("runs", f"{len(runs)}; seeds {', '.join(map(str, sorted(runs['seed'].unique())))}"),
        (
            "traversals",
            ", ".join(f"{s}: {n}" for s, n in rollouts.groupby("scenario").size().items()),
        ),
        (
            "page written",
            f"{page.generated_at:%Y-%m-%d %H:%M:%S} UTC by lunarexp "
            f"{code_version_label(*code_version()) or '(not in a git checkout)'}",
        ),
    ]
    facts_html = "".join(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>" for k, v in facts)
    body = [
        f'<dl class="facts">{facts_html}</dl>',
        table_html(
            listing,
            "Runs: iterations done / planned, wall time from start to finish, "
            "parent = the rigid twin a soft run started from",
        ),
    ]
    diffs = config_differences(dict(zip(runs["id"], runs["config"], strict=True)))
    if len(runs) > 1:
        body.append(
            table_html(diffs, "Config keys whose values differ between the runs")
            if len(diffs)
            else "<p>The runs have identical configs.</p>"
        )
    packages = package_differences(dict(zip(runs["id"], runs["package_versions"], strict=True)))
    if len(packages):
        body.append(table_html(packages, "Package versions recorded with each run"))
    return Section("provenance", "Runs and provenance", "".join(body))


def traversal_section(page: PageInput) -> Section | None:
    """The traversal statistics tables (``traversal_*``) in one section; None without any."""
    tables = [t for t in page.report.tables if t.name.startswith("traversal_")]
    if not tables:
        return None
    return Section(
        "traversals", "Traversal statistics", "".join(report_table_html(t) for t in tables)
    )


def gait_section(page: PageInput) -> Section | None:
    """The gait table's section; None when the report has no gait table."""
    table = page.table("gait")
    return None if table is None else Section("gait", "Gait", report_table_html(table))


def seeds_section(page: PageInput) -> Section | None:
    """The across-seeds table's section; None when the report has no seeds table."""
    table = page.table("seeds")
    return None if table is None else Section("seeds", "Across seeds", report_table_html(table))


def published_section(page: PageInput) -> Section | None:
    """Our rigid-vs-other differences beside the publication's (``--published``); one line
    saying why not at a scale not set beside it (smoke); None without rigid and another
    contact."""
    selection = page.report.selection
    refusal = None if selection is None else selection.published_refusal
    if refusal is not None:
        return Section(
            "published",
            "Beside the published tables",
            f'<p class="note">Not shown: {esc(refusal)}.</p>',
        )
    tables = published_tables(page.report)
    if not tables:
        return None
    return Section(
        "published", "Beside the published tables", "".join(report_table_html(t) for t in tables)
    )


def transfer_section(page: PageInput) -> Section | None:
    """The transfer matrix (``--matrix``) with its heat maps; None unless some policy was
    evaluated off its home ground."""
    tables = [t for t in page.cross_tables if t.name.startswith("transfer_")]
    if not any(
        len(t.data) and (t.data["trained_on"] != t.data["evaluated_on"]).any() for t in tables
    ):
        return None
    return Section("transfer", "Transfer matrix", _tables_and_figures(page, tables, "matrix"))


def zeta_section(page: PageInput) -> Section | None:
    """The soil sensitivity (``--zeta``) with its figures; None unless some policy was
    evaluated at two zetas or more."""
    tables = [t for t in page.cross_tables if t.name.startswith("zeta_")]
    if not any(
        len(t.data) and (t.data.groupby("run_id")["eval_zeta"].nunique() > 1).any() for t in tables
    ):
        return None
    return Section("zeta", "Soil sensitivity", _tables_and_figures(page, tables, "zeta"))


def _tables_and_figures(page: PageInput, tables: list[ReportTable], kind: str) -> str:
    numbered = [(n, f) for n, f in enumerate(page.figures, start=1) if f.kind == kind]
    return "".join(report_table_html(t) for t in tables) + "".join(
        figure_html(f, n) for n, f in numbered
    )


def replay_command(db_url: str, run_id: int, scenario: str, index: int, rollout_id: int) -> str:
    """The ``lunarexp-video`` command that replays one traversal into an MP4."""
    return shlex.join(
        [
            "lunarexp-video",
            "--db",
            db_url,
            "--run",
            str(int(run_id)),
            "--scenario",
            str(scenario),
            "--index",
            str(int(index)),
            "--out",
            f"rollout{int(rollout_id)}.mp4",
        ]
    )


def outliers_section(page: PageInput) -> Section | None:
    """The outliers table's section, each outlier with the ``lunarexp-video`` command that replays
    it; None without it."""
    table = page.table("outliers")
    if table is None:
        return None
    if not len(table.data):
        return Section("outliers", "Outliers", report_table_html(table))
    commands = [
        replay_command(page.shown_url, r.run_id, r.scenario, r.traversal_index, r.rollout_id)
        for r in table.data.itertuples(index=False)
    ]
    display = table.display.reset_index()
    display["replay"] = [
        f'<code id="replay-{int(rid)}">{esc(c)}</code>'
        for rid, c in zip(table.data["rollout_id"], commands, strict=True)
    ]
    shown = ReportTable(table.name, table.title, display, table.data, table.notes)
    note = ""
    if page.shown_url != page.db_url:
        note = (
            '<p class="note">The password in the database URL is masked (***): put it back '
            "to replay.</p>"
        )
    return Section("outliers", "Outliers", report_table_html(shown, raw_columns=("replay",)) + note)


def stills_section(page: PageInput) -> Section | None:
    """One still per video (``--videos``), embedded as PNG; None without videos."""
    if not page.stills:
        return None
    body = "".join(
        f'<figure><img src="data:image/png;base64,'
        f'{base64.b64encode(s.png).decode("ascii")}" alt="{esc(s.label)}">'
        f"<figcaption>{esc(s.label)}; video <code>{esc(s.video)}</code></figcaption></figure>"
        for s in page.stills
    )
    return Section("stills", "Video stills", body)


def _figures_section(kind: str, id_: str, title: str) -> SectionBuilder:
    def build(page: PageInput) -> Section | None:
        numbered = [(n, f) for n, f in enumerate(page.figures, start=1) if f.kind == kind]
        if not numbered:
            return None
        return Section(id_, title, "".join(figure_html(f, n) for n, f in numbered))

    build.__name__ = f"{id_}_section"
    build.__doc__ = f"The {kind} figures, in order."
    return build


training_section = _figures_section("training", "training", "Training")
traces_section = _figures_section(
    "traces", "traces", "Torque, power and footfall of paired traversals"
)
distributions_section = _figures_section(
    "distributions", "distributions", "Distributions over traversals"
)

SECTIONS: tuple[SectionBuilder, ...] = (
    provenance_section,
    traversal_section,
    gait_section,
    seeds_section,
    published_section,
    outliers_section,
    traces_section,
    distributions_section,
    training_section,
    transfer_section,
    zeta_section,
    stills_section,
)
"""The page's sections in order; a builder returning None leaves its section out."""


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 0 auto; max-width: 1250px; padding: 1em 2em;
       color: #222; line-height: 1.4; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
nav ol { columns: 2; }
dl.facts { display: grid; grid-template-columns: max-content auto; gap: 0.2em 1em; }
dt { font-weight: 600; } dd { margin: 0; }
.scroll { overflow-x: auto; margin: 0.3em 0 1.2em; }
table.report { border-collapse: collapse; font-size: 0.85em; }
table.report th, table.report td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left;
                                   vertical-align: top; }
table.report thead th { background: #f0f0f0; }
table.report tbody tr:nth-child(even) { background: #fafafa; }
code { font-size: 0.9em; background: #f4f4f4; padding: 0 0.2em; word-break: break-all; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.9em; } .note, .caption { font-size: 0.9em; font-style: italic; }
"""


def build_page(page: PageInput, sections: Sequence[SectionBuilder] = SECTIONS) -> str:
    """The whole page as one HTML document."""
    built = [s for s in (builder(page) for builder in sections) if s is not None]
    nav = "".join(f'<li><a href="#{esc(s.id)}">{esc(s.title)}</a></li>' for s in built)
    body = "".join(
        f'<section id="{esc(s.id)}"><h2>{esc(s.title)}</h2>{s.body}</section>' for s in built
    )
    contacts = ", ".join(sorted(page.report.rollouts["contact"].unique()))
    selection = page.report.selection
    scale = "" if selection is None else f"; {scale_text(selection.family_config)}"
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>lunarexp report: {esc(contacts)}</title><style>{_STYLE}</style></head><body>"
        f"<header><h1>lunarexp report</h1><p>Contact models {esc(contacts)}{esc(scale)}; database "
        f"<code>{esc(page.shown_url)}</code>"
        + (f", filter <code>{esc(page.where)}</code>" if page.where else "")
        + f".</p><nav><ol>{nav}</ol></nav></header><main>{body}</main></body></html>\n"
    )
