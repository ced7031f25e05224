"""A user's own option is a first-class one: a reward written outside hx (a module on PYTHONPATH, a
config directory with ``reward/maxmin.yaml``) runs, is recorded with the search path that found it
(the ``overrides`` tag, ``overrides.yaml``, the printed resume command), is named by what differs from
its method's preset, is listed by ``hx-run --help``, needs no flags per command once its directory is
in ``HX_CONFIG_PATH``, and a module not on PYTHONPATH is one clear refusal (exit 2), not a traceback.
Each test runs the real command, as a user would. The runs launch it from the directory that holds the
module (on the import path as for any ``python -m``), so that they can fork off tests/forked_cli.py's
server, which serves only the PYTHONPATH it started with; the module that fails inside is found on
PYTHONPATH, by a fresh interpreter."""
from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from forked_cli import run_cli, start_cli
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf
from store_template import seed_store

from hx.core import searchpath

MODULE = '''
"""A user's reward, outside hx."""
from hx.rewards.base import IntrinsicReward


class MaxMin(IntrinsicReward):
    """The largest minus the smallest member prediction, summed over state dims."""

    min_members = 2

    def __call__(self, pred, next_obs=None):
        self.check(pred, next_obs)
        values = pred.next_obs  # (E, B, d)
        return (values.max(dim=0).values - values.min(dim=0).values).sum(dim=-1)  # (B,)
'''
CONFIG = """\
# A user's reward: the largest minus the smallest member prediction.
_target_: hx_maxmin.MaxMin
name: maxmin
"""
RUN = ["env=acrobot", "method=disagreement", "reward=maxmin", "scale=smoke"]
NAME = "disagreement+reward=maxmin-acrobot-s0-explore"


@pytest.fixture
def user(tmp_path):
    """A user's directory: ``conf/reward/maxmin.yaml`` and ``code/hx_maxmin.py``; an empty store beside."""
    (tmp_path / "conf" / "reward").mkdir(parents=True)
    (tmp_path / "conf" / "reward" / "maxmin.yaml").write_text(CONFIG)
    (tmp_path / "code").mkdir()
    (tmp_path / "code" / "hx_maxmin.py").write_text(MODULE)
    return tmp_path


def _env(user: Path, pythonpath: bool = True, config_path: bool = False) -> dict:
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}
    env.pop("PYTHONPATH", None)
    env.pop(searchpath.VARIABLE, None)
    if pythonpath:
        env["PYTHONPATH"] = str(user / "code")
    if config_path:
        env[searchpath.VARIABLE] = str(user / "conf")
    return env


def _hx_run(words: list[str]) -> list[str]:
    """The arguments of ``words`` as typed (``hx-run ...``), for run_cli."""
    assert words[0] == "hx-run"
    return words[1:]


def _base(user: Path) -> list[str]:
    return [f"hydra.run.dir={user / 'run'}", f"tracking.uri=sqlite:///{user / 'mlflow.db'}"]


def _runs(user: Path) -> list:
    client = MlflowClient(f"sqlite:///{user / 'mlflow.db'}")
    return client.search_runs([e.experiment_id for e in client.search_experiments()])


def _printed_resume(text: str) -> list[str]:
    line = next(line for line in text.splitlines() if "resume with: hx-run " in line)
    return shlex.split(line.split("resume with: ", 1)[1])


def _wait_for_checkpoint(proc, directory: Path) -> None:
    """Until a checkpoint is in ``directory``; ``proc`` (a started hx-run) must not end before."""
    deadline = time.time() + 300
    while not list(directory.glob("step-*.pt")):
        assert proc.poll() is None, f"hx-run ended ({proc.returncode}) before its first checkpoint"
        assert time.time() < deadline, "no checkpoint within 300 s"
        time.sleep(0.05)


