"""lunarexp-report --html: one self-contained page, checked as HTML and in headless Chromium."""

from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pandas as pd
import pytest
from matplotlib.image import imread

from lunarexp.cli.report import main
from lunarexp.report import build_report
from lunarexp.report.html import CONTENT_SECURITY_POLICY, PageInput, build_page, outliers_section
from lunarexp.report.runs import run_listing
from lunarexp.report.tables import outliers_table

GAIT_DB_FIGURES = 10
"""gait_db: torque, power and footfall of 2 paired traversals, 2 distributions, 2 training."""
GAIT_PAGE_TABLES = 3 + 5
"""gait_db's page: runs, config differences, packages; 2 traversal tables, gait, seeds and
the published comparison (soft)."""
GAIT_DB_SECTIONS = [
    "provenance",
    "traversals",
    "gait",
    "seeds",
    "published",
    "outliers",
    "traces",
    "distributions",
    "training",
]


class _Page(HTMLParser):
    """Section ids, tables, images and every URL-bearing attribute of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.sections, self.tables, self.images, self.urls = [], 0, [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "section":
            self.sections.append(attrs["id"])
        self.tables += tag == "table"
        if tag == "img":
            self.images.append(attrs["src"])
        self.urls += [v for k, v in attrs.items() if k in ("src", "href", "action") and v]


def _parse(text: str) -> _Page:
    page = _Page()
    page.feed(text)
    return page


@pytest.fixture
def gait_page(gait_db, tmp_path):
    out = tmp_path / "out"
    assert main(["--db", gait_db[0], "--out", str(out), "--html", "--no-plots"]) == 0
    assert not list(out.glob("*.png"))  # --no-plots: figures only inside the page
    return out / "report.html"


def test_page_has_every_section_and_embeds_every_figure(gait_page):
    text = gait_page.read_text(encoding="utf-8")
    page = _parse(text)
    assert page.sections == GAIT_DB_SECTIONS
    assert len(page.images) == GAIT_DB_FIGURES
    assert all(src.startswith("data:image/png;base64,") for src in page.images)
    # Nothing to fetch: every URL is a data: image or an anchor in the page, and the
    # Content-Security-Policy would block anything else.
    assert all(u.startswith(("data:", "#")) for u in page.urls)
    assert f'content="{CONTENT_SECURITY_POLICY}"' in text and "<script" not in text
    assert page.tables == GAIT_PAGE_TABLES
    assert "contact.kind" in text and "RuntimeError" not in text  # the failed run has no rollouts
    assert "Figure 10." in text and "Window 2." in text


@pytest.mark.postgres
def test_page_from_postgres_has_the_same_sections(pg_gait_db, tmp_path):
    out = tmp_path / "out"
    assert main(["--db", pg_gait_db[0], "--out", str(out), "--html", "--no-plots"]) == 0
    page = _parse((out / "report.html").read_text(encoding="utf-8"))
    assert page.sections == GAIT_DB_SECTIONS and len(page.images) == GAIT_DB_FIGURES


def test_sections_without_data_are_left_out(hand_db, tmp_path):
    out = tmp_path / "out"
    assert main(["--db", hand_db[0], "--out", str(out), "--html", "--no-plots"]) == 0
    page = _parse((out / "report.html").read_text(encoding="utf-8"))
    assert "training" not in page.sections  # no train_iterations in this record
    assert page.sections[0] == "provenance" and len(page.images) == 8


def _page_with_an_outlier(engine, db_url):
    report = build_report(engine)
    rollouts = report.rollouts[report.rollouts["scenario"] == "slow"].head(1)
    # Five traversals of one run: energies 50, 51, 52, 53 and 500 J; 500 > median + 3 MAD.
    frame = pd.concat([rollouts] * 5, ignore_index=True)
    frame["traversal_index"] = range(5)
    frame["rollout_id"] = range(101, 106)
    frame["total_energy_j"] = [50.0, 51.0, 52.0, 53.0, 500.0]
    partials = pd.DataFrame({"rollout_id": frame["rollout_id"], "total_power_max": np.ones(5)})
    report.tables = [outliers_table(frame, partials)]
    with engine.connect() as conn:
        runs = run_listing(conn)
    return PageInput(report, runs, [], db_url=db_url)


def test_each_outlier_shows_the_command_that_replays_it(gait_db):
    section = outliers_section(_page_with_an_outlier(gait_db[1], gait_db[0]))
    commands = re.findall(r'<code id="replay-(\d+)">(.*?)</code>', section.body)
    assert commands == [
        (
            "105",
            f"lunarexp-video --db {gait_db[0]} --run 1 --scenario slow "
            "--index 4 --out rollout105.mp4",
        )
    ]


def test_database_password_is_masked_in_the_page(gait_db):
    page = _page_with_an_outlier(gait_db[1], "postgresql+psycopg://me:secret@db.example/lunar")
    text = build_page(page)
    assert "secret" not in text
    assert "postgresql+psycopg://me:***@db.example/lunar" in text and "masked" in text


# --- in a real browser -------------------------------------------------------------------

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)

PROBE = """<script>
var probeErrors = [];
window.addEventListener('error', function (e) {
  probeErrors.push('error ' + (e.message || (e.target && (e.target.src || e.target.href)) || '?'));
}, true);
document.addEventListener('securitypolicyviolation', function (e) {
  probeErrors.push('blocked ' + e.blockedURI);
});
window.addEventListener('load', function () {
  var images = Array.prototype.slice.call(document.images);
  var probe = document.createElement('div');
  probe.id = 'probe';
  probe.setAttribute('data-images', images.length);
  probe.setAttribute('data-decoded', images.filter(function (i) {
    return i.complete && i.naturalWidth > 0; }).length);
  probe.setAttribute('data-tables', document.querySelectorAll('table').length);
  probe.setAttribute('data-errors', probeErrors.join(' | '));
  document.body.appendChild(probe);
});
</script>"""
"""Injected before the page's own head (so before its Content-Security-Policy): records
load errors and blocked fetches, then, once loaded, how many images decoded."""


def _chromium(tmp_path, *args: str) -> subprocess.CompletedProcess:
    binary = shutil.which("chromium")
    if binary is None:
        pytest.skip("chromium is not installed (bash .ci/chromium.sh installs Debian's package)")
    profile = f"--user-data-dir={tmp_path / 'chromium-profile'}"
    return subprocess.run(
        [binary, *CHROMIUM_FLAGS, profile, *args], capture_output=True, text=True, timeout=120
    )


def test_page_renders_in_headless_chromium(gait_page, tmp_path):
    probed = tmp_path / "probed.html"
    probed.write_text(
        gait_page.read_text(encoding="utf-8").replace("<head>", "<head>" + PROBE, 1),
        encoding="utf-8",
    )
    dom = _chromium(tmp_path, "--dump-dom", probed.as_uri())
    assert dom.returncode == 0, dom.stderr[-2000:]
    probe = re.search(r'<div id="probe"([^>]*)>', dom.stdout)
    assert probe is not None, dom.stdout[-2000:]
    found = dict(re.findall(r'data-(\w+)="([^"]*)"', probe.group(1)))
    assert found["errors"] == ""
    assert (int(found["images"]), int(found["decoded"])) == (GAIT_DB_FIGURES, GAIT_DB_FIGURES)
    assert int(found["tables"]) == GAIT_PAGE_TABLES

    shot = tmp_path / "page.png"
    done = _chromium(
        tmp_path, f"--screenshot={shot}", "--window-size=1400,3000", gait_page.as_uri()
    )
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    pixels = imread(shot)[..., :3]
    assert pixels.shape[:2] == (3000, 1400)
    # Text, tables and figures: far from a blank white page.
    assert pixels.std() > 0.1
    assert (pixels.min(axis=-1) < 0.5).mean() > 0.02
