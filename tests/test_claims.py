"""The claims registry, its statistics and verdicts, the export of runs, and a study that skips what is exported."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from forked_cli import run_module
from store_template import seed_store

from hx.analysis.claims import _claim, load_claims, statistic
from hx.analysis.claims_figure import figure
from hx.analysis.claims_page import page, table
from hx.analysis.export import ExportedRun, dedupe, export_run, load_exports, read_export
from hx.analysis.verdicts import CONTRADICTED, HOLDS, INCONCLUSIVE, NOT_MEASURED, check
from hx.study.estimate import time_left
from hx.study.runner import run_study
from hx.study.study_file import load_study

REPO = Path(__file__).resolve().parent.parent
STEPS = list(range(250, 10001, 250))
COMMIT = "abc1234" + "0" * 33  # one clean commit for every made-up run


def run(method: str, seed: int, curve, env: str = "antmaze", overrides=(), scale: str = "small",
        commit: str = COMMIT) -> ExportedRun:
    values = [float(curve(s)) for s in STEPS]
    return ExportedRun(
        job=f"{env}-{method}-s{seed}", overrides=[f"env={env}", f"method={method}", f"seed={seed}", *overrides],
        identity={"env": env, "method": method, "seed": str(seed), "scale": scale, "git_commit": commit},
        metrics={"coverage": list(zip(STEPS, values, strict=True))})


def claim(**kw):
    spec = dict(id="t", source="Supplement A.2", says="ours is faster", env="antmaze", metric="coverage",
                statistic="auc", best="ours", over=["disagreement"])
    spec.update(kw)
    return _claim(spec)


def study_file(tmp_path: Path, name: str, text: str) -> Path:
    """A study file ``studies/<name>.yaml`` in a repository under ``tmp_path``, its exports beside it."""
    (tmp_path / "repo" / "studies").mkdir(parents=True, exist_ok=True)
    path = tmp_path / "repo" / "studies" / f"{name}.yaml"
    path.write_text(text)
    return path


def test_the_statistics_of_a_known_curve():
    c = claim()
    ramp = run("ours", 0, lambda s: min(1.0, s / 5000))  # linear to 1 at step 5000, then flat
    assert statistic(c, ramp)[0] == pytest.approx(0.75, abs=1e-9)  # 1 - half the ramp's share
    assert statistic(claim(statistic="reach", level=0.9), ramp) == (4500.0, False)
    assert statistic(claim(statistic="reach", level=0.9), run("ours", 0, lambda s: 0.5)) == (10000.0, True)
    assert statistic(claim(statistic="final"), ramp) == (1.0, False)


def test_made_up_curves_get_the_verdict_they_should():
    fast = [run("ours", s, lambda x, s=s: min(1, x / (2000 + 100 * s))) for s in range(5)]
    slow = [run("disagreement", s, lambda x, s=s: min(1, x / (8000 + 100 * s))) for s in range(5)]
    assert check(claim(), fast + slow).verdict == HOLDS
    assert check(claim(best="disagreement", over=["ours"]), fast + slow).verdict == CONTRADICTED
    # reaching earlier is better: the sign flips for `reach`
    assert check(claim(statistic="reach"), fast + slow).verdict == HOLDS
    noisy = [run("disagreement", s, lambda x, s=s: min(1, x / [1500, 9000, 2500, 1800, 7000][s])) for s in range(5)]
    assert check(claim(), fast + noisy).verdict == INCONCLUSIVE
    assert check(claim(), fast[:3] + slow[:3]).verdict == INCONCLUSIVE  # 3 seeds a side are not enough
    assert check(claim(), fast + slow[:1]).verdict == INCONCLUSIVE
    assert check(claim(), fast).verdict == NOT_MEASURED
    other_scale = [run("disagreement", s, lambda x: 0.1, scale="paper") for s in range(5)]
    assert check(claim(), fast + other_scale).verdict == NOT_MEASURED  # another scale's runs do not count


def test_series_select_by_overrides_and_the_best_claim_needs_every_comparison():
    c = claim(
        series={
            "ours (warm-up)": {"method": "ours", "where": ["transfer.warmup=true"]},
            "ours": {"method": "ours", "where": ["transfer.warmup=false"]},
        },
        best="ours (warm-up)",
        over=["ours"],
        statistic="final",
    )
    warm = [run("ours", s, lambda x: 0.9, overrides=["transfer.warmup=true"]) for s in range(5)]
    cold = [run("ours", s, lambda x, s=s: 0.5 + 0.01 * s, overrides=["transfer.warmup=false"]) for s in range(5)]
    verdict = check(c, warm + cold)
    assert verdict.verdict == HOLDS and len(verdict.runs["ours"]) == 5
    three = claim(over=["disagreement", "max"])
    fast = [run("ours", s, lambda x: min(1, x / 2000)) for s in range(5)]
    slow = [run("disagreement", s, lambda x, s=s: min(1, x / (8000 + s))) for s in range(5)]
    faster = [run("max", s, lambda x, s=s: min(1, x / (1000 + s))) for s in range(5)]
    both = check(three, fast + slow + faster)
    # ours beats disagreement and max beats ours: the claim neither holds nor is contradicted by every comparison
    assert [p.verdict for p in both.comparisons] == [HOLDS, CONTRADICTED] and both.verdict == INCONCLUSIVE


def test_the_registry_loads_and_every_claim_names_its_source_and_a_known_statistic():
    claims = load_claims(REPO / "studies" / "claims.yaml")
    ids = {c.id for c in claims}
    for expected in (
        "a2-acrobot",
        "a2-antmaze",
        "a2-hand",
        "fig2a-halfcheetah",
        "fig2b-antmaze-rnd",
        "table2-warmup-ours",
        "table2-warmup-sac",
        "table2-ours-vs-sac",
        "chain",
    ):
        assert expected in ids
    assert all(c.source.startswith("Supplement") for c in claims)
    study = load_study(REPO / "studies" / "claims.yaml")
    envs_methods = {(o.split("=")[1]) for j in study.jobs for o in j.overrides if o.startswith("method=")}
    assert {"disagreement_diff", "rnd", "rnd_bonus", "psne", "sac"} <= envs_methods
    with pytest.raises(ValueError, match="statistic='median'"):
        claim(statistic="median")


def test_every_series_of_every_claim_is_made_by_some_job_of_the_studies():
    """A series selects runs by their exact overrides; one that no job of studies/*.yaml carries would
    leave its claim 'not measured' however long the study ran."""
    jobs = [j for path in sorted((REPO / "studies").glob("*.yaml")) for j in load_study(path).jobs]

    def as_run(job) -> ExportedRun:  # the identity hx-run records for the job's overrides
        given = dict(o.split("=", 1) for o in job.overrides if "=" in o)
        identity = {k: given.get(k) for k in ("env", "method", "seed")} | {"scale": given.get("scale", "paper")}
        return ExportedRun(job=job.name, overrides=list(job.overrides), identity=identity, metrics={})

    runs = [as_run(j) for j in jobs]
    orphans = []
    for c in load_claims(REPO / "studies" / "claims.yaml"):
        for series in c.series:
            if not any(r.identity["env"] == c.env and r.identity["scale"] == c.scale and series.matches(r)
                       for r in runs):
                orphans.append(f"{c.id}: {series.label} ({series.method}, where {list(series.where)})")
    assert not orphans, orphans


def test_the_report_table_page_and_figure(tmp_path):
    fast = [run("ours", s, lambda x: min(1, x / 2000)) for s in range(5)]
    slow = [run("disagreement", s, lambda x, s=s: min(1, x / (8000 + 100 * s))) for s in range(5)]
    verdict = check(claim(), fast + slow)
    text = table([verdict])
    assert "**holds**" in text and "ours 0.9" in text and "(n=5)" in text and "n 5/5, p 0.00397" in text
    fig = figure(verdict)
    assert [line.get_label() for line in fig.axes[0].get_lines()] == ["ours (n=5)", "disagreement (n=5)"]
    assert "commit abc1234" in fig.texts[0].get_text()
    assert "![t](claims/t.png)" in page([verdict], {"t": "claims/t.png"}, 0, "6 runs")
    spread = [run("ours", 0, lambda x: 1.0), run("ours", 1, lambda x: 0.6)]  # mean + std > 1 from the start
    bands = figure(check(claim(), spread)).axes[0].collections
    assert max(p.vertices[:, 1].max() for band in bands for p in band.get_paths()) <= 1.0  # coverage ends at 1


def test_a_run_exports_and_reads_back_and_duplicates_count_once(tmp_path):
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}")  # a copied empty store
    exp = client.create_experiment("hx")
    r = client.create_run(
        exp,
        tags={"method": "ours", "env": "antmaze", "seed": "1", "scale": "small", "git_commit": "f00"},
        run_name="ours-antmaze-s1",
    )
    for step, value in ((250, 0.2), (500, 0.5), (750, 1.0)):
        client.log_metric(r.info.run_id, "coverage", value, step=step)
        client.log_metric(r.info.run_id, "sac/explore/actor_loss", -value, step=step)
    client.set_terminated(r.info.run_id)
    path = tmp_path / "out" / "g" / "antmaze-ours-s1.json"
    export_run(client, r.info.run_id, path, job="g/antmaze-ours-s1", overrides=["env=antmaze", "method=ours"])
    back = read_export(path)
    assert back.curve("coverage") == ([250, 500, 750], [0.2, 0.5, 1.0])
    assert "sac/explore/actor_loss" not in back.metrics  # SB3's losses are not results
    assert (back.method, back.seed, back.identity["git_commit"]) == ("ours", 1, "f00")
    twice = [*load_exports(tmp_path / "out"), read_export(path)]
    kept, dropped = dedupe(twice)
    assert len(kept) == 1 and len(dropped) == 1


@pytest.mark.slow  # starts hx-run jobs through the study runner
def test_a_study_runs_only_what_is_not_exported(tmp_path):
    tiny = study_file(tmp_path, "tiny", "name: tiny\nexport: results/tiny\n"
                      "common: [scale=smoke, experiment.episodes=2]\n"
                      "groups:\n  - name: g\n    grid: {env: [chain], seed: [0, 1], method: [random]}\n")
    study = load_study(tiny)
    assert [j.name for j in study.jobs] == ["g/chain-random-s0", "g/chain-random-s1"]
    study.exported(study.jobs[1]).parent.mkdir(parents=True)
    study.exported(study.jobs[1]).write_text("{}")  # as if exported on another machine
    seed_store(tmp_path / "work" / "mlflow.db", cwd=tmp_path / "work" / "g" / "chain-random-s0")  # not the question
    assert run_study(study, tmp_path / "work", jobs=1) == 0
    done = read_export(study.exported(study.jobs[0]))
    assert done.method == "random" and done.curve("transitions_explored")[0] == [1, 2]
    assert not (tmp_path / "work" / "g" / "chain-random-s1").exists()  # the exported job never ran
    first = study.exported(study.jobs[0])
    first.unlink()  # a runner stopped between the job's end and its export
    log = (tmp_path / "work" / "g" / "chain-random-s0.log").read_text()
    assert run_study(study, tmp_path / "work", jobs=1) == 0
    assert read_export(first).run_id == done.run_id  # exported again from the finished run, not rerun
    assert (tmp_path / "work" / "g" / "chain-random-s0.log").read_text() == log
    # the command a user types, forked off the tests' server (tests/forked_cli.py): it has nothing to run
    out = run_module("hx.study", ["run", str(tiny), "--work", str(tmp_path / "work2")], REPO, timeout=120)
    assert out.returncode == 0 and "2 of 2 jobs exported" in out.stdout and "running 0" in out.stdout


def test_a_cluster_gets_one_sweep_per_group_and_its_runs_export_into_the_study(tmp_path):
    from mlflow.tracking import MlflowClient

    from hx.study.exporting import export_from_store
    from hx.study.study_file import group_commands

    commands = group_commands(REPO / "studies" / "claims.yaml", scale="paper", launcher="slurm")
    table2 = next(c for c in commands if "claims_table2" in c)
    assert table2.startswith("hx-run -m hydra/launcher=slurm ")
    assert "transfer.warmup=true,false" in table2 and "scale=paper" in table2 and "scale=small" not in table2
    root = tmp_path / "repo"
    (root / "studies").mkdir(parents=True)
    (root / "studies" / "s.yaml").write_text(
        "name: s\nexport: results/s\ncommon: [scale=paper]\n"
        "groups:\n  - name: g\n    grid: {env: [acrobot], seed: [0, 1], method: [max]}\n"
    )
    study = load_study(root / "studies" / "s.yaml")
    uri = f"sqlite:///{seed_store(tmp_path / 'cluster.db')}"  # a copied empty store: its making is not the question
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("hx")
    r = client.create_run(
        exp,
        tags={"method": "max", "env": "acrobot", "seed": "1", "scale": "paper",
              "overrides": "hydra/launcher=slurm env=acrobot seed=1 method=max scale=paper"},
    )
    client.log_metric(r.info.run_id, "coverage", 0.5, step=100)
    client.set_terminated(r.info.run_id)
    # seed 0 ran only with a setting more: another protocol's run, not this job's
    fair = client.create_run(exp, tags={"method": "max", "env": "acrobot", "seed": "0", "scale": "paper",
                                        "overrides": "env=acrobot seed=0 method=max scale=paper "
                                                     "policy/reward_norm=return_std tracking.uri=x"})
    client.log_metric(fair.info.run_id, "coverage", 0.9, step=100)
    client.set_terminated(fair.info.run_id)
    export_from_store(study, uri)
    assert [j.name for j in study.missing()] == ["g/acrobot-max-s0"]  # seed 1 came from the cluster's store
    assert read_export(study.exported(study.jobs[1])).final("coverage") == 0.5


def test_the_committed_claims_page_is_what_the_committed_exports_give():
    from hx.analysis.claims_report import report

    _, text, _ = report(REPO / "studies" / "claims.yaml", [REPO / "results"], page_path=Path("docs/claims.md"))
    text = text.replace(f"`{REPO / 'results'}`", "`results`")
    assert (REPO / "docs" / "claims.md").read_text() == text, (
        "docs/claims.md is stale: rebuild it with `hx-report claims --page docs/claims.md`"
    )


def test_no_note_quotes_an_interval_the_committed_page_does_not_show():
    """Every bootstrap interval a claim's note quotes (``[-0.252, -0.0898]``) is one the committed
    page's table prints (the notes are printed below the table, so only the table's rows count)."""
    import re

    import yaml

    spec = yaml.safe_load((REPO / "studies" / "claims.yaml").read_text())
    rows = "\n".join(line for line in (REPO / "docs" / "claims.md").read_text().splitlines() if line.startswith("| "))
    interval = re.compile(r"\[[-+][0-9.e-]+,\s+[-+][0-9.e-]+\]")  # a note's line may break inside one

    def intervals(notes: object) -> set[str]:
        return {" ".join(iv.split()) for iv in interval.findall(str(notes or ""))}

    quoted = {(c["id"], iv) for c in spec["claims"] for iv in intervals(c.get("notes"))}
    for c in spec["claims"]:
        for proto in (c.get("protocols") or {}).values():
            quoted |= {(c["id"], iv) for iv in intervals(proto.get("notes"))}
    assert quoted, "no note quotes an interval: the check would pass vacuously"
    missing = sorted((cid, iv) for cid, iv in quoted if iv not in rows)
    assert not missing, f"notes quote intervals the page's table does not show: {missing}"


def test_the_per_seed_table_gives_each_runs_final_value_and_when_it_got_there():
    from hx.analysis.runs_table import markdown

    runs = [
        run("ours", 0, lambda s: min(1.0, s / 5000)),
        run("ours", 1, lambda s: 0.5),
        run("max", 0, lambda s: min(1.0, s / 2000)),
    ]
    for r in runs:
        r.job = f"antmaze/{r.job}"
    text = markdown(runs, "coverage")
    assert "| antmaze | ours | 1 (1 at 5000) | 0.5 (0.5 at 250) | 0.75 +- 0.35 |" in text
    assert "| antmaze | max | 1 (1 at 2000) | not run | 1 |" in text
    assert "0.5 (0.9 never)" in markdown(runs, "coverage", reach=0.9)


def test_an_ablation_run_is_not_counted_as_the_method_it_ablates():
    fast = [run("ours", s, lambda x: min(1, x / 2000)) for s in range(3)]
    ablated = [run("ours", s, lambda x: 0.1, overrides=["policy.agent.normalize_states=false"]) for s in range(3)]
    slow = [
        run("disagreement", s, lambda x, s=s: min(1, x / (8000 + s)), overrides=["hydra.run.dir=/x"]) for s in range(3)
    ]
    verdict = check(claim(), fast + ablated + slow)
    assert len(verdict.runs["ours"]) == 3 and verdict.scores["ours"].min() > 0.5
    assert len(verdict.runs["disagreement"]) == 3  # where a run's files went does not make it another experiment


def test_an_ablation_gets_its_own_rows_beside_the_defaults_and_stays_out_of_the_verdict():
    from hx.analysis.claims_page import seed_table

    c = claim(ablations={"raw states": ["policy.agent.normalize_states=false"]})
    fast = [run("ours", s, lambda x: min(1, x / 2000)) for s in range(5)]
    slow = [run("disagreement", s, lambda x, s=s: min(1, x / (8000 + s))) for s in range(5)]
    raw = [run("ours", 0, lambda x: min(1, x / 8000), overrides=["policy.agent.normalize_states=false"])]
    verdict = check(c, fast + slow + raw)
    assert verdict.verdict == HOLDS and verdict.scores["ours"].size == 5  # the ablation run is not one of ours
    rows = {(r.setting, r.series): r.per_seed for r in verdict.per_seed}
    # every series under the defaults (the verdict's data), and only those with runs under an ablation
    assert list(rows) == [("defaults", "ours"), ("defaults", "disagreement"), ("raw states", "ours")]
    assert rows[("raw states", "ours")][0] == pytest.approx(statistic(c, raw[0])[0])
    assert rows[("defaults", "ours")][0] > rows[("raw states", "ours")][0]
    assert [rows[("defaults", "disagreement")][s] for s in range(5)] == pytest.approx(verdict.scores["disagreement"])
    text = seed_table(verdict)
    assert "| raw states (`policy.agent.normalize_states=false`) | ours |" in text and "| - |" in text
    assert "the ablations' rows are not part of it" in text
    assert [r.setting for r in check(claim(), fast + slow + raw).per_seed] == ["defaults", "defaults"]
    with pytest.raises(ValueError, match="ablations="):
        claim(ablations={"raw states": []})


def test_the_per_seed_table_marks_a_run_that_never_reached_the_level():
    from hx.analysis.claims_page import seed_table

    c = claim(statistic="reach", level=0.9)
    runs = [run("ours", 0, lambda x: min(1, x / 2000)), run("ours", 1, lambda x: min(1, x / 4000)),
            run("disagreement", 0, lambda x: 0.5), run("disagreement", 1, lambda x: min(1, x / 8000))]
    text = seed_table(check(c, runs))
    budget = int(runs[2].curve("coverage")[0][-1])
    assert f"| defaults | disagreement | {budget} (never) |" in text and "(never): the run did not get there" in text
    assert "| defaults | ours | 2000 | 3750 | 2875 |" in text  # 0.9 first logged at 1800 -> 2000, 3600 -> 3750


@pytest.mark.slow  # starts hx-run jobs through the study runner
def test_a_stopped_study_runner_stops_its_jobs_with_a_checkpoint_and_the_next_run_resumes_them(tmp_path):
    clone = tmp_path / "repo"  # the jobs run a clean commit's code: the runner refuses a checkout's edits
    subprocess.run(["git", "clone", "--quiet", "--shared", str(REPO), str(clone)], check=True)
    # one job of 3 chain episodes, checkpointed at every episode end: the stop comes after the first, the
    # job saves at the end of the second, and the resumed one runs the third (disagreement: the method is not
    # the question, and its episodes, about twice as fast as ours', still last long enough to be stopped in)
    episodes = 3
    tiny = study_file(
        tmp_path, "tiny",
        "name: tiny\nexport: results/tiny\n"
        f"common: [scale=smoke, experiment.episodes={episodes}, experiment.stop_when_complete=false, "
        "checkpoint.every=49]\n"
        "groups:\n  - name: g\n    grid: {env: [chain], seed: [0], method: [disagreement]}\n")
    command = [sys.executable, "-m", "hx.study", "run", str(tiny), "--work", str(tmp_path / "work"),
               "--code", "HEAD"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    group, job = tmp_path / "work" / "tiny" / "g", "chain-disagreement-s0"
    job_dir = group / job
    seed_store(tmp_path / "work" / "tiny" / "mlflow.db", cwd=job_dir)  # the store is not what this is about
    runner = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    deadline = time.time() + 300
    while not list((job_dir / "hx" / "checkpoints").glob("step-*.pt")):
        assert runner.poll() is None, runner.stdout.read()
        assert time.time() < deadline, "the job wrote no checkpoint within 300 s"
        time.sleep(0.1)
    job_pid = int((group / f"{job}.pid").read_text())
    runner.send_signal(signal.SIGTERM)
    out, _ = runner.communicate(timeout=300)
    assert runner.returncode == 128 + signal.SIGTERM, out
    assert f"g/{job} saved a checkpoint and stopped" in out
    assert "stopped by SIGTERM; 1 of 1 jobs not finished" in out and "run the same command again" in out
    with pytest.raises(ProcessLookupError):  # the job is not left running unwatched
        os.kill(job_pid, 0)
    study = load_study(tiny)
    assert not study.exported(study.jobs[0]).exists()
    stopped_run = (job_dir / "hx" / "mlflow_run_id").read_text().strip()

    # the same command again, forked off the tests' server (tests/forked_cli.py); its job is a fresh hx-run
    again = run_module("hx.study", command[3:], REPO, env, timeout=600)
    assert again.returncode == 0, again.stdout + again.stderr
    assert f"1/1 g/{job} finished" in again.stdout
    done = read_export(study.exported(study.jobs[0]))
    assert done.run_id == stopped_run  # resumed into the run it had stopped, not a new one
    assert done.curve("transitions_explored")[0] == list(range(1, episodes + 1))  # every episode logged once
    segments = [float(x) for x in (group / f"{job}.seconds").read_text().split()]
    assert len(segments) == 2 and done.run_s == pytest.approx(sum(segments))  # both processes, the stop not
    assert done.run_s > 0  # start-ups included, so it may exceed wall_s, which begins as the run opens


@pytest.mark.slow  # starts hx-run jobs through the study runner
def test_a_failed_job_is_reported_with_the_end_of_its_log(tmp_path, capsys):
    root = tmp_path / "repo"
    (root / "studies").mkdir(parents=True)
    (root / "studies" / "bad.yaml").write_text(
        "name: bad\nexport: results/bad\ncommon: [scale=smoke, experiment.episodes=-3]\n"
        "groups:\n  - name: g\n    grid: {env: [chain], seed: [0], method: [random]}\n")
    study = load_study(root / "studies" / "bad.yaml")
    assert run_study(study, tmp_path / "work", jobs=1) == 1
    out = capsys.readouterr().out
    assert "g/chain-random-s0 FAILED (exit 2)" in out and "which ends:" in out
    report = out.split("which ends:", 1)[1]
    assert "experiment.episodes" in report and "-3" in report  # the job's own message, not only a path
    assert not study.exported(study.jobs[0]).exists()


@pytest.mark.slow  # starts hx-run jobs through the study runner
def test_a_study_runs_its_jobs_with_the_code_of_the_commit_it_is_given(tmp_path):
    from mlflow.tracking import MlflowClient

    from hx.study.snapshot import code_snapshot

    clone = tmp_path / "clone"  # a repository whose checkout moves on after the study's commit
    subprocess.run(["git", "clone", "--quiet", "--shared", str(REPO), str(clone)], check=True)
    git = ["git", "-C", str(clone), "-c", "user.name=t", "-c", "user.email=t@t"]
    (clone / "NOTE").write_text("a commit only the clone has\n")  # so its hx is told from the checkout's
    subprocess.run([*git, "add", "NOTE"], check=True)
    subprocess.run([*git, "commit", "--quiet", "-m", "the study's commit"], check=True)
    pinned = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    (clone / "hx" / "__init__.py").write_text("raise ImportError('the checkout, not the pinned commit')\n")
    subprocess.run([*git, "commit", "--quiet", "-am", "a broken hx"], check=True)
    (clone / "studies" / "tiny.yaml").write_text(
        "name: tiny\nexport: results/tiny\ncommon: [scale=smoke, experiment.episodes=2]\n"
        "groups:\n  - name: g\n    grid: {env: [chain], seed: [0], method: [random]}\n")
    command = [sys.executable, "-m", "hx.study", "run", str(clone / "studies" / "tiny.yaml"),
               "--work", str(tmp_path / "work"), "--code", pinned[:10]]
    seed_store(tmp_path / "work" / "tiny" / "mlflow.db", cwd=tmp_path / "work" / "tiny" / "g" / "chain-random-s0")
    out = run_module("hx.study", command[3:], REPO, timeout=300)  # forked (tests/forked_cli.py); its job is fresh
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"commit {pinned[:12]}" in out.stdout
    done = read_export(clone / "results" / "tiny" / "g" / "chain-random-s0.json")  # exported into the checkout
    assert done.identity["git_commit"] == pinned  # the job's hx was the worktree's, which has no edits
    tags = MlflowClient(f"sqlite:///{tmp_path / 'work' / 'tiny' / 'mlflow.db'}").get_run(done.run_id).data.tags
    assert tags["git_commit"] == pinned
    assert code_snapshot(clone, pinned, tmp_path / "work" / "code") == tmp_path / "work" / "code" / pinned[:12]
    with pytest.raises(ValueError, match="--code 'nope'"):
        code_snapshot(clone, "nope", tmp_path / "work" / "code")


def test_status_says_where_each_job_that_is_not_exported_stands(tmp_path):
    from hx.study.state import job_state
    from hx.study.study_file import JobSpec

    work = tmp_path / "work"
    jobs = {name: JobSpec(f"g/{name}", ()) for name in ("missing", "running", "busy", "stopped", "started", "broken")}
    (work / "g" / "running").mkdir(parents=True)
    (work / "g" / "running.pid").write_text(str(os.getpid()))  # a live process holds it
    (work / "g" / "busy.pid").write_text(str(os.getpid()))
    (work / "g" / "busy.log").write_text(  # tqdm's bars, each redrawn after a carriage return
        "[hx] started\nexplore: 100%|##########| 10000/10000 [12:23<00:00, 13.46step/s]\n"
        "transfer:  19%|#9        | 19350/100000 [01:19<26:29, 50.74step/s, eval_return=-1977.1]\r"
        "transfer:  20%|#9        | 19500/100000 [01:22<30:04, 44.61step/s, eval_return=-1977.1]\r")
    (work / "g" / "stopped" / "hx" / "checkpoints").mkdir(parents=True)
    for step in (2000, 4000):
        (work / "g" / "stopped" / "hx" / "checkpoints" / f"step-{step}.pt").write_bytes(b"")
    (work / "g" / "stopped" / "hx" / "checkpoints" / "failed-step-4100.pt").write_bytes(b"")  # never resumed
    (work / "g" / "started" / "hx").mkdir(parents=True)
    (work / "g" / "started" / "hx" / "mlflow_run_id").write_text("abc")
    (work / "g" / "broken.log").write_text(
        "Traceback (most recent call last):\nModuleNotFoundError: No module named 'hx'\n")
    os.utime(work / "g" / "broken.log", (1_700_000_000, 1_700_000_000))  # an old failure says when it was
    when = time.strftime("%Y-%m-%d %H:%M", time.localtime(1_700_000_000))
    (work / "g" / "missing").mkdir()  # an empty directory is no start
    assert {name: job_state(job, work) for name, job in jobs.items()} == {
        "missing": "missing", "running": "running", "busy": "running (transfer 19500/100000 steps)",
        "stopped": "stopped at step 4000", "started": "started",
        "broken": f"failed to start ({when}: ModuleNotFoundError: No module named 'hx'); "
                  "the next run starts it again"}


def test_status_estimates_the_time_left_from_exported_jobs_alike_and_names_what_it_cannot(tmp_path):
    spec = ("name: t\nexport: results/t\ngroups:\n"
            "  - name: a\n    grid: {env: [chain], seed: [0, 1, 2], method: [ours, random]}\n"
            "  - name: b\n    grid: {env: [chain], seed: [0, 1]}\n    minutes: 30\n"
            "  - name: c\n    grid: {env: [chain], seed: [0]}\n")
    study = load_study(study_file(tmp_path, "t", spec))
    walls = {"a/chain-ours-s0": 3000, "a/chain-ours-s1": 1000, "a/chain-random-s0": 20}
    for job in study.jobs:
        if job.name in walls:
            study.exported(job).parent.mkdir(parents=True, exist_ok=True)
            study.exported(job).write_text(json.dumps({"format": 1, "job": job.name, "overrides": [], "identity": {},
                                                       "metrics": {}, "wall_s": walls[job.name]}))
    said = time_left(study, jobs=2)
    exported = study.exported(study.jobs[0])  # a run counted by a runner costs what its processes ran
    exported.write_text(json.dumps({"format": 1, "job": study.jobs[0].name, "overrides": [], "identity": {},
                                    "metrics": {}, "wall_s": 9000, "run_s": 3000}))
    assert time_left(study, jobs=2) == said
    # ours s2 costs ours' median (the upper of two: 3000 s), random s1, s2 random's (20 s each), b's two
    # jobs its 30 minutes each, c nothing: (3000 + 40 + 3600) / 2 = 3320 s = 0.9 h
    assert said.startswith("about 0.9 h of running left, 2 at a time")
    assert "b (30 min a job) the study file's guess" in said
    assert "not counted: 1 jobs of c (none exported, no minutes given)" in said
    work = tmp_path / "work"  # b's first job is running, three quarters of its steps done
    (work / "b").mkdir(parents=True)
    (work / "b" / "chain-s0.pid").write_text(str(os.getpid()))
    (work / "b" / "chain-s0.log").write_text("explore:  75%|#######5  | 7500/10000 [22:30<07:30, 5.56step/s]\r")
    assert time_left(study, jobs=2, work=work).startswith("about 0.7 h")  # (3000 + 40 + 450 + 1800) / 2 s
    with pytest.raises(ValueError, match=r"group 'b': minutes='soon' is not allowed: expected a positive number"):
        load_study(study_file(tmp_path, "bad", spec.replace("minutes: 30", "minutes: soon")))


def test_seeds_first_runs_every_groups_first_seeds_before_any_later_one(tmp_path):
    from hx.study.runner import pending

    study = load_study(study_file(tmp_path, "t", "name: t\nexport: results/t\ngroups:\n"
                                  "  - name: a\n    grid: {env: [chain], seed: [0, 1], method: [ours, max]}\n"
                                  "  - name: b\n    grid: {env: [chain], seed: [0, 1]}\n"))
    work = tmp_path / "work"
    assert [j.name for j in pending(study, work, None)] == [
        "a/chain-ours-s0", "a/chain-max-s0", "a/chain-ours-s1", "a/chain-max-s1", "b/chain-s0", "b/chain-s1"]
    assert [j.name for j in pending(study, work, None, seeds_first=True)] == [
        "a/chain-ours-s0", "a/chain-max-s0", "b/chain-s0", "a/chain-ours-s1", "a/chain-max-s1", "b/chain-s1"]


def test_a_jobs_cost_counts_every_process_of_it_and_only_where_each_was_counted(tmp_path):
    from types import SimpleNamespace

    from hx.study.ledger import open_ledger, run_seconds
    from hx.study.runner import ended
    from hx.study.study_file import JobSpec, Study

    work = tmp_path / "work"
    job = JobSpec("g/j", ("env=chain",))
    study = Study("t", tmp_path / "results", [job])
    (work / "g" / "j").mkdir(parents=True)
    (work / "g" / "j.seconds").write_text("120.0\n")  # an earlier attempt that left no checkpoint
    open_ledger(job, work)
    assert run_seconds(job, work) is None  # a start from scratch: nothing counted yet, the attempt dropped
    stopped = SimpleNamespace(returncode=128 + signal.SIGTERM)
    assert ended(study, job, stopped, time.time() - 90, work, "1/1", stopping=True) == "stopped"
    open_ledger(job, work)  # no checkpoint was written: it starts over again
    assert ended(study, job, stopped, time.time() - 60, work, "1/1", stopping=True) == "stopped"
    assert run_seconds(job, work) == pytest.approx(60, abs=1)
    (work / "g" / "j" / "hx" / "checkpoints").mkdir(parents=True)
    (work / "g" / "j" / "hx" / "checkpoints" / "step-1000.pt").write_bytes(b"")
    open_ledger(job, work)  # it resumes: the ledger goes on
    assert ended(study, job, stopped, time.time() - 30, work, "1/1", stopping=True) == "stopped"
    assert run_seconds(job, work) == pytest.approx(90, abs=1)
    (work / "g" / "j.seconds").unlink()  # a checkpoint of a process that no runner timed
    open_ledger(job, work)
    assert run_seconds(job, work) is None and "unknown" in (work / "g" / "j.seconds").read_text()


def test_the_page_writes_returns_and_steps_whole_and_areas_to_three_digits():
    from hx.analysis.claims_page import _number

    assert [_number(v) for v in (1986.7, 6333.33, 0.82514, 5.6, 7.0, 1.5e8)] == \
        ["1987", "6333", "0.825", "5.6", "7", "1.5e+08"]
    assert [_number(v, sign=True) for v in (-917.4, 0.0309, 1.6)] == ["-917", "+0.0309", "+1.6"]
