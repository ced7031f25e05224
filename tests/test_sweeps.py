"""The paper's sweeps as configs: each expands to the published grid, and every job composes and validates."""
from __future__ import annotations

import itertools

import pytest
from hydra import compose, initialize_config_dir

from hx import config_dir
from hx.cli.validation import validate

SWEEPS = {"chain": 20, "table1": 30, "table2": 24, "extended_disagreement": 27, "rnd_psne": 12,
          "rnd_psne_antmaze": 6}


def sweep_params(name: str) -> dict[str, list[str]]:
    """The sweep's grid, read from its preset; called inside an initialized config directory."""
    cfg = compose(config_name="config", overrides=[f"paper={name}"], return_hydra_config=True)
    return {k: str(v).split(",") for k, v in cfg.hydra.sweeper.params.items()}


@pytest.mark.parametrize("name,jobs", SWEEPS.items())
def test_every_job_of_a_sweep_composes_and_validates(name, jobs):
    # one config loader for the preset and all its jobs (the compose_cfg fixture starts one per call):
    # each job is composed from the real tree as hx-run composes it
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        params = sweep_params(name)
        grid = [dict(zip(params, values, strict=True)) for values in itertools.product(*params.values())]
        configs = [compose(config_name="config",
                           overrides=[f"paper={name}", "scale=smoke", *(f"{k}={v}" for k, v in job.items())])
                   for job in grid]
    assert len(grid) == jobs
    seen = set()
    for cfg in configs:
        validate(cfg)
        assert cfg.experiment.sweep == name  # the parent run's sweep name; the job's own values are counted below
        seen.add((cfg.env.name, cfg.method.name, cfg.experiment.name, str(cfg.get("transfer", {}).get("warmup")),
                  cfg.get("transfer", {}).get("agent", {}).get("name"), cfg.seed))
    assert len(seen) == jobs  # no two jobs are the same run


def test_table2_varies_the_task_agent_and_table1_keeps_each_methods_exploration_settings(compose_cfg):
    v1 = compose_cfg(["paper=table2", "env=halfcheetah", "method=ours", "sac@transfer.agent=sac_v1"])
    exp = compose_cfg(["paper=table2", "env=halfcheetah", "method=ours", "sac@transfer.agent=exp"])
    assert (v1.transfer.agent.learning_rate, v1.transfer.agent.batch_size, v1.transfer.agent.alpha,
            v1.transfer.agent.reward_scale) == (3e-4, 256, 1.0, 5.0)
    assert (exp.transfer.agent.learning_rate, exp.transfer.agent.batch_size, exp.transfer.agent.alpha,
            exp.transfer.agent.reward_scale) == (1e-3, 4096, 0.02, 1.0)
    for method, lr in (("ours", 1e-3), ("max", 1e-3), ("icm", 1e-3), ("sac", 3e-4)):
        cfg = compose_cfg(["paper=table1", "env=halfcheetah", f"method={method}"])
        assert cfg.sac.learning_rate == lr and cfg.transfer.total_steps == 1_000_000


LAUNCHERS = {"chain.sh": ["chain"], "table1.sh": ["table1"], "table2.sh": ["table2"],
             "extended_disagreement.sh": ["extended_disagreement"], "rnd_psne.sh": ["rnd_psne", "rnd_psne_antmaze"]}


def test_each_launcher_runs_its_papers_sweeps_through_sweep_sh():
    """Every launcher script runs sweep.sh on its presets, in order, passing the overrides on: what each
    preset expands to is test_every_job_of_a_sweep_composes_and_validates's, and the dry run below
    runs one script (two sweeps) end to end."""
    import re
    from pathlib import Path

    launchers = Path(__file__).resolve().parents[1] / "launchers"
    assert sorted(p.name for p in launchers.glob("*.sh") if p.name != "sweep.sh") == sorted(LAUNCHERS)
    for script, presets in LAUNCHERS.items():
        calls = re.findall(r'^(?:exec )?"\$\(dirname "\$0"\)/sweep\.sh" (\w+) "\$@"$', (launchers / script).read_text(),
                           flags=re.M)
        assert calls == presets, script
        assert all(name in SWEEPS for name in calls), script


@pytest.mark.slow  # runs a launcher script: two Hydra sweeps of dry runs
def test_a_launcher_lists_its_papers_jobs_with_dry_run(tmp_path):
    """dry_run=true lists every job with its env steps and logs nothing (rnd_psne.sh: two sweeps), and
    the launcher passes its overrides on: seed=0 pins one of each preset's three seeds (the full grids
    are test_every_job_of_a_sweep_composes_and_validates's)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    env = {**os.environ, "HX_RUN": str(Path(sys.executable).parent / "hx-run"), "MLFLOW_TRACKING_URI": ""}
    proc = subprocess.run([str(repo / "launchers" / "rnd_psne.sh"), "dry_run=true", "seed=0",
                           f"hydra.sweep.dir={tmp_path}/sweep",
                           f"tracking.uri=sqlite:///{tmp_path}/mlflow.db"],
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summaries = [line for line in proc.stdout.splitlines() if line.startswith("[hx] dry run:")]
    jobs = [SWEEPS[name] // 3 for name in LAUNCHERS["rnd_psne.sh"]]  # seed=0 of seeds 0,1,2
    assert [int(line.split()[3]) for line in summaries] == jobs
    listed = [line for line in proc.stdout.splitlines() if line.startswith("[hx] dry run #")]
    assert len(listed) == sum(jobs) and all(" seed=0 " in line for line in listed), listed
    assert not (tmp_path / "mlflow.db").exists()  # nothing logged