def test_a_stopped_user_reward_run_resumes_from_its_printed_command(user):
    seed_store(user / "mlflow.db", cwd=user)
    searched = f"hydra.searchpath=[file://{user / 'conf'}]"
    # stopped at its first checkpoint (step 50); the 250 steps after it leave the signal time to arrive
    extra = ["env.max_episode_steps=40", "experiment.steps=300", "checkpoint.every=50"]
    proc = start_cli([searched, *_base(user), *RUN, *extra], cwd=user / "code", env=_env(user, pythonpath=False))
    _wait_for_checkpoint(proc, user / "run" / "hx" / "checkpoints")
    proc.send_signal(signal.SIGTERM)  # stopped as a scheduler stops it: checkpoint, run KILLED
    assert proc.wait(timeout=300) == 128 + signal.SIGTERM
    text = "".join(proc.communicate())
    stopped = _runs(user)
    assert len(stopped) == 1 and stopped[0].info.status == "KILLED", text[-3000:]
    assert stopped[0].info.run_name == NAME
    assert stopped[0].data.tags["overrides"].split() == [searched, _base(user)[1], *RUN, *extra]
    recorded = OmegaConf.to_container(OmegaConf.load(user / "run" / "hx" / "overrides.yaml"))
    assert isinstance(recorded, list) and recorded[0] == searched

    command = _printed_resume(text)
    assert command[1] == searched and f"hydra.run.dir={user / 'run'}" in command
    again = run_cli(_hx_run(command), cwd=user / "code", env=_env(user, pythonpath=False))
    said = again.stdout + again.stderr
    assert again.returncode == 0, said[-3000:]
    assert f"[hx] resuming MLflow run {stopped[0].info.run_id} from env step" in said
    runs = _runs(user)
    assert [r.info.run_id for r in runs] == [stopped[0].info.run_id]  # the same run, continued
    run = runs[0]
    assert run.info.status == "FINISHED" and run.info.run_name == f"{NAME}-resumed"
    assert run.data.tags["reward"] == "maxmin" and run.data.params["reward._target_"] == "hx_maxmin.MaxMin"
    client = MlflowClient(f"sqlite:///{user / 'mlflow.db'}")
    assert len(run.data.metrics) >= 3
    for key in run.data.metrics:  # no step logged twice across the resume
        steps = [m.step for m in client.get_metric_history(run.info.run_id, key)]
        assert len(steps) == len(set(steps)), (key, steps)


def test_hx_config_path_needs_no_flag_and_the_record_reruns_without_it(user):
    seed_store(user / "mlflow.db", cwd=user)
    proc = run_cli([*_base(user), *RUN], cwd=user / "code", env=_env(user, pythonpath=False, config_path=True))
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    (run,) = _runs(user)
    assert run.info.status == "FINISHED" and run.info.run_name == NAME
    searched = f"hydra.searchpath=[file://{user / 'conf'}]"
    assert run.data.tags["overrides"].split()[0] == searched  # the variable's directory, recorded
    command = _printed_resume(proc.stdout + proc.stderr)
    assert command[1] == searched
    # The printed command, without HX_CONFIG_PATH: the same command, so the finished run is reported.
    again = run_cli(_hx_run(command), cwd=user / "code", env=_env(user, pythonpath=False))
    said = again.stdout + again.stderr
    assert again.returncode == 0, said[-3000:]
    assert f"[hx] MLflow run '{NAME}' ({run.info.run_id}) in {user / 'run'} already FINISHED" in said
    assert len(_runs(user)) == 1


