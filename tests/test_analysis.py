"""hx.analysis and hx-report on a store filled with known synthetic runs (numbers checked by hand), and
Table 1 composed from the method presets against the published values: a drifting preset fails here."""
from __future__ import annotations

import math

import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from store_template import seed_store

from hx.analysis import chain_coverage_table, paper, paper_tables, store
from hx.analysis.aggregate import aggregate, field, group, mean_curve, summarize
from hx.analysis.curves import coverage_curves, return_curves, save
from hx.analysis.exploration import exploration
from hx.analysis.report import main
from hx.store.tracking import Run, artifact_root, flatten

SAC_V1 = {"name": "sac_v1", "learning_rate": 3e-4, "batch_size": 256, "alpha": 1.0, "hidden_sizes": [256, 256],
          "gamma": 0.99, "tau": 5e-3, "reward_scale": 5.0}
EXP = {"name": "exp", "learning_rate": 1e-3, "batch_size": 4096, "alpha": 0.02, "hidden_sizes": [256, 256],
       "gamma": 0.99, "tau": 5e-3, "reward_scale": 1.0}

# final_return per (agent, method, warmup): one value per seed. ("exp", "sac", False) has no runs.
FINALS = {
    ("sac_v1", "ours", True): [100.0, 110.0, 120.0],    # mean 110, sample std 10
    ("sac_v1", "ours", False): [90.0, 90.0, 96.0],      # mean 92, std sqrt(12) = 3.4641
    ("sac_v1", "sac", True): [50.0, 70.0],              # mean 60, std sqrt(200) = 14.142
    ("sac_v1", "sac", False): [40.0],                   # n=1: std undefined
    ("exp", "ours", True): [200.0, 220.0, 240.0],       # mean 220, std 20
    ("exp", "ours", False): [10.0, 20.0, 30.0],
    ("exp", "sac", True): [5.0, 5.0, 5.0],              # std 0
}
EVAL_STEPS = [0, 1000, 2000]


def _run(uri, name, tags, params=None, parent=None, root=None):
    run = Run(uri, "hx", run_name=name, tags=tags, parent_run_id=parent, artifact_location=root)
    if params:
        run.log_params(flatten(params))
    return run


def _sweep(uri, name, root):
    return _run(uri, f"{name} sweep", {"hx.sweep": "true", "hx.sweep_name": name}, root=root)


def _tags(method, env, kind, seed):
    return {"method": method, "env": env, "experiment": kind, "seed": str(seed), "scale": "smoke",
            "model": "m", "reward": "r", "policy": "p"}


