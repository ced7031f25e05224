"""Issue 35, points 1 and 7, as a user meets them: an ablation sweep of one method (two settings of
``reward.space``, one seed) read by hx-report explore, hx-report curves and hx.api never counts the
two settings as two seeds; ``--by`` chooses the settings and says what it pools; no IQM interval
below 5 seeds; the coverage axis ends where the curves do; hx.api's misspelled filter and missing
store are said in Python's terms. Every command runs in a subprocess, as a user runs it."""
from __future__ import annotations

import csv
import io
import os
import subprocess
import textwrap
from pathlib import Path

import pytest
from forked_cli import run_cli, run_module
from mlflow.tracking import MlflowClient
from store_template import seed_store

pytestmark = pytest.mark.slow  # starts a real sweep (tests/conftest.py)

SWEEP = ("env=acrobot", "method=disagreement", "reward.space=next_state,output", "seed=0", "scale=smoke")
LABELS = ["reward.space=next_state", "reward.space=output"]


def _env() -> dict:
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The ablation sweep of the issue, run once: (folder, store URI, parent run id, hx-run's output)."""
    tmp = tmp_path_factory.mktemp("ablation")
    uri = f"sqlite:///{tmp / 'mlflow.db'}"
    seed_store(tmp / "mlflow.db")
    proc = run_cli(["-m", *SWEEP, f"hydra.sweep.dir={tmp / 'sweep'}", f"tracking.uri={uri}"], cwd=tmp, env=_env(),
                   timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (parent,) = MlflowClient(uri).search_runs(["1"], "tags.`hx.sweep` = 'true'")
    return tmp, uri, parent.info.run_id, proc.stdout


def _report(tmp: Path, uri: str, *args: str) -> subprocess.CompletedProcess:
    return run_module("hx.analysis.report", [*args, "--uri", uri], tmp, _env(), timeout=300)


def _rows(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("acrobot ")]


def test_explore_prints_two_settings_each_n_1_labelled_by_reward_space(sweep):
    tmp, uri, parent, sweep_out = sweep
    assert [line.split()[2] for line in _rows(sweep_out)] == LABELS  # the sweep's own summary, already
    proc = _report(tmp, uri, "explore", "--out", str(tmp / "explore"), "--no-log")
    assert proc.returncode == 0, proc.stderr
    rows = _rows(proc.stdout)
    assert [row.split()[:3] for row in rows] == [["acrobot", "disagreement", label] for label in LABELS]
    for row in rows:
        assert "(n=1)" in row and "(n=1, no interval)" in row and "[" not in row and "n=2" not in row
    assert "3 seeds" not in proc.stdout
    records = list(csv.DictReader(io.StringIO((tmp / "explore" / "explore.csv").read_text())))
    assert [(r["method"], r["setting"], r["n"]) for r in records] == [("disagreement", label, "1") for label in LABELS]
    assert all(r["iqm_ci_low"] == "" for r in records)
    assert sorted(p.name for p in (tmp / "explore").iterdir()) == ["explore.csv", "explore.md", "explore.png"]
    logged = {a.path for a in MlflowClient(uri).list_artifacts(parent, "report/explore")}  # by the sweep's end
    assert logged == {"report/explore/explore.md", "report/explore/explore.csv", "report/explore/explore.png"}
    md = MlflowClient(uri).download_artifacts(parent, "report/explore/explore.md", str(tmp / "logged"))
    assert "| reward.space=output |" in Path(md).read_text()


def test_curves_keep_the_settings_apart_and_log_them_on_the_parent(sweep):
    tmp, uri, parent, _ = sweep
    proc = _report(tmp, uri, "curves", "--parent", parent, "--out", str(tmp / "curves"))
    assert proc.returncode == 0, proc.stderr
    assert ("  - env acrobot: disagreement reward.space=next_state (n=1), disagreement reward.space=output (n=1)"
            in proc.stdout.splitlines())
    labels = {row["label"] for row in csv.DictReader(io.StringIO((tmp / "curves" / "curves.csv").read_text()))}
    assert labels == {f"disagreement {label}" for label in LABELS}
    assert (tmp / "curves" / "coverage.png").stat().st_size > 1000
    assert f"logged them on sweep run {parent}" in proc.stdout
    logged = {a.path for a in MlflowClient(uri).list_artifacts(parent, "report/curves")}
    assert logged == {"report/curves/curves.md", "report/curves/curves.csv", "report/curves/coverage.png"}


def test_by_pools_what_it_does_not_name_and_says_so_without_an_interval(sweep):
    tmp, uri, _, _ = sweep
    proc = _report(tmp, uri, "explore", "--by", "model.lr", "--out", str(tmp / "by"), "--no-log")
    assert proc.returncode == 0, proc.stderr
    (row,) = _rows(proc.stdout)
    assert row.split()[:3] == ["acrobot", "disagreement", "model.lr=0.0001"]
    assert "(n=2)" in row and "(n=2, no interval)" in row and "[" not in row
    lines = [line.strip() for line in proc.stdout.splitlines()]
    assert "Pooled as seeds, as --by asked: reward.space = next_state, output." in lines
    assert any(line.startswith("IQM without an interval below 5 seeds") for line in lines)
    assert "3 seeds" not in proc.stdout


def test_a_by_that_no_run_has_or_that_is_no_setting_is_refused(sweep):
    tmp, uri, _, _ = sweep
    proc = _report(tmp, uri, "explore", "--by", "reward.spcae", "--out", str(tmp / "typo"))
    assert proc.returncode == 2 and not proc.stdout
    assert proc.stderr.strip().splitlines() == [
        "hx-report: --by reward.spcae is not allowed: none of the 2 runs has a setting, param or tag "
        "'reward.spcae'; the settings their overrides set: reward.space, scale"]
    assert not (tmp / "typo").exists()
    proc = _report(tmp, uri, "curves", "--by", "seed", "--out", str(tmp / "seed"))
    assert proc.returncode == 2 and "--by seed is not allowed" in proc.stderr and not (tmp / "seed").exists()


def test_the_coverage_axis_ends_where_the_smoke_curves_do(sweep):
    from hx.analysis import store
    from hx.analysis.curves import coverage_curves

    _, uri, parent, _ = sweep
    client = store.connect(uri)
    runs = store.find_runs(client, parent=parent)
    high = max(r.data.metrics["coverage"] for r in runs)
    assert high < 0.2  # a smoke run explores a few percent
    fig = coverage_curves(runs, client=client)
    bottom, top = fig.axes[0].get_ylim()
    assert bottom == 0 and high < top <= 1.1 * high
    assert len(fig.axes[0].lines) == 2  # a line per setting


API = textwrap.dedent("""
    import sys
    from hx import api
    rows = api.load_runs(sys.argv[1])
    print("rows", sorted((r["method"], r["setting"]) for r in rows))
    try:
        api.load_runs(sys.argv[1], envv="acrobot")
    except ValueError as err:
        print("filter", err)
    try:
        api.load_runs()
    except LookupError as err:
        print("store", err)
""")


def test_the_api_labels_the_settings_names_its_filters_and_says_how_to_pass_a_store(sweep, tmp_path):
    _, uri, _, _ = sweep
    # the script a user would run, in a process of its own forked off the tests' server (tests/forked_cli.py),
    # which has imported MLflow but no hx: hx.api is imported, and the store looked for, as in a new interpreter
    (tmp_path / "api_questions.py").write_text(API)
    proc = run_module("api_questions", [uri], tmp_path, _env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == f"rows {[('disagreement', label) for label in LABELS]}"
    assert lines[1] == ("filter load_runs(envv=...): no filter 'envv'; did you mean env? the filters are parent, "
                        "sweep, method, env, seed, kind, status (kind: explore or transfer)")
    assert lines[2].startswith(f"store no MLflow store at sqlite:///{tmp_path / 'mlflow.db'} (no such file); pass "
                               "the store as uri=")
    assert "--uri" not in lines[2] and 'os.environ["MLFLOW_TRACKING_URI"]' in lines[2]
    assert not (tmp_path / "mlflow.db").exists()