def test_help_lists_the_users_options_with_their_directory(user):
    mark = f"[from {user / 'conf'}]"
    given = [f"hydra.searchpath=[file://{user / 'conf'}]"]
    # the help imports no option's module: no PYTHONPATH, so that each forks off the server
    for env, extra in ((_env(user, pythonpath=False, config_path=True), []), (_env(user, pythonpath=False), given)):
        proc = run_cli(["--help", *extra], cwd=user, env=env, timeout=120)
        assert proc.returncode == 0, proc.stderr
        lines = proc.stdout.splitlines()
        group = next(line for line in lines if line.startswith("reward: "))
        assert "maxmin" in group.split(": ", 1)[1].split(", ")
        entry = next(line for line in lines if line.strip().startswith("maxmin "))
        assert "A user's reward: the largest minus the smallest member prediction" in entry and entry.endswith(mark)
        assert f"(with your config directories: {user / 'conf'})" in lines
    plain = run_cli(["--help"], cwd=user, env=_env(user, pythonpath=False), timeout=120)
    assert "maxmin" not in plain.stdout and "[from " not in plain.stdout


def test_a_module_not_on_pythonpath_is_one_clear_refusal(user):
    proc = run_cli([*_base(user), *RUN], cwd=user, env=_env(user, pythonpath=False, config_path=True), timeout=300)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) <= 3, proc.stderr
    assert ("reward._target_='hx_maxmin.MaxMin' is not allowed: its module 'hx_maxmin' cannot be imported: no "
            "module 'hx_maxmin' is found on the import path; put the directory that holds hx_maxmin.py") in proc.stderr
    assert "PYTHONPATH=(unset)" in proc.stderr
    assert not (user / "mlflow.db").exists() and not (user / "run").exists()  # no store, no outputs


def test_a_module_that_fails_inside_says_why(user):
    (user / "code" / "hx_maxmin.py").write_text("import hx_not_installed_anywhere\n")
    proc = subprocess.run([sys.executable, "-m", "hx.cli", *_base(user), *RUN], cwd=user,
                          env=_env(user, config_path=True), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert "Traceback" not in proc.stderr
    assert ("reward._target_='hx_maxmin.MaxMin' is not allowed: its module 'hx_maxmin' failed to import: "
            "ModuleNotFoundError: No module named 'hx_not_installed_anywhere'") in proc.stderr


def test_a_config_path_that_is_no_directory_is_refused(user):
    env = {**_env(user, pythonpath=False), searchpath.VARIABLE: str(user / "nowhere")}  # refused before any import
    proc = run_cli([*_base(user), *RUN], cwd=user, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "hx-run: invalid configuration",
        f"HX_CONFIG_PATH={user / 'nowhere'} is not allowed: {user / 'nowhere'} is not a directory; expected config "
        f"directories (each with <group>/<option>.yaml files) separated by {os.pathsep!r}"]


def test_the_recorded_search_path_parses_back_to_the_same_directories():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    entries = ["file:///plain/conf", "file:///with space/it's,here", "pkg://some.package"]
    word = searchpath.override([*entries, entries[0]])  # a directory given twice is searched once
    (parsed,) = OverridesParser.create().parse_overrides([word])
    assert parsed.key_or_group == "hydra.searchpath" and parsed.value() == entries
    assert searchpath.override([]) is None
    assert searchpath.from_args(["env=chain", "hydra.searchpath=[file:///a,file:///b]"]) == [Path("/a"), Path("/b")]


def test_a_run_is_named_by_the_options_its_command_picks_beyond_the_methods_preset():
    from hx.run.job import Job

    def named(*words: str) -> list[str]:
        groups = ("env", "method", "experiment", "scale", "model", "reward", "policy")  # Hydra's choices
        choices = dict(w.split("=", 1) for w in words if w.split("=", 1)[0] in groups)
        return Job(Path("."), Path("."), overrides=words, choices=choices).departures()

    assert named("env=acrobot", "method=disagreement", "reward=maxmin", "seed=1") == ["reward=maxmin"]
    assert named("method=disagreement", "reward=variance", "model=ensemble") == []  # the preset's own picks
    assert named("method=ours", "model=ensemble", "reward=jsd", "policy.depth=3") == ["model=ensemble", "reward=jsd"]
    assert named("method=max", "experiment=transfer", "scale=smoke", "env=chain") == []  # named by the rest
