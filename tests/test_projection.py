"""The paper-scale projection (benchmarks/projection.py): the fitted cost per step, its integral to a
run's end, the study's distinct runs, and the whole command on a CPU at scale=smoke."""
from __future__ import annotations

import json

import numpy as np
import pytest

from benchmarks.projection import duration, fit_rate, main, project, study_kinds


def _walls(steps, a, b, start=0.0):
    """Wall seconds at ``steps`` of a run whose cost per step is ``a + b * step`` (exactly integrated)."""
    s = np.asarray(steps, dtype=float)
    return list(start + a * (s - s[0]) + b * (s**2 - s[0] ** 2) / 2)


def test_the_fit_recovers_a_cost_per_step_that_grows_linearly():
    steps = list(range(300, 2001, 25))
    a, b = fit_rate(steps, _walls(steps, 0.4, 2e-4))
    assert a == pytest.approx(0.4, rel=1e-6) and b == pytest.approx(2e-4, rel=1e-6)


def test_the_projection_integrates_the_fitted_cost_to_the_run_s_end():
    steps = list(range(300, 1001, 25))
    walls = _walls(steps, 0.4, 2e-4, start=12.0)
    expected = 0.4 * (10_000 - 300) + 2e-4 * (10_000**2 - 300**2) / 2
    assert project(steps, walls, 10_000) == pytest.approx(expected, rel=1e-6)
    assert project(steps, walls, 1000) == pytest.approx(walls[-1] - walls[0])  # the window reached the end


def test_a_constant_cost_is_projected_as_one_and_a_noisy_fall_as_the_mean():
    steps = list(range(0, 5001, 1000))
    assert project(steps, _walls(steps, 0.01, 0.0), 1_000_000) == pytest.approx(0.01 * 1_000_000)
    falling = [0, 100, 150, 180, 195]  # each interval cheaper: a fit would go below zero by the end
    a, b = fit_rate([0, 10, 20, 30, 40], falling)
    assert b == 0.0 and a == pytest.approx(195 / 40)


def test_too_few_intervals_are_refused_with_the_count():
    with pytest.raises(ValueError, match="2 logged intervals: at least 3"):
        fit_rate([0, 1, 2], [0.0, 1.0, 2.0])


def test_the_study_s_runs_are_its_jobs_without_seed_and_scale(tmp_path):
    (tmp_path / "s.yaml").write_text(
        "name: s\nexport: results/s\ncommon: [scale=small]\ngroups:\n"
        "  - name: g\n    grid: {env: [chain], seed: [0, 1, 2], method: [ours, max]}\n"
        "  - name: h\n    grid: {env: [acrobot], seed: [0], method: [ours]}\n"
        "    overrides: [policy/reward_norm=return_std]\n")
    kinds = study_kinds(tmp_path / "s.yaml")
    assert [(k.label, k.seeds) for k in kinds] == [
        ("env=chain method=ours", 3), ("env=chain method=max", 3),
        ("env=acrobot method=ours policy/reward_norm=return_std", 1)]
    assert duration(2.5) == "2.50 h" and duration(0.05) == "3.0 min"


@pytest.mark.slow  # starts hx-run jobs
def test_the_command_projects_the_chain_s_runs_of_a_study_on_a_cpu(tmp_path, capsys):
    # method=random: the command is the question, not the method; its policy explores as any method's
    # does (the window, the logged episodes, the fitted cost per step), without a model to train
    (tmp_path / "s.yaml").write_text(
        "name: s\nexport: results/s\ncommon: [scale=small]\ngroups:\n"
        "  - name: g\n    grid: {env: [chain], seed: [0, 1], method: [random]}\n")
    out = tmp_path / "rows.json"
    assert main(["--study", str(tmp_path / "s.yaml"), "--scale", "smoke", "--device", "cpu", "--seconds", "300",
                 "--out", str(out)]) == 0
    (row,) = json.loads(out.read_text())
    assert row["run"] == "env=chain method=random" and row["seeds"] == 2
    assert row["reached"] == [2] and 0 < row["projected_h"] < 0.1  # both smoke episodes, finished in the window
    table = capsys.readouterr().out
    assert "| env=chain method=random | 2 | 2 in 300 s each |" in table and "(1 of 1 runs projected)" in table
    with pytest.raises(SystemExit):
        main(["--study", str(tmp_path / "s.yaml"), "--only", "env=antmaze"])
    assert "no run of" in capsys.readouterr().err
