"""IQM, stratified bootstrap intervals and performance profiles (hx.analysis.robust) on numbers
whose answers are known."""
from __future__ import annotations

import numpy as np
import pytest

from hx.analysis.robust import iqm, performance_profile, stratified_ci


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(np.mean([3, 4, 5, 6]))  # the outlier is cut
    assert iqm([3, 1, 2]) == pytest.approx(2.0)  # 3 values: int(0.75) = 0 cut, the mean
    batched = iqm(np.array([[1, 2, 3, 4], [10, 20, 30, 40]]))
    assert batched.tolist() == pytest.approx([2.5, 25.0])


def test_the_interval_covers_the_point_and_narrows_with_more_runs():
    rng = np.random.default_rng(0)
    few = stratified_ci([rng.normal(size=3)])
    many = stratified_ci([rng.normal(size=300)])
    for ci in (few, many):
        assert ci.low <= ci.point <= ci.high
    assert many.high - many.low < few.high - few.low
    assert stratified_ci([[5.0, 5.0, 5.0]]).format(digits=1) == "5.0 [5.0, 5.0]"
    assert stratified_ci([[4.0]]).format() == "4 (n=1)"
    assert stratified_ci([[]]).format() == "no runs"
    assert stratified_ci([[1, 2, 3]]) == stratified_ci([[1, 2, 3]])  # seeded: reproducible


def test_the_bootstrap_is_stratified_by_task():
    # Two tasks on different levels: every resample keeps 2 runs of each, so the pooled mean can only
    # move within each task's own spread; an unstratified draw could take four runs of one task.
    low, high = [0.0, 0.0], [10.0, 10.0]
    ci = stratified_ci({"a": low, "b": high}, statistic=lambda x: x.mean(axis=-1))
    assert (ci.point, ci.low, ci.high) == (5.0, 5.0, 5.0)


def test_performance_profile_counts_runs_above_each_threshold():
    profile = performance_profile([[0.1, 0.5, 0.9], [0.3]], taus=np.array([0.0, 0.2, 0.6, 1.0]))
    assert profile.fraction.tolist() == pytest.approx([1.0, 0.75, 0.25, 0.0])
    assert profile.n == 4
    assert np.all(profile.low <= profile.fraction) and np.all(profile.fraction <= profile.high)


def test_an_iqm_cell_gives_its_interval_only_from_five_seeds():
    from hx.analysis.robust import MIN_SEEDS_FOR_INTERVAL, iqm_cell

    four, five = [1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0, 5.0]
    assert MIN_SEEDS_FOR_INTERVAL == 5
    text, fields = iqm_cell([four])
    assert text == "2.50 (n=4, no interval)" and fields["iqm_ci_low"] == "" and fields["iqm"] == 2.5
    text, fields = iqm_cell([five])
    ci = stratified_ci([five])
    assert text == ci.format(2) and fields["iqm_ci_low"] == ci.low < 3 < ci.high == fields["iqm_ci_high"]