@pytest.fixture(scope="module")
def filled(tmp_path_factory):
    """A store with an old and a new table2 sweep, a chain sweep, and one run outside any sweep."""
    tmp = tmp_path_factory.mktemp("store")
    uri = f"sqlite:///{seed_store(tmp / 'mlflow.db')}"  # a copied empty store: its making is not the question
    root = artifact_root(uri, None)
    ids = {}

    old = _sweep(uri, "table2", root)  # an older sweep of the same name: not the one read by default
    r = _run(uri, "ours-halfcheetah-s0", _tags("ours", "halfcheetah", "transfer", 0),
             {"transfer": {"warmup": True, "agent": SAC_V1}, "sac": EXP}, parent=old.run_id)
    r.log_metrics({"final_return": 99999.0}, step=2000)
    r.end()
    old.end()

    sweep = _sweep(uri, "table2", root)
    ids["table2"] = sweep.run_id
    for (agent, method, warmup), finals in FINALS.items():
        for seed, final in enumerate(finals):
            sac = EXP if method == "ours" else SAC_V1
            run = _run(uri, f"{method}-halfcheetah-s{seed}", _tags(method, "halfcheetah", "transfer", seed),
                       {"transfer": {"warmup": warmup, "agent": SAC_V1 if agent == "sac_v1" else EXP,
                                     "total_steps": 2000}, "sac": sac, "seed": seed,
                        "experiment": {"name": "transfer", "sweep": "table2"}}, parent=sweep.run_id)
            for step in EVAL_STEPS:  # a straight line from 0 to the final return
                run.log_metrics({"eval/return": final * step / EVAL_STEPS[-1]}, step=step)
            run.log_metrics({"final_return": final, "best_return": final}, step=EVAL_STEPS[-1])
            run.end()
    failed = _run(uri, "ours-halfcheetah-s9", _tags("ours", "halfcheetah", "transfer", 9),
                  {"transfer": {"warmup": True, "agent": SAC_V1}}, parent=sweep.run_id)
    failed.end("FAILED")
    sweep.end()

    chain = _sweep(uri, "chain", root)
    ids["chain"] = chain.run_id
    chain_runs = {  # method -> per seed: episodes_to_full or None, the curve of transitions explored
        "ours": [(6, np.linspace(0.2, 1.0, 6)), (6, np.linspace(0.3, 1.0, 6)), (7, np.linspace(0.2, 1.0, 7))],
        "max": [(5, np.linspace(0.4, 1.0, 5)), (None, np.linspace(0.1, 0.9, 30)), (9, np.linspace(0.2, 1.0, 9))],
        "random": [(None, np.linspace(0.1, 0.51, 30)), (None, np.linspace(0.1, 0.64, 30)),
                   (None, np.linspace(0.1, 0.6, 30))],
    }
    for method, seeds in chain_runs.items():
        for seed, (full, curve) in enumerate(seeds):
            run = _run(uri, f"{method}-chain-s{seed}", _tags(method, "chain", "explore", seed),
                       {"experiment": {"name": "explore", "episodes": 30, "sweep": "chain"}}, parent=chain.run_id)
            for episode, value in enumerate(curve, start=1):
                run.log_metrics({"transitions_explored": value, "states_visited": value}, step=episode)
            summary = {"final_transitions_explored": curve[-1]}
            if full is not None:
                summary["episodes_to_full"] = full
            run.log_metrics(summary, step=len(curve))
            run.end()
    chain.end()

    lone = _run(uri, "disagreement-antmaze-s0", _tags("disagreement", "antmaze", "explore", 0))
    for step, value in ((250, 0.1), (500, 0.3), (750, 0.4)):
        lone.log_metrics({"coverage": value}, step=step)
    lone.log_metrics({"final_coverage": 0.4}, step=750)
    lone.end()
    ids["lone"] = lone.run_id
    return uri, ids


@pytest.fixture
def client(filled):
    return MlflowClient(filled[0])


# --- aggregation, by hand --------------------------------------------------------------------------

def test_summarize_is_mean_and_sample_std():
    s = summarize([100, 110, 120])
    assert (s.mean, s.std, s.n) == (110.0, 10.0, 3)  # sqrt(((-10)^2 + 0 + 10^2) / (3 - 1)) = 10
    assert s.format() == "110 +- 10 (n=3)"
    one = summarize([40.0])
    assert one.n == 1 and math.isnan(one.std) and one.format() == "40 (n=1)"
    assert summarize([]).format() == "no runs"
    assert summarize([1.0, float("nan"), 3.0]).n == 2


def test_aggregate_and_group_over_the_store(filled, client):
    runs = store.find_runs(client, sweep="table2")
    keys = ("params.transfer.agent.name", "method", "params.transfer.warmup")
    stats = aggregate(runs, "final_return", keys)
    assert stats[("sac_v1", "ours", "True")].mean == 110.0
    assert stats[("sac_v1", "ours", "True")].std == pytest.approx(10.0)
    assert stats[("sac_v1", "ours", "True")].n == 3  # the failed seed 9 has no final_return
    assert stats[("sac_v1", "ours", "False")].mean == 92.0
    assert stats[("sac_v1", "ours", "False")].std == pytest.approx(math.sqrt(12))
    assert stats[("sac_v1", "sac", "True")].std == pytest.approx(math.sqrt(200))
    assert stats[("exp", "sac", "True")].std == 0.0
    assert ("exp", "sac", "False") not in stats
    groups = group(runs, ("method",))
    assert list(groups) == [("ours",), ("sac",)] and len(groups[("ours",)]) == 13
    assert field(runs[0], "transfer.warmup") in ("True", "False") and field(runs[0], "final_return", 0) is not None


