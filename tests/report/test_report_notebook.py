"""notebooks/analysis.ipynb executes against a fixture record and rebuilds its tables."""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "analysis.ipynb"


def test_notebook_rebuilds_traversal_tables_and_plots(hand_db, monkeypatch):
    monkeypatch.setenv("LUNAREXP_DB", hand_db[0])
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(
        nb,
        timeout=120,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    ).execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    html = "".join(o.get("data", {}).get("text/html", "") for o in outputs)
    # Rigid slow |torque| {1, 2, 3, 4} x 4: 2.5 ± 1.15 (see test_report_tables).
    assert "Absolute joint torque (Nm, per joint)" in html and "2.5 ± 1.15" in html
    assert any("image/png" in o.get("data", {}) for o in outputs)
