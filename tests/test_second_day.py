"""Issue 25, "a researcher's second day": each item run as a user would, as a subprocess, checking the
exit code, the lines printed, and what is left in the store and on disk."""
from __future__ import annotations

import os
import signal
import subprocess

import pytest
from forked_cli import run_cli, run_module

from hx.analysis.report import parser


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def _refused(proc, lines: int = 2) -> str:
    """A refusal: exit 2, ``lines`` lines on stderr (hx-run's header and the message), no traceback."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(_lines(proc.stderr)) == lines, proc.stderr
    return proc.stderr


def _report(*args: str, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "MLFLOW_TRACKING_URI": ""}
    return run_module("hx.analysis.report", list(args), cwd, env, timeout=120)


# ---- 1. small things -----------------------------------------------------------------------
def test_hx_report_help_and_every_subcommands_help_exit_0(tmp_path):
    top = _report("--help", cwd=tmp_path)
    assert top.returncode == 0, top.stderr
    (sub,) = [a for a in parser()._actions if a.choices and a.dest == "command"]
    assert {"table1", "table2", "chain", "curves", "explore"} <= set(sub.choices)
    for name in sub.choices:
        proc = _report(name, "--help", cwd=tmp_path)
        assert proc.returncode == 0, (name, proc.stderr)
        assert proc.stdout.startswith(f"usage: hx-report {name}") and not proc.stderr
        if name == "explore":
            assert "95% CI" in proc.stdout and "%%" not in proc.stdout  # argparse escapes its % signs


def test_a_sweep_preset_without_m_is_refused_with_the_command_that_runs_it(hx_run, tmp_path):
    err = _refused(hx_run("paper=chain", "scale=smoke", check=False))
    assert "run the sweep with: hx-run -m " in err and err.rstrip().endswith("paper=chain scale=smoke")
    assert not (tmp_path / "mlflow.db").exists()


def test_video_on_the_chain_suggests_acrobot(hx_run, tmp_path):
    err = _refused(hx_run("experiment.video=true", "scale=smoke", check=False))
    assert "env=chain cannot render images" in err and "acrobot (the base install renders it)" in err
    assert not (tmp_path / "mlflow.db").exists()


def test_the_transfer_refusal_does_not_call_transfer_a_default(hx_run):
    err = _refused(hx_run("env=acrobot", "experiment=transfer", "method=random", "scale=smoke", check=False))
    assert "experiment=transfer needs an exploration policy with weights to transfer" in err
    assert "the default of" not in err


@pytest.fixture(scope="module")
def chain_store(tmp_path_factory):
    """One finished chain run at scale=smoke, uninterrupted: (tmp dir, its metrics)."""
    from resume_support import CASES, _only_run, _run

    tmp = tmp_path_factory.mktemp("chain-store")
    _run(tmp, "run", CASES["chain"])
    return tmp, _only_run(tmp)


def test_report_explore_on_the_chain_says_where_the_chain_table_is(chain_store):
    tmp, _ = chain_store
    proc = _report("explore", "--env", "chain", "--uri", f"sqlite:///{tmp / 'mlflow.db'}", cwd=tmp)
    assert proc.returncode == 1
    (line,) = _lines(proc.stderr)
    assert line == ("hx-report: no finished exploration run of a continuous env among the explore runs of "
                    "env=chain in experiment 'hx' (1 runs); the chain's table is `hx-report chain`")


# ---- 2. interrupts -------------------------------------------------------------------------
def test_ctrl_c_saves_says_how_to_resume_in_one_line_and_the_same_command_finishes_the_run(tmp_path, chain_store):
    from resume_support import CASES, _histories, _only_run, _run, stop_with

    overrides = CASES["chain"]
    proc, stderr, first = stop_with(tmp_path, signal.SIGINT, overrides)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr
    said = [line[line.index("[hx]"):] for line in stderr.splitlines() if "[hx]" in line]  # after a progress bar
    assert len(said) == 2, said  # the signal seen, then the stop with its resume command
    assert said[0].startswith("[hx] SIGINT: saving a checkpoint")
    assert said[1].startswith("[hx] stopped by SIGINT at env step ") and "Resume with: hx-run " in said[1]
    assert f"hydra.run.dir={tmp_path / 'stopped'}" in said[1]
    saved = {p.name for p in (tmp_path / "stopped" / "hx" / "checkpoints").glob("step-*.pt")}
    assert saved - first, "SIGINT saved no new checkpoint"
    (stopped,) = _histories(f"sqlite:///{tmp_path / 'mlflow.db'}").values()
    assert stopped["run"].info.status == "KILLED" and "hx.preempted" in stopped["run"].data.tags
    (tmp_path / "stopped" / "hx" / "error.txt").write_text("an earlier attempt's traceback\n")

    again = _run(tmp_path, "stopped", overrides)
    assert "[hx] resuming MLflow run" in again.stdout
    resumed = _only_run(tmp_path)  # one run in the store; _histories checks no step was logged twice
    assert resumed["run"].info.run_id == stopped["run"].info.run_id
    assert resumed["run"].info.status == "FINISHED"
    assert resumed["metrics"] == chain_store[1]["metrics"]  # every step of every metric, the final one too
    left = sorted(p.relative_to(tmp_path / "stopped" / "hx").as_posix()
                  for p in (tmp_path / "stopped" / "hx").rglob("*") if p.is_file())
    assert "error.txt" not in left and not [p for p in left if p.startswith("checkpoints/")], left


# ---- 3. nothing opens a run before every check has passed ------------------------------------
# method=icm on the chain, refused after composition, is asked once, as a user types it: section 5.
ICM_ON_THE_CHAIN = ("method=icm cannot run on env=chain (it uses reward=icm): reward='icm' is not allowed: "
                    "reward=icm needs the observed next observation")


@pytest.mark.parametrize("overrides, expected", [
    (("env=acrobot", "method=max", "reward=jsd"), "reward='jsd' is not allowed: reward=jsd reads each member's "
                                                  "outputs as logits over the finite next states, but env=acrobot"),
    (("tracking.uri=htp://127.0.0.1:5999",), "tracking.uri='htp://127.0.0.1:5999' is not allowed: htp:// is not a "
                                             "store MLflow opens; did you mean http://...?"),
])
def test_an_option_pairing_or_uri_that_cannot_work_is_refused_before_any_run(hx_run, tmp_path, overrides, expected):
    err = _refused(hx_run(*overrides, "scale=smoke", check=False))
    assert expected in err.splitlines()[1]
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run" / "hx").exists()


def test_device_cuda_without_cuda_is_refused_naming_device(hx_run, tmp_path, monkeypatch):
    monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "")  # no GPU for hx-run, on any machine
    err = _refused(hx_run("device=cuda", "scale=smoke", check=False))
    assert err.splitlines()[1].startswith("device='cuda' is not allowed: this torch")
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run" / "hx").exists()


def test_a_server_that_does_not_answer_is_refused_after_the_default_5_s(hx_run, tmp_path):
    """How it waits is tests/test_config.py's (a clock that moves only when it sleeps); here, that
    hx-run waits the default tracking.startup_wait_s, says so, and starts nothing."""
    import socket

    with socket.socket() as probe:  # a loopback port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    err = _refused(hx_run(f"tracking.uri=http://127.0.0.1:{port}", "scale=smoke", check=False), lines=3)
    assert "waiting up to 5 s (tracking.startup_wait_s)" in err.splitlines()[0]
    assert "no MLflow server answers there" in err.splitlines()[2] and "after 5 s" in err.splitlines()[2]
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run" / "hx").exists()


# ---- 4. reruns are idempotent ----------------------------------------------------------------
def _said(text: str) -> list[str]:
    return [line[line.index("[hx]"):] for line in text.splitlines() if "[hx]" in line]


def test_a_finished_runs_command_again_reports_it_and_runs_nothing_and_rerun_true_starts_anew(chain_store):
    from resume_support import CASES, _histories, _run

    tmp, first = chain_store
    uri = f"sqlite:///{tmp / 'mlflow.db'}"
    assert first["run"].info.run_name == "disagreement-chain-s0-explore"
    again = _run(tmp, "run", CASES["chain"])
    said = _said(again.stdout + again.stderr)
    assert len(said) == 2, said
    assert said[0].startswith(f"[hx] MLflow run 'disagreement-chain-s0-explore' ({first['run'].info.run_id}) in "
                              f"{tmp / 'run'} already FINISHED: final_states_visited=")
    assert "nothing was run (rerun=true starts a new run there)" in said[0] and said[1].startswith("[hx] open it: ")
    assert "explore:" not in again.stderr  # no progress bar: nothing ran
    assert list(_histories(uri)) == [first["run"].info.run_id]
    assert not list((tmp / "run" / "hx").glob("checkpoints/*.pt"))

    anew = _run(tmp, "run", [*CASES["chain"], "rerun=true"])
    assert "already FINISHED" not in anew.stdout
    runs = _histories(uri)
    assert len(runs) == 2 and all(r["run"].info.status == "FINISHED" for r in runs.values())


def test_a_finished_sweep_rerun_with_its_sweep_dir_launches_no_job_and_adds_no_run(hx_run, tmp_path):
    from resume_support import _histories

    sweep = ("method=random", "seed=0,1", "scale=smoke")
    hx_run(*sweep, multirun=True)
    before = _histories(hx_run.uri)
    assert len(before) == 3  # the parent and two jobs
    again = hx_run(*sweep, multirun=True)
    said = _said(again.stdout + again.stderr)
    assert len(said) == 3, said  # its summary (the table hx-report prints for it), then that nothing ran
    assert said[0].startswith("[hx] the sweep's summary above is `hx-report chain --parent ")
    assert "The chain: episodes to full coverage" in again.stdout
    assert said[1].startswith("[hx] this sweep finished already: parent run ") and "2 of 2 runs FINISHED" in said[1]
    assert "nothing was run" in said[1] and said[2].startswith("[hx] runs table: ")
    after = _histories(hx_run.uri)
    assert {k: v["run"].info.status for k, v in after.items()} == {k: v["run"].info.status for k, v in before.items()}
    assert sorted(p.name for p in (tmp_path / "multirun").iterdir() if p.is_dir()) == ["0", "1", "report"]


def test_a_transfer_from_another_methods_exploration_is_refused(hx_run, tmp_path):
    from mlflow.tracking import MlflowClient
    from store_template import seed_store

    seed_store(tmp_path / "mlflow.db", cwd=tmp_path)  # a copied empty store: its making is not the question
    client = MlflowClient(hx_run.uri)
    experiment = client.create_experiment("hx", artifact_location=str(tmp_path / "mlartifacts"))
    tags = {"env": "acrobot", "method": "max", "model": "max_ensemble", "reward": "max_continuous"}
    source = client.create_run(experiment, tags=tags, run_name="max-acrobot-s0-explore").info.run_id
    client.set_terminated(source, "FINISHED")
    err = _refused(hx_run("env=acrobot", "experiment=transfer", "method=ours", "scale=smoke",
                          f"experiment.explore_run_id={source}", check=False))
    assert f"experiment.explore_run_id='{source}' is not allowed" in err
    assert "that run explored with method=max, model=max_ensemble, reward=max_continuous" in err
    assert "add method=max" in err
    assert [r.info.run_id for r in client.search_runs([experiment])] == [source]  # no run opened


# ---- 5. misspelled options, and refusals and dry runs leave no directory ---------------------
def _hx_here(tmp_path, *args: str) -> subprocess.CompletedProcess:
    """hx-run as a user types it, in an empty directory: Hydra's default outputs/ and multirun/."""
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}
    return run_cli(list(args), cwd=tmp_path, env=env, timeout=300)