def test_mean_curve_on_a_common_grid_by_hand():
    a = (np.array([0, 10, 20]), np.array([0.0, 1.0, 2.0]))
    b = (np.array([0, 20]), np.array([0.0, 6.0]))  # interpolated at 10: 3.0
    c = mean_curve([a, b])
    assert c.steps.tolist() == [0, 10, 20]
    assert c.mean.tolist() == [0.0, 2.0, 4.0]
    assert c.std[1] == pytest.approx(math.sqrt(2))  # values 1 and 3: sqrt((1 + 1) / 1)
    assert c.n.tolist() == [2, 2, 2]
    short = (np.array([0, 10]), np.array([0.5, 1.0]))  # stopped early (coverage full)
    held = mean_curve([a, short], hold_last=True)
    assert held.mean.tolist() == [0.25, 1.0, 1.5] and held.n.tolist() == [2, 2, 2]
    cut = mean_curve([a, short])
    assert cut.mean[2] == 2.0 and cut.n[2] == 1 and math.isnan(cut.std[2])


# --- finding runs ----------------------------------------------------------------------------------

def test_find_runs_filters(filled, client):
    _uri, ids = filled
    latest = store.latest_sweep(client, "table2")
    assert latest.info.run_id == ids["table2"]
    children = store.find_runs(client, parent=ids["table2"])
    assert len(children) == sum(map(len, FINALS.values())) + 1
    assert not any(store.is_sweep_parent(r) for r in store.find_runs(client))
    assert len(store.find_runs(client, sweep="table2")) == len(children)  # not the older sweep's run
    assert len(store.find_runs(client, sweep="chain", method="max")) == 3
    assert {r.data.tags["seed"] for r in store.find_runs(client, sweep="chain", seed=1)} == {"1"}
    assert [r.info.run_id for r in store.find_runs(client, kind="explore", env="antmaze")] == [ids["lone"]]
    assert len(store.find_runs(client, parent=ids["table2"], status="FAILED")) == 1
    assert store.find_runs(client, sweep="no-such-sweep") == []
    assert store.find_runs(client, experiment="no-such-experiment") == []


def test_metric_history_is_sorted_arrays(filled, client):
    steps, values = store.metric_history(client, filled[1]["lone"], "coverage")
    assert steps.tolist() == [250, 500, 750] and values.tolist() == [0.1, 0.3, 0.4]
    steps, values = store.metric_history(client, filled[1]["lone"], "not-logged")
    assert steps.size == 0 and values.size == 0


def test_connect_refuses_a_missing_sqlite_file(tmp_path):
    with pytest.raises(store.NoRuns, match="no MLflow store"):
        store.connect(f"sqlite:///{tmp_path}/none.db")
    assert not (tmp_path / "none.db").exists()


# --- tables ----------------------------------------------------------------------------------------

def test_table2_layout_published_values_and_z(filled, client):
    table = paper_tables.table2(store.find_runs(client, sweep="table2"))
    assert table.header == ["task agent's SAC set", "ours", "ours (warm-up)", "SAC", "SAC (warm-up)"]
    assert [r[0] for r in table.rows] == ["SAC v1", "exp"] and all(len(r) == 5 for r in table.rows)
    cell = table.cell("SAC v1", "ours (warm-up)")
    z = (110 - 10999) / 355
    # IQM of 3 seeds: their mean; its bootstrap interval would be the lowest to the highest seed, so none
    assert cell == f"110 +- 10 (n=3) | IQM 110 (n=3, no interval) vs 10999 +- 355: {z:+.2f} sd"
    assert table.cell("SAC v1", "SAC") == (f"40 (n=1) | IQM 40 (n=1, no interval) vs 7273 +- 537: "
                                           f"{(40 - 7273) / 537:+.2f} sd")
    assert table.cell("exp", "SAC") == "no runs (paper 6902 +- 696)"
    records = {(r["row"], r["column"]): r for r in table.records}
    assert len(records) == 8
    assert records[("sac_v1", "ours (warm-up)")]["z"] == pytest.approx(z)
    assert records[("sac_v1", "ours (warm-up)")]["iqm"] == pytest.approx(110)
    assert records[("sac_v1", "ours (warm-up)")]["iqm_ci_low"] == ""
    assert records[("exp", "SAC")]["n"] == 0 and records[("exp", "SAC")]["z"] == ""
    assert records[("exp", "ours (warm-up)")]["seeds"] == "0 1 2"
    text = table.text()
    assert "1 run(s) without final_return" in text and "SAC v2" in text and "transfer.total_steps=2000" in text
    assert table.markdown().count("\n|") >= 4 and table.csv().startswith("row,column,method,warmup,n,mean,std")


