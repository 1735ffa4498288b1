"""The notebooks in notebooks/ run top to bottom and produce their figures.

Each notebook is executed in a fresh "python3" kernel with nbclient (cwd = notebooks/,
MPLBACKEND=Agg), on an in-memory copy: nothing executed is written back. The notebooks
carry their own numeric checks (assert cells: critical speeds against Campbell crossings,
run-up peaks against critical speeds, AD against finite differences, identify against an
independent scipy fit); a failing assert fails the test. Every figure must appear twice: as
an image/png output of the executed notebook and as a PNG file in the folder named by
ROTORJAX_NOTEBOOK_FIGURES.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

# the notebook runners are test dependencies (pip install -e ".[test]"): missing, the
# notebooks would go untested, so this module fails at collection instead of skipping
try:
    nbformat = importlib.import_module("nbformat")
    nbclient = importlib.import_module("nbclient")
    importlib.import_module("ipykernel")
except ImportError as exc:  # pragma: no cover - only without the test extras
    pytest.fail(f"notebook tests need the test extras (pip install -e '.[test]'): {exc}", pytrace=False)

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
CELL_TIMEOUT_S = 300

#: notebook -> the PNG files it must write (and show)
FIGURES = {
    "01_campbell_critical_speeds.ipynb": ["01_campbell.png", "01_mode_shapes_1800rpm.png"],
    "02_fit_resonances.ipynb": ["02_campbell_before_after.png", "02_runup_fitted.png"],
    "03_sensitivity.ipynb": ["03_tornado.png", "03_montecarlo.png"],
    "04_unbalance_runup.ipynb": [
        "04_runup_separator.png",
        "04_runup_coupling_velocity.png",
        "04_orbits_separator.png",
        "04_runup_anisotropic.png",
        "04_orbits_anisotropic.png",
    ],
    "05_paper_reproduction.ipynb": ["05_paper_campbell.png"],
}

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_every_notebook_is_listed():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(FIGURES)


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_notebook_is_stored_without_outputs(name):
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{name} cell {i} has stored outputs"
            assert cell.execution_count is None, f"{name} cell {i} has an execution count"


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_notebook_runs_and_makes_its_figures(name, tmp_path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("ROTORJAX_NOTEBOOK_FIGURES", str(tmp_path))
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        allow_errors=False,
        resources={"metadata": {"path": str(NOTEBOOKS)}},
    )
    client.execute()  # raises CellExecutionError (with the traceback) on any error

    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert errors == []
    images = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if o.output_type in ("display_data", "execute_result") and "image/png" in o.get("data", {})
    ]
    expected = FIGURES[name]
    assert len(images) == len(expected), f"{name}: {len(images)} inline figures, expected {len(expected)}"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(expected)
    for fig in expected:
        data = (tmp_path / fig).read_bytes()
        assert data[:8] == PNG_SIGNATURE, fig
        assert len(data) > 10_000, f"{fig} is only {len(data)} bytes"
