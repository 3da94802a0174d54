"""The notebooks in notebooks/ run top to bottom, headless, in their short
mode (CPG_DRAKE_NOTEBOOK_SHORT=1), so CI fails when one breaks; and the
committed notebooks carry no outputs.

The full mode (the trained gait, the whole paper trials: about 15 minutes)
is marked slow: ``pytest -m slow tests/test_notebooks.py``.
"""

from pathlib import Path

import nbformat
import pytest

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
SHORT_TIMEOUT_S = 300
FULL_TIMEOUT_S = 3600

# Files each notebook saves in its output folder (a sample, to check that
# the plots were made, not only that no cell raised).
EXPECTED_FILES = {
    "01_cpg_model": ["fourier.png", "limit_cycle.png", "floquet.png",
                     "perturbation.png", "training_loss.png"],
    "02_walking_diagram": ["rpy.png", "joint_tracking.png",
                           "foot_forces.png", "neurons.png", "frame.png",
                           "diagram.dot", "run/metrics.json"],
    "03_paper_trials": ["slope_12deg/rpy.png", "push_2000N/rpy.png",
                        "rock_bars/rpy.png", "ablation_roll.png"],
    "04_cpg_comparison": ["limit_cycle.png", "phase_map.png",
                          "perturbation.png", "patterns.png",
                          "transitions.png", "flat_runs.png",
                          "run_hopf/metrics.json"],
    "05_gaits": ["gaits.png", "footfalls.png", "gait_change.png",
                 "change_routed/metrics.json"],
}


def _Ids(paths):
    return [p.stem for p in paths]


def test_every_notebook_is_listed():
    assert [p.stem for p in NOTEBOOKS] == sorted(EXPECTED_FILES)


def _Execute(path, tmp_path, monkeypatch, short, timeout):
    from nbclient import NotebookClient

    # The kernel inherits the environment.
    monkeypatch.setenv("CPG_DRAKE_NOTEBOOK_SHORT", "1" if short else "0")
    monkeypatch.setenv("CPG_DRAKE_NOTEBOOK_OUT", str(tmp_path))
    monkeypatch.setenv("CPG_DRAKE_USE_MESHCAT", "0")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, kernel_name="python3", timeout=timeout,
        resources={"metadata": {"path": str(path.parent)}})
    client.execute()  # raises CellExecutionError on the first failing cell
    return nb


def _CheckExecuted(nb, path, tmp_path):
    images = 0
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        for output in cell.outputs:
            assert output.output_type != "error", output
            if "image/png" in output.get("data", {}):
                images += 1
    assert images >= 3, f"{path.name} showed only {images} figures"
    out = tmp_path / path.stem
    for name in EXPECTED_FILES[path.stem]:
        assert (out / name).is_file(), f"{path.name} did not write {name}"
        assert (out / name).stat().st_size > 0


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_Ids(NOTEBOOKS))
def test_notebook_runs_in_short_mode(path, tmp_path, monkeypatch):
    nb = _Execute(path, tmp_path, monkeypatch, short=True,
                  timeout=SHORT_TIMEOUT_S)
    _CheckExecuted(nb, path, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=_Ids(NOTEBOOKS))
def test_notebook_runs_in_full_mode(path, tmp_path, monkeypatch):
    nb = _Execute(path, tmp_path, monkeypatch, short=False,
                  timeout=FULL_TIMEOUT_S)
    _CheckExecuted(nb, path, tmp_path)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_Ids(NOTEBOOKS))
def test_committed_notebook_has_no_outputs(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    for n, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        assert cell.outputs == [], f"{path.name} cell {n} has outputs"
        assert cell.execution_count is None, \
            f"{path.name} cell {n} has an execution count"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_Ids(NOTEBOOKS))
def test_notebook_has_a_short_mode_parameters_cell(path):
    nb = nbformat.read(path, as_version=4)
    first = next(c for c in nb.cells if c.cell_type == "code")
    assert "CPG_DRAKE_NOTEBOOK_SHORT" in first.source
    assert "SHORT" in first.source
    assert "parameters" in first.metadata.get("tags", [])
    assert nb.metadata["kernelspec"]["name"] == "python3"
    # The notebooks use the library rather than redefining it.
    sources = "\n".join(c.source for c in nb.cells
                        if c.cell_type == "code")
    assert "from cpg_drake" in sources