def test_chain_table_median_range_and_unfinished_seeds(filled, client):
    table = chain_coverage_table.chain(store.find_runs(client, sweep="chain"))
    assert [r[0] for r in table.rows] == ["ours", "max", "random"]  # the paper's order
    assert table.cell("ours", "episodes to full coverage") == "6 [6-7] (3/3 full)"
    assert table.cell("max", "episodes to full coverage") == "7 [5-9] (2/3 full); others 0.90 at ep 30"
    assert table.cell("random", "episodes to full coverage") == "not full; 0.51-0.64 at ep 30"
    assert table.cell("ours", "seeds") == "3"
    assert table.cell("random", "final transitions explored").startswith("0.583 +- ")
    assert table.cell("random", "IQM [95% CI]") == "0.583 (n=3, no interval)"


def test_table1_from_runs_params_marks_no_runs(filled, client):
    table = paper_tables.table1(runs=store.find_runs(client, sweep="table2"))
    assert table.cell("learning rate", "Ours") == "1e-3" and table.cell("reward scale", "SAC Baseline") == "5"
    assert table.cell("batch size", "ICM") == "no runs"
    assert paper_tables.MARK not in "".join(map("".join, table.rows))


def test_table1_marks_a_value_that_differs():
    values = {m: dict(v) for m, v in paper.TABLE1.items()}
    values["max"]["learning_rate"] = 2e-3
    table = paper_tables.table1(values)
    assert table.cell("learning rate", "MAX") == "2e-3* (paper 1e-3)"
    assert table.cell("learning rate", "Ours") == "1e-3"
    assert "max.learning_rate" in table.text()


def test_method_presets_match_the_published_table1():
    """Fails when a method preset (conf/method/*.yaml -> conf/sac/*.yaml) drifts from the supplement."""
    composed = paper_tables.compose_sac()
    drift = [f"{method}.{key}: config {composed[method].get(key)!r}, paper {published!r}"
             for method, row in paper.TABLE1.items() for key, published in row.items()
             if not paper_tables._same(composed[method].get(key), published)]
    assert not drift, "method presets differ from the supplement's Table 1:\n" + "\n".join(drift)
    assert set(composed) == {m for m, _ in paper.TABLE1_METHODS}
    assert paper_tables.MARK not in "".join(map("".join, paper_tables.table1(composed).rows))


def test_paper_data_is_complete():
    assert set(paper.TABLE2) == {(a, m, w) for a, _ in paper.TABLE2_ROWS for m, w, _ in paper.TABLE2_COLUMNS}
    assert paper.TABLE2[("exp", "ours", True)] == (11269.0, 395.0)
    assert "1911.08017" in paper.SOURCE


# --- curves and the command ------------------------------------------------------------------------

