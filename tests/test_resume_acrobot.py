"""Resume on Acrobot (a continuous env): SIGKILL mid-run, a diverged fit, the same seed twice."""
from __future__ import annotations

from resume_support import diverged_fit, same_seed_twice, sigkill_then_rerun


def test_sigkill_after_a_checkpoint_then_rerun_resumes_into_the_same_run(tmp_path, reference):
    sigkill_then_rerun(tmp_path, "acrobot", reference)


def test_a_diverged_fit_stops_the_run_failed_with_its_step_and_a_saved_state(tmp_path):
    diverged_fit(tmp_path, "acrobot")


def test_the_same_seed_twice_gives_the_same_metrics_and_another_seed_does_not(tmp_path, reference):
    same_seed_twice(tmp_path, "acrobot", reference)