@pytest.mark.parametrize("typed, expected", [
    ("method=ours_", "method=ours_ is not allowed: method has no option 'ours_'; did you mean method=ours?"),
    ("env=chian", "env=chian is not allowed: env has no option 'chian'; did you mean env=chain?"),
    ("scale=tiny", "scale=tiny is not allowed: scale has no option 'tiny'; `hx-run --help` lists the options "
                   "(scale: paper, small, smoke)"),
])
def test_a_misspelled_group_option_gets_a_did_you_mean_and_exit_2(tmp_path, typed, expected):
    err = _refused(_hx_here(tmp_path, typed, "scale=smoke" if not typed.startswith("scale") else "seed=0"))
    assert err.splitlines()[1].startswith(expected)
    assert list(tmp_path.iterdir()) == []


def test_a_misspelled_option_of_a_sweep_is_caught_in_any_of_its_values(tmp_path):
    err = _refused(_hx_here(tmp_path, "-m", "method=ours,maxx", "scale=smoke"))
    assert "did you mean method=max?" in err
    assert list(tmp_path.iterdir()) == []


def test_a_refusal_after_composition_leaves_no_outputs_directory(tmp_path):
    err = _refused(_hx_here(tmp_path, "env=chain", "method=icm", "scale=smoke"))
    assert ICM_ON_THE_CHAIN in err.splitlines()[1]
    assert list(tmp_path.iterdir()) == []  # no outputs/, and no mlflow.db (the default store is ./mlflow.db)