def test_curves_are_written_as_png(filled, client, tmp_path):
    runs = store.find_runs(client, sweep="table2")
    path = save(return_curves(runs, client=client), tmp_path / "returns.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    chain = coverage_curves(store.find_runs(client, sweep="chain"), "transitions_explored", client=client)
    assert chain.axes[0].get_xlabel() == "episode" and len(chain.axes[0].lines) == 3
    assert save(chain, tmp_path / "chain.png").stat().st_size > 1000


def test_hx_report_table2_writes_md_csv_png_and_logs_them_on_the_parent(filled, client, tmp_path, capsys):
    uri, ids = filled
    out = tmp_path / "t2"
    assert main(["table2", "--uri", uri, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Table 2" in printed and "vs 10999 +- 355" in printed
    assert "110 +- 10 (n=3) | IQM 110 (n=3, no interval)" in printed
    assert "no runs" in printed
    for name in ("table2.md", "table2.csv", "table2.png"):
        assert (out / name).is_file() and str(out / name) in printed
    assert "![" in (out / "table2.md").read_text()
    logged = {a.path for a in client.list_artifacts(ids["table2"], "report/table2")}
    assert logged == {"report/table2/table2.md", "report/table2/table2.csv", "report/table2/table2.png"}


def test_hx_report_chain_and_curves(filled, tmp_path, capsys):
    uri, ids = filled
    assert main(["chain", "--uri", uri, "--out", str(tmp_path / "c"), "--no-log"]) == 0
    assert "6 [6-7] (3/3 full)" in capsys.readouterr().out
    assert {p.name for p in (tmp_path / "c").iterdir()} == {"chain.md", "chain.csv", "chain.png"}
    assert main(["curves", "--uri", uri, "--parent", ids["table2"], "--out", str(tmp_path / "k"), "--no-log"]) == 0
    assert (tmp_path / "k" / "returns.png").is_file()
    assert "eval/return,sac_v1,ours (warm-up),2000,110" in (tmp_path / "k" / "curves.csv").read_text()


def test_hx_report_table1_prints_table1_from_configs(tmp_path, capsys):
    assert main(["table1", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "SAC Baseline" in printed and "learning rate" in printed and "3e-4" in printed
    assert (tmp_path / "table1.md").is_file() and (tmp_path / "table1.csv").read_text().startswith(",Ours,MAX")


def test_hx_report_without_matching_runs_exits_1(filled, tmp_path, capsys):
    uri, _ = filled
    assert main(["table2", "--uri", f"sqlite:///{tmp_path}/empty.db", "--out", str(tmp_path)]) == 1
    assert "no MLflow store" in capsys.readouterr().err
    assert main(["table2", "--uri", uri, "--parent", "0" * 32, "--out", str(tmp_path)]) == 1
    assert "no run" in capsys.readouterr().err
    assert main(["chain", "--uri", uri, "--sweep", "nope", "--out", str(tmp_path)]) == 1
    assert "no sweep named 'nope'" in capsys.readouterr().err
    assert main(["table2", "--uri", uri, "--parent", filled[1]["chain"], "--out", str(tmp_path / "x")]) == 1
    assert "is a finished run of a Table 2 cell" in capsys.readouterr().err  # a chain sweep: no cell has runs
    assert not (tmp_path / "x").exists()


# --- the pure-exploration table -------------------------------------------------------------------
def test_explore_table_counts_per_env_and_method(tmp_path, capsys):
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"  # a copied empty store
    root = artifact_root(uri, None)
    finals = {("antmaze", "ours"): [5, 4, 6], ("antmaze", "random"): [3, 3], ("acrobot", "max"): [120],
              ("acrobot", "ours"): [10, 12, 14, 16, 18]}
    for (env, method), counts in finals.items():
        for seed, count in enumerate(counts):
            run = _run(uri, f"{method}-{env}-s{seed}", _tags(method, env, "explore", seed), root=root)
            key = "final_cells_visited" if env == "antmaze" else "final_angle_bins_visited"
            run.log_metrics({key: float(count), "final_coverage": count / 7}, step=10000)
            run.end()
    running = _run(uri, "max-antmaze-s0", _tags("max", "antmaze", "explore", 0), root=root)  # unfinished
    running.log_metrics({"coverage": 0.5}, step=250)
    table = exploration(store.find_runs(MlflowClient(uri), kind="explore"))
    rows = {(r[0], r[1]): r for r in table.rows}
    assert list(rows) == [("acrobot", "ours"), ("acrobot", "max"), ("antmaze", "ours"), ("antmaze", "random")]
    assert rows["antmaze", "ours"][2:5] == ["cells_visited", "s0: 5, s1: 4, s2: 6", "5.00 +- 1.00 (n=3)"]
    # below 5 seeds the bootstrap's 95% interval would be the seeds' min and max: the IQM alone
    assert rows["antmaze", "ours"][5] == "5.00 (n=3, no interval)"
    assert rows["antmaze", "random"][4:6] == ["3.00 +- 0.00 (n=2)", "3.00 (n=2, no interval)"]
    assert rows["acrobot", "max"][4:6] == ["120.00 (n=1)", "120.00 (n=1, no interval)"]
    iqm = rows["acrobot", "ours"][5]  # 5 seeds: IQM (the middle three) [bootstrap 95% CI], inside the range
    point, low, high = (float(v) for v in iqm.replace("[", "").replace("]", "").replace(",", "").split())
    assert point == 14.0 and 10.0 < low < 14.0 < high < 18.0
    assert any("1 run(s) without a final count" in n for n in table.notes)
    assert any(n.startswith("IQM without an interval below 5 seeds") for n in table.notes)
    assert not any("3 seeds" in n for n in table.notes)
    records = {(r["env"], r["method"]): r for r in table.records}
    assert records["antmaze", "random"]["iqm_ci_low"] == ""
    assert records["acrobot", "ours"]["iqm_ci_low"] == pytest.approx(low, abs=0.005)
    assert main(["explore", "--uri", uri, "--env", "antmaze", "--out", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "antmaze  ours" in out and "acrobot" not in out.split("\n\n")[1]
    assert (tmp_path / "rep" / "explore.csv").read_text().startswith("env,method,setting,metric,n,mean")
    assert (tmp_path / "rep" / "explore.png").stat().st_size > 0  # the performance profile
    assert main(["explore", "--uri", uri, "--env", "hand_block", "--out", str(tmp_path / "none")]) == 1


# --- settings: a method's runs that differ in an override are never seeds of one -----------------
def test_the_chain_table_has_a_row_per_setting_and_the_pooling_is_said(tmp_path, capsys):
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"  # a copied empty store
    root = artifact_root(uri, None)
    sweep = _sweep(uri, "chain", root)
    episodes = {("ours", "3"): [6, 8], ("ours", "5"): [4, 4], ("max", None): [5, 7]}  # (method, ensemble size)
    for (method, size), seeds in episodes.items():
        for seed, full in enumerate(seeds):
            size_override = f" model.ensemble_size={size}" if size else ""
            overrides = f"env=chain method={method}{size_override} seed={seed}"
            run = _run(uri, f"{method}-chain-s{seed}", {**_tags(method, "chain", "explore", seed),
                                                        "overrides": overrides}, parent=sweep.run_id)
            run.log_metrics({"transitions_explored": 1.0}, step=full)
            run.log_metrics({"final_transitions_explored": 1.0, "episodes_to_full": full}, step=full)
            run.end()
    sweep.end()
    assert main(["chain", "--uri", uri, "--out", str(tmp_path / "c"), "--no-log"]) == 0
    out = capsys.readouterr().out
    rows = [line.split()[:3] for line in out.splitlines() if line.startswith(("ours", "max"))]
    assert rows == [["ours", "model.ensemble_size=3", "2"], ["ours", "model.ensemble_size=5", "2"], ["max", "2", "6"]]
    assert ("Runs of one method that differ in a setting are rows of their own, labelled by it: "
            "model.ensemble_size=3; model.ensemble_size=5 (a row without one: the runs of its cell share one "
            "setting).") in out
    assert "7 [6-8] (2/2 full)" in out and "4 [4] (2/2 full)" in out  # not 5 [4-8] (4/4 full)
    records = list((tmp_path / "c" / "chain.csv").read_text().splitlines())
    assert records[0].startswith("setting,") and sum(line.startswith("model.ensemble_size=") for line in records) == 2
