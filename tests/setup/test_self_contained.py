"""The repository stands on its own: no tracked file points to reading notes or paths
that exist only on a development machine."""

from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# Citations of reading notes by their slip numbers, as they appeared before the docs/ pages.
NOTE_CITATION = re.compile(r"NOTES\.md|NOTES slip|NOTES \d|\bslips? \d\b(?!\.)")
# Paths of this machine, derived here rather than written down: the checkout itself and the
# folder it sits in (that one not when it is the temporary folder, where /tmp paths such as
# a test's scratch database are the machine's normal throw-away places, not a checkout's).
_HOMES = [ROOT] + ([ROOT.parent] if ROOT.parent != Path(tempfile.gettempdir()).resolve() else [])
MACHINE_PATH = re.compile("|".join(re.escape(str(h)) + "/" for h in _HOMES))
RELATIVE_PATH = re.compile(r"(?:\.\./)+[\w.-]+")
THIS_FILE = Path(__file__).resolve().relative_to(ROOT).as_posix()


def points_outside(name: str, line: str) -> bool:
    """A reading-note citation, an absolute path on this machine, or a relative path that
    climbs out of the repository from file ``name``."""
    if NOTE_CITATION.search(line) or MACHINE_PATH.search(line):
        return True
    here = (ROOT / name).parent
    return any(not (here / m).resolve().is_relative_to(ROOT) for m in RELATIVE_PATH.findall(line))


def test_no_tracked_file_points_outside_the_repository():
    files = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    hits = []
    for name in files:
        if name == THIS_FILE or name.endswith(".lock"):
            continue
        try:
            text = (ROOT / name).read_text()
        except (UnicodeDecodeError, FileNotFoundError):
            continue
        hits += [
            f"{name}:{i}: {line.strip()}"
            for i, line in enumerate(text.splitlines(), 1)
            if points_outside(name, line)
        ]
    assert not hits, "write the convention into docs/ and point there:\n" + "\n".join(hits)


def test_docs_sections_that_the_code_cites_exist():
    cited = set()
    for path in ROOT.rglob("*"):
        if path.suffix not in {".py", ".yaml", ".md", ".ipynb"} or ".venv" in path.parts:
            continue
        text = re.sub(r"\n\s*#\s*", " ", path.read_text())  # titles wrapped in yaml comments
        cited |= set(re.findall(r'docs/conventions\.md,? \\?"([^"\\]+)\\?"', text))
    headings = set(re.findall(r"^## (.+)$", (ROOT / "docs/conventions.md").read_text(), re.M))
    assert cited, "the code cites docs/conventions.md sections by title"
    assert cited <= headings, f"cited but missing in docs/conventions.md: {cited - headings}"
