"""The notebooks in analysis/ run top to bottom against a real store and write what they say.

One store per module: three small smoke sweeps made by the real ``hx-run -m`` (a chain slice, a continuous
exploration slice on Acrobot, a Table 2 slice smaller than smoke), under a minute on two cores. Each notebook then
runs in a fresh kernel - this interpreter's ``ipykernel``, named by a kernelspec written for the test, so
that no user-level ``python3`` kernelspec can point elsewhere - with ``MLFLOW_TRACKING_URI`` and
``HX_REPORT_DIR`` in the kernel's environment, and the test reads the files it wrote.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import nbformat
import pytest
from forked_cli import run_cli
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import AsyncKernelManager
from nbclient import NotebookClient
from store_template import seed_store

from hx.analysis import paper

REPO = Path(__file__).resolve().parents[1]
NOTEBOOKS = REPO / "analysis"
CELL_TIMEOUT = 120  # seconds per cell
PNG = b"\x89PNG\r\n\x1a\n"
SWEEPS = {  # sweep name -> the hx-run -m overrides of its slice (4 runs each)
    "chain": ["paper=chain", "scale=smoke", "method=max,random", "seed=0,1"],
    # two methods, two seeds: what the notebook draws and tables (random in ours' place, the cheapest to run;
    # the notebook reads every method alike)
    "extended_disagreement": ["paper=extended_disagreement", "scale=smoke", "env=acrobot",
                              "method=disagreement,random", "seed=0,1"],
    # smaller than scale=smoke: the notebook reads the runs, not what they learnt (the sweep's own
    # env=halfcheetah is named so that env.max_episode_steps, the evaluation episodes' length, is a key)
    "table2": ["paper=table2", "scale=smoke", "method=ours,sac", "seed=0", "transfer.warmup=true,false",
               "sac@transfer.agent=sac_v1", "env=halfcheetah", "env.max_episode_steps=100", "experiment.steps=100",
               "transfer.warmup_steps=50", "transfer.total_steps=200", "transfer.eval_every=1000"],
}
KERNEL = "hx-test-python"


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    """(uri, {sweep name: parent run id}) of a store holding the three slices."""
    tmp = tmp_path_factory.mktemp("notebook-store")
    uri = f"sqlite:///{seed_store(tmp / 'mlflow.db')}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}
    parents = {}
    for name, overrides in SWEEPS.items():
        sweep_dir = tmp / "multirun" / name
        proc = run_cli(["-m", f"hydra.sweep.dir={sweep_dir}", f"tracking.uri={uri}", *overrides], tmp, env,
                       timeout=300)
        assert proc.returncode == 0, f"hx-run -m {' '.join(overrides)} failed:\n{proc.stdout}\n{proc.stderr}"
        parents[name] = (sweep_dir / "mlflow_parent_run_id").read_text().strip()
    return uri, parents


@pytest.fixture(scope="module")
def kernel_dir(tmp_path_factory):
    """A kernelspec folder whose one kernel is ``python -m ipykernel_launcher`` of this interpreter."""
    root = tmp_path_factory.mktemp("kernels")
    spec = root / KERNEL
    spec.mkdir()
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "hx tests", "language": "python"}))
    return root


def execute(name: str, kernel_dir: Path, cwd: Path, **params: str):
    """Run analysis/<name>.ipynb in a fresh kernel with ``params`` as environment variables (cwd ``cwd``);
    return the executed notebook. A cell that raises fails the test with its traceback."""
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    km = AsyncKernelManager(kernel_name=KERNEL, kernel_spec_manager=KernelSpecManager(
        kernel_dirs=[str(kernel_dir)], ensure_native_kernel=False))
    env = {k: v for k, v in os.environ.items() if not k.startswith("HX_")}
    env.update(OMP_NUM_THREADS="1", **params)
    client = NotebookClient(nb, km=km, timeout=CELL_TIMEOUT, resources={"metadata": {"path": str(cwd)}})
    client.execute(env=env)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors, f"{name}.ipynb: {errors}"
    return nb


def printed(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs
                   if o.output_type == "stream")


def markdown_rows(text: str) -> list[list[str]]:
    """The rows of the first Markdown table in ``text`` (header included, the |---| line left out)."""
    rows = [[c.strip() for c in line.strip().strip("|").split(" | ")] for line in text.splitlines()
            if line.startswith("|") and not line.startswith("|---")]
    return rows


def is_png(path: Path) -> bool:
    return path.is_file() and path.read_bytes()[:8] == PNG


@pytest.fixture(scope="module")
def run_notebook(sweeps, kernel_dir, tmp_path_factory):
    uri, _ = sweeps

    def _run(name: str, **params: str):
        out = tmp_path_factory.mktemp(f"report-{name}")
        nb = execute(name, kernel_dir, out, MLFLOW_TRACKING_URI=uri, HX_REPORT_DIR=str(out / "files"), **params)
        return nb, out / "files"

    return _run


# --- every notebook, checked -------------------------------------------------------------------------

def test_every_notebook_is_tested_and_stored_without_outputs():
    names = sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb"))
    assert names == ["chain", "exploration_curves", "table1", "table2"]  # a new notebook needs a test below
    for name in names:
        nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
        nbformat.validate(nb)
        code = [c for c in nb.cells if c.cell_type == "code"]
        assert code and nb.cells[0].cell_type == "markdown", name
        assert "os.environ" in code[0].source and "HX_REPORT_DIR" in code[0].source, name  # parameters first
        assert all(c.outputs == [] and c.execution_count is None for c in code), f"{name}.ipynb has stored outputs"


def test_chain_notebook(run_notebook):
    nb, out = run_notebook("chain")
    assert is_png(out / "chain.png")
    rows = markdown_rows((out / "chain.md").read_text())
    assert rows[0] == ["method", "seeds", "episodes to full coverage", "final transitions explored", "IQM [95% CI]"]
    assert [r[0] for r in rows[1:]] == ["max", "random"] and all(r[1] == "2" for r in rows[1:])
    assert [line.split(",")[0] for line in (out / "chain.csv").read_text().splitlines()] == ["method", "max", "random"]
    assert "the newest chain sweep" in printed(nb)


def test_chain_notebook_without_a_sweep_of_that_name_reads_every_chain_run(run_notebook):
    nb, out = run_notebook("chain", HX_SWEEP_NAME="no-such-sweep")
    assert "every run with kind=explore, env=chain" in printed(nb)
    assert [r[0] for r in markdown_rows((out / "chain.md").read_text())[1:]] == ["max", "random"]


def test_exploration_curves_notebook(run_notebook):
    nb, out = run_notebook("exploration_curves")
    assert is_png(out / "coverage.png") and is_png(out / "profile.png")  # the performance profile
    assert "disagreement: final coverage IQM " in printed(nb) and "random: final coverage IQM " in printed(nb)
    assert "over 2 runs" in printed(nb)
    rows = markdown_rows((out / "final_coverage.md").read_text())
    assert rows[0] == ["method", "acrobot"]
    assert [r[0] for r in rows[1:]] == ["disagreement", "random"] and all("(n=2)" in r[1] for r in rows[1:])
    curves = (out / "coverage.csv").read_text().splitlines()
    assert curves[0] == "panel,label,step,mean,std,n"
    assert {tuple(line.split(",")[:2]) for line in curves[1:]} == {("acrobot", "disagreement"), ("acrobot", "random")}


def test_table1_notebook_from_the_presets(run_notebook):
    nb, out = run_notebook("table1")
    rows = markdown_rows((out / "table1.md").read_text())
    assert rows[0] == ["", *(label for _, label in paper.TABLE1_METHODS)]  # 5 method columns
    assert [r[0] for r in rows[1:]] == [label for _, label in paper.TABLE1_ROWS]
    assert all(len(r) == 6 and "*" not in "".join(r) for r in rows[1:])
    assert "no table1 sweep" in printed(nb) and not (out / "table1_runs.md").exists()


def test_table1_notebook_from_a_sweeps_params(run_notebook, sweeps):
    _, parents = sweeps
    _nb, out = run_notebook("table1", HX_SWEEP_PARENT=parents["table2"])
    rows = {r[0]: r[1:] for r in markdown_rows((out / "table1_runs.md").read_text())}
    assert rows[""] == [label for _, label in paper.TABLE1_METHODS]
    assert rows["learning rate"] == ["1e-3", "no runs", "no runs", "no runs", "3e-4"]  # ours and sac ran
    assert (out / "table1.md").is_file() and (out / "table1_runs.csv").is_file()


def test_table2_notebook(run_notebook):
    nb, out = run_notebook("table2")
    assert is_png(out / "table2.png")
    text = (out / "table2.md").read_text()
    rows = markdown_rows(text)
    assert rows[0] == ["task agent's SAC set", *(label for _, _, label in paper.TABLE2_COLUMNS)]  # 4 methods
    assert [r[0] for r in rows[1:]] == ["SAC v1", "exp"]
    # one seed per cell: its IQM is that seed, with no interval
    assert all("(n=1) \\| IQM " in cell and "(n=1, no interval) vs " in cell for cell in rows[1][1:])
    assert all(cell.startswith("no runs (paper ") for cell in rows[2][1:])  # the slice has no exp runs
    assert "![" in text and "transfer.total_steps=" in text
    records = (out / "table2.csv").read_text().splitlines()
    assert records[0].startswith("row,column,method,warmup,n,") and len(records) == 1 + 8
    assert "the newest table2 sweep" in printed(nb)


def test_hx_report_table2_over_the_smoke_sweep(sweeps, tmp_path, capsys):
    """hx-report table2 on a real smoke sweep: mean +- std, IQM [95% CI] and the published value."""
    from hx.analysis.report import main

    uri, parents = sweeps
    assert main(["table2", "--uri", uri, "--parent", parents["table2"], "--out", str(tmp_path), "--no-log"]) == 0
    out = capsys.readouterr().out
    published = "{:.0f} +- {:.0f}".format(*paper.TABLE2[("sac_v1", "ours", True)])
    line = next(row for row in out.splitlines() if row.startswith("SAC v1"))
    assert line.count("| IQM ") == 4 and line.count(" vs ") == 4 and published in line