def test_a_dry_run_creates_no_directory(tmp_path):
    single = _hx_here(tmp_path, "dry_run=true", "scale=smoke")
    assert single.returncode == 0, single.stderr
    assert len(_said(single.stdout)) == 1 and list(tmp_path.iterdir()) == []
    sweep = _hx_here(tmp_path, "-m", "dry_run=true", "scale=smoke", "method=ours,max", "seed=0,1")
    assert sweep.returncode == 0, sweep.stderr
    said = _said(sweep.stdout)
    assert len(said) == 5 and said[-1] == "[hx] dry run: 4 jobs, 392 env steps in all; nothing was run or logged"
    assert list(tmp_path.iterdir()) == []


# ---- 6. hx-watch ---------------------------------------------------------------------------
def _watch(*args: str, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "OMP_NUM_THREADS": "1", "SDL_AUDIODRIVER": "dummy"}
    return run_module("hx.cli.watch", list(args), cwd, env, timeout=300)


def test_hx_watch_rolls_out_an_acrobot_exploration_policy_and_records_it(tmp_path):
    from resume_support import _histories, _run

    pytest.importorskip("moviepy")
    _run(tmp_path, "run", ["env=acrobot", "method=max", "scale=smoke", "env.max_episode_steps=60"])
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    (run_id,) = _histories(uri)
    proc = _watch(run_id, "--uri", uri, "--episodes", "2", "--video", str(tmp_path / "watch.mp4"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    said = _said(proc.stdout)
    assert len(said) == 3, said
    for episode, line in enumerate(said[:2]):
        assert line.startswith(f"[hx] episode {episode}: return ") and " in 60 steps; " in line
        assert "angle_bins_visited " in line  # the env's own exploration count
    assert said[2] == f"[hx] video of 2 episodes saved to {tmp_path / 'watch.mp4'}"
    assert (tmp_path / "watch.mp4").stat().st_size > 1000
    assert list(_histories(uri)) == [run_id]  # watching logs nothing


def test_hx_watch_says_in_one_line_when_a_run_has_no_policy(chain_store):
    tmp, first = chain_store
    proc = _watch(first["run"].info.run_id, "--uri", f"sqlite:///{tmp / 'mlflow.db'}", cwd=tmp)
    assert proc.returncode == 1
    (line,) = _lines(proc.stderr)
    assert line.startswith(f"hx-watch: run {first['run'].info.run_id} logged no policy (task_policy.zip or policy.zip)")
