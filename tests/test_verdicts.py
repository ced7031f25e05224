"""The verdict rule of the claims page: the permutation test, Holm's correction, Hedges' g, the power
figure, the intersection-union claim, one code version per claim and its equivalence records."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hx.analysis import significance
from hx.analysis.claims import _claim, statistic
from hx.analysis.claims_page import page, table, verdict_words
from hx.analysis.claims_report import report
from hx.analysis.equivalence import load_records, read_record
from hx.analysis.export import ExportedRun
from hx.analysis.significance import hedges_g, holm, permutation_p, seeds_for_power
from hx.analysis.verdicts import CONTRADICTED, HOLDS, INCONCLUSIVE, MIXED_CODE, check, correct

A, B, C = "a" * 40, "b" * 40, "c" * 40  # three clean commits
STEPS = list(range(5000, 100001, 5000))


def run(method: str, seed: int, values, env: str = "acrobot", commit: str = A, overrides=()) -> ExportedRun:
    """A made-up run whose ``score`` curve is ``values`` (one number: the same at every step)."""
    values = list(values) if isinstance(values, list | tuple) else [float(values)] * len(STEPS)
    return ExportedRun(
        job=f"{env}-{method}-s{seed}", overrides=[f"env={env}", f"method={method}", f"seed={seed}", *overrides],
        identity={"env": env, "method": method, "seed": str(seed), "scale": "small", "git_commit": commit},
        metrics={"score": list(zip(STEPS[-len(values):], values, strict=True))})


def series(method: str, finals, **kw) -> list[ExportedRun]:
    return [run(method, s, v, **kw) for s, v in enumerate(finals)]


def claim(**kw):
    spec = dict(id="t", source="Supplement A.2", says="ours is better", env="acrobot", metric="score",
                statistic="final", best="ours", over=["disagreement"])
    spec.update(kw)
    return _claim(spec)


def test_three_against_three_fully_separated_is_inconclusive():
    v = check(claim(), series("ours", [10, 11, 12]) + series("disagreement", [1, 2, 3]))
    (c,) = v.comparisons
    assert c.p == pytest.approx(1 / 20) and c.n == (3, 3)  # the smallest p 20 relabellings allow: not below 0.05
    assert v.verdict == INCONCLUSIVE and "3 and 3 seeds: a verdict takes 5 or more a side" in c.reason
    assert c.low > 0  # the bootstrap interval alone would have said holds


def test_five_against_five_fully_separated_holds_with_p_one_in_252():
    ours, theirs = series("ours", [10, 11, 12, 13, 14]), series("disagreement", [1, 2, 3, 4, 5])
    v = check(claim(), ours + theirs)
    assert v.verdict == HOLDS and v.comparisons[0].p == 1 / 252 and v.p == 1 / 252
    assert v.comparisons[0].p_other == 1.0
    mirror = check(claim(best="disagreement", over=["ours"]), ours + theirs)
    assert mirror.verdict == CONTRADICTED and mirror.comparisons[0].p_other == 1 / 252 and mirror.p == 1 / 252


def test_the_permutation_test_counts_ties_and_goes_monte_carlo_beyond_the_exact_limit(monkeypatch):
    same = permutation_p(np.ones(5), np.ones(5))
    assert (same.greater, same.less, same.count, same.exact) == (1.0, 1.0, 252, True)
    # a = {2, 3}, b = {1, 4}: sums of 2 of {1, 2, 3, 4}, 6 splits; 5 of them are >= 5 and 2 are <= 5
    hand = permutation_p(np.array([2.0, 3.0]), np.array([1.0, 4.0]))
    assert (hand.greater, hand.less) == (pytest.approx(4 / 6), pytest.approx(4 / 6))
    rng = np.random.default_rng(3)
    a, b = rng.normal(0.8, 1, 10), rng.normal(0, 1, 11)  # C(21, 10) = 352,716 relabellings
    drawn = permutation_p(a, b)
    assert not drawn.exact and drawn.count == significance.MONTE_CARLO
    assert permutation_p(a, b) == drawn  # seeded: the same p every time
    separated = permutation_p(a + 100, b)
    assert separated.greater == 1 / (1 + significance.MONTE_CARLO)  # p = (1 + #>=) / (1 + N), never 0
    monkeypatch.setattr(significance, "EXACT_LIMIT", 400_000)
    exact = permutation_p(a, b)
    assert exact.exact and exact.count == math.comb(21, 10)
    assert drawn.greater == pytest.approx(exact.greater, abs=0.01)


def test_a_claim_over_two_baselines_holds_only_when_both_comparisons_do():
    ours = series("ours", [10, 11, 12, 13, 14])
    beaten = series("disagreement", [1, 2, 3, 4, 5])
    close = series("max", [9, 10.5, 12, 13.5, 14.5])
    two = claim(over=["disagreement", "max"])
    v = check(two, ours + beaten + close)
    assert [c.verdict for c in v.comparisons] == [HOLDS, INCONCLUSIVE] and v.verdict == INCONCLUSIVE
    assert v.p == max(c.p for c in v.comparisons) and v.side == "as claimed"
    both = check(two, ours + beaten + series("max", [0, 1, 2, 3, 4.5]))
    assert both.verdict == HOLDS and both.p == max(c.p for c in both.comparisons) == 1 / 252


def test_holms_adjusted_values_by_hand():
    # sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> running max 0.06
    assert holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5, 0.6]) == [1.0, 1.0]  # capped at 1
    assert holm([]) == []


def test_the_page_counts_verdicts_before_and_after_holm():
    strong = check(claim(id="strong"), series("ours", [10, 11, 12, 13, 14]) + series("disagreement", [1, 2, 3, 4, 5]))
    ties = [10, 11, 12, 13, 14]  # 5 vs 5 with one overlap: p = 2/252, not below 0.05 after Holm over 10
    weak = check(claim(id="weak"), series("ours", ties) + series("disagreement", [1, 2, 3, 4, 10.5]))
    others = [check(claim(id=f"o{i}"), series("ours", [1, 2, 3, 4, 5]) + series("disagreement", [1, 2, 3, 4, 5]))
              for i in range(8)]
    verdicts = [strong, weak, *others]
    correct(verdicts)
    assert weak.verdict == HOLDS and weak.p == pytest.approx(2 / 252)
    assert strong.holm == pytest.approx(10 / 252) and strong.survives  # the smallest of 10, times 10
    assert weak.holm == pytest.approx(9 * 2 / 252) and not weak.survives
    text = page(verdicts, {}, 0, "made-up runs")
    assert "Verdicts: 2 hold, 0 contradicted, 8 inconclusive" in text
    assert "after Holm's correction over the 10 claims with a p: 1 hold, 0 contradicted" in text
    assert "0.00794 (Holm 0.0714)" in table(verdicts) and "0.00397 (Holm 0.0397, survives)" in table(verdicts)
    assert "which does not survive at 0.05" in verdict_words(weak, 10)


def test_hedges_g_with_its_exact_correction_by_hand():
    # means 2 and 4, pooled std 1: d = -2; J(4) = Gamma(2) / (sqrt(2) Gamma(1.5)) = 2 / sqrt(2 pi) = 0.7979
    assert hedges_g(np.array([1.0, 2, 3]), np.array([3.0, 4, 5])) == pytest.approx(-2 * 2 / math.sqrt(2 * math.pi))
    assert math.isinf(hedges_g(np.ones(3), np.zeros(3))) and math.isnan(hedges_g(np.ones(3), np.ones(3)))


def test_the_power_figure_by_hand_and_on_a_comparison():
    # k = 2 (z_0.95 + z_0.8)^2 / d^2 + z_0.95^2 / 4 = 2 (1.6449 + 0.8416)^2 + 0.6764 = 13.04 at d = 1: 14
    assert seeds_for_power(1.0) == 14
    assert seeds_for_power(-1.0) == 14  # the size of the difference, whichever way it goes
    assert seeds_for_power(2.0) == 5  # 3.77, but no verdict comes from fewer than 5
    assert seeds_for_power(0.5) == 51 and seeds_for_power(0.0) == math.inf
    base = [0.0, 1, 2, 3, 4]  # std sqrt(2.5) on both sides: a shift of sqrt(2.5) is one pooled std
    v = check(claim(), series("ours", [x + math.sqrt(2.5) for x in base]) + series("disagreement", base))
    (c,) = v.comparisons
    assert c.verdict == INCONCLUSIVE and c.seeds == 14 and c.spread == pytest.approx(math.sqrt(2.5))
    assert not v.undecidable
    small = check(claim(), series("ours", [x + 0.3 for x in base]) + series("disagreement", base))
    assert small.comparisons[0].seeds > 30 and small.undecidable
    words = verdict_words(small, 1)
    assert "**Not decidable at scale=small**: ours vs disagreement differ by 0.19 pooled standard deviations" in words
    assert "`scale=paper`" in words and "> 30 |" in page([small], {}, 0, "made-up runs")


def record(directory: Path, name: str, commits, cases, identical=True, **kw) -> Path:
    data = {"format": 1, "commits": list(commits), "cases": list(cases), "identical": identical,
            "differences": [] if identical else ["metric coverage at step 250: 0.1 != 0.2"],
            "command": "python -m hx.run.equivalence ...", "made": "2027-01-05T10:00:00+00:00"}
    data.update(kw)
    path = directory / "equivalence" / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


def test_runs_of_two_commits_get_no_verdict_unless_a_record_joins_them_for_every_method(tmp_path):
    runs = series("ours", [10, 11, 12, 13, 14], commit=A) + series("disagreement", [1, 2, 3, 4, 5], commit=B)
    mixed = check(claim(), runs)
    assert mixed.verdict == MIXED_CODE and mixed.p is None and mixed.comparisons[0].verdict == MIXED_CODE
    assert "aaaaaaa (5 runs), bbbbbbb (5 runs)" in mixed.code.reason
    assert "acrobot/disagreement, acrobot/ours" in mixed.code.reason
    assert mixed.comparisons[0].p == 1 / 252  # the numbers are still shown
    only_ours = record(tmp_path, "ours-only", [A, B], ["acrobot/ours"])
    assert check(claim(), runs, load_records([tmp_path])).verdict == MIXED_CODE
    both = record(tmp_path, "both", [A, B], ["acrobot/disagreement"])
    joined = check(claim(), runs, load_records([tmp_path]))
    assert joined.verdict == HOLDS and joined.code.records == (both, only_ours)
    assert "equivalence record(s) `results/equivalence/both.json`" not in verdict_words(joined, 1)  # tmp, not results
    assert f"`{tmp_path.name}/equivalence/both.json`" in verdict_words(joined, 1)
    other_env = check(claim(env="antmaze"), [run(r.method, r.seed, r.final("score"), env="antmaze",
                                                 commit=r.identity["git_commit"]) for r in runs],
                      load_records([tmp_path]))
    assert other_env.verdict == MIXED_CODE  # the records are for acrobot


def test_records_join_commits_through_a_third_and_a_differing_record_joins_nothing(tmp_path):
    runs = series("ours", [10, 11, 12, 13, 14], commit=A) + series("disagreement", [1, 2, 3, 4, 5], commit=B)
    cases = ["acrobot/ours", "acrobot/disagreement"]
    record(tmp_path, "a-c", [A, C], cases)
    assert check(claim(), runs, load_records([tmp_path])).verdict == MIXED_CODE
    record(tmp_path, "b-c", [C, B], cases, identical=False)
    assert check(claim(), runs, load_records([tmp_path])).verdict == MIXED_CODE  # B and C differ
    record(tmp_path, "c-b", [C, B], cases)
    chained = check(claim(), runs, load_records([tmp_path]))
    assert chained.verdict == HOLDS and [p.name for p in chained.code.records] == ["a-c.json", "c-b.json"]


def test_a_dirty_tree_is_refused_even_alone_and_a_resumed_run_counts_every_commit(tmp_path):
    dirty = series("ours", [10, 11, 12, 13, 14], commit=A + "-dirty") + series("disagreement", [1, 2, 3, 4, 5])
    record(tmp_path, "a-b", [A, B], ["acrobot/ours", "acrobot/disagreement"])
    v = check(claim(), dirty, load_records([tmp_path]))
    assert v.verdict == MIXED_CODE and "aaaaaaa-dirty is no known version of the code" in v.code.reason
    alone = check(claim(), series("ours", [10, 11, 12, 13, 14], commit=A + "-dirty")
                  + series("disagreement", [1, 2, 3, 4, 5], commit=A + "-dirty"))
    assert alone.verdict == MIXED_CODE
    resumed = series("ours", [10, 11, 12, 13, 14]) + series("disagreement", [1, 2, 3, 4, 5])
    resumed[0].identity["hx.resumed_commits"] = f"{A} {C}"  # continued under other code
    assert check(claim(), resumed).verdict == MIXED_CODE and "ccccccc (1 run)" in check(claim(), resumed).code.reason


@pytest.mark.parametrize("change, words", [
    ({"format": 2}, "format=2 is not allowed: expected 1"),
    ({"commits": [A]}, "commits=['" + A + "'] is not allowed: expected a list of at least 2"),
    ({"commits": [A, "abc1234"]}, "40 lowercase hex digits"),
    ({"commits": [A, A]}, "expected distinct commits"),
    ({"cases": ["acrobot"]}, "cases=['acrobot'] is not allowed: expected a list of at least 1 '<env>/<method>'"),
    ({"identical": "yes"}, "identical='yes' is not allowed: expected true or false"),
    ({"differences": ["x"]}, "differences=['x'] is not allowed: expected an empty list when identical is true"),
    ({"made": "yesterday"}, "made='yesterday' is not allowed: expected an ISO 8601 date"),
    ({"command": ""}, "command='' is not allowed: expected a non-empty string"),
])
def test_a_malformed_record_is_refused_naming_the_key_the_value_and_what_was_expected(tmp_path, change, words):
    given = {"commits": [A, B], "cases": ["acrobot/ours"], **change}
    path = record(tmp_path, "bad", given.pop("commits"), given.pop("cases"), **given)
    with pytest.raises(ValueError, match=r"equivalence record .*bad\.json") as e:
        read_record(path)
    assert words in str(e.value)


def test_a_record_missing_a_key_or_not_json_is_refused(tmp_path):
    path = record(tmp_path, "short", [A, B], ["acrobot/ours"])
    data = json.loads(path.read_text())
    del data["made"]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"key\(s\) \['made'\] missing"):
        load_records([tmp_path])
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        load_records([tmp_path])


def test_the_report_reads_records_beside_the_exports_and_never_as_runs(tmp_path):
    exports = tmp_path / "results"
    runs = series("ours", [10, 11, 12, 13, 14], commit=A) + series("disagreement", [1, 2, 3, 4, 5], commit=B)
    for r in runs:
        path = exports / "g" / f"{r.job}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"format": 1, "job": r.job, "overrides": r.overrides, "identity": r.identity,
                                    "metrics": {k: [list(p) for p in v] for k, v in r.metrics.items()}}))
    registry = tmp_path / "claims.yaml"
    registry.write_text("claims:\n  - {id: t, source: Supplement A.2, says: ours is better, env: acrobot,\n"
                        "     metric: score, statistic: final, best: ours, over: [disagreement]}\n")
    verdicts, text, _ = report(registry, [exports], page_path=tmp_path / "claims.md")
    assert verdicts[0].verdict == MIXED_CODE and "from 10 exported runs" in text
    record(exports, "a-b", [A, B], ["acrobot/ours", "acrobot/disagreement"])
    verdicts, text, _ = report(registry, [exports], page_path=tmp_path / "claims.md")
    assert verdicts[0].verdict == HOLDS and "from 10 exported runs" in text  # the record is not an eleventh run
    assert "equivalence record(s) `results/equivalence/a-b.json`" in text


def test_final_mean_averages_the_last_evaluations_and_a_budget_labels_the_claim():
    c = claim(statistic="final_mean", last=5, budget="100k of 1M steps")
    values = [float(v) for v in range(len(STEPS))]  # 0 .. 19 at steps 5k .. 100k
    assert statistic(c, run("ours", 0, values)) == (pytest.approx(17.0), False)  # mean of 15 .. 19
    assert statistic(claim(statistic="final_mean"), run("ours", 0, values))[0] == pytest.approx(17.0)  # 5 by default
    assert statistic(claim(statistic="final_mean", last=2), run("ours", 0, values))[0] == pytest.approx(18.5)
    with pytest.raises(ValueError, match="logged 3 values of score; final_mean with last=5 needs 5"):
        statistic(c, run("ours", 0, [1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="last=5 is read only by statistic final_mean, not 'final'"):
        claim(last=5)
    with pytest.raises(ValueError, match="last=0 is not allowed: expected an integer >= 1"):
        claim(statistic="final_mean", last=0)
    with pytest.raises(ValueError, match="budget='' is not allowed"):
        claim(budget="")
    v = check(c, series("ours", [10, 11, 12]) + series("disagreement", [1, 2, 3]))
    assert "*below the claim's budget (100k of 1M steps)*" in table([v])
    assert "mean of the last 5 logged values of score" in table([v])
    assert "**Below the claim's budget** (100k of 1M steps)" in verdict_words(v, 1)


def registry(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "claims.yaml"
    path.write_text(text)
    return path


PROTOCOL_CLAIM = """
code: {code}
claims:
  - id: acro
    source: Supplement A.2
    says: ours beats disagreement
    env: acrobot
    metric: score
    statistic: final
    best: ours
    over: [disagreement]
    context: [random]
    protocols:
      scale-free:
        overrides: [policy/reward_norm=return_std]
        series: [ours, disagreement]
"""


def test_a_protocol_scores_the_claim_again_on_the_runs_that_carry_its_overrides(tmp_path):
    from hx.analysis.claims import load_claims
    from hx.analysis.verdicts import robustness

    faithful, fair = load_claims(registry(tmp_path, PROTOCOL_CLAIM.format(code="null")))
    assert (faithful.id, fair.id, fair.protocol, fair.protocol_of) == ("acro", "acro@scale-free", "scale-free", "acro")
    assert fair.label("ours").where == ("policy/reward_norm=return_std",) and fair.label("random").where == ()
    norm = ["policy/reward_norm=return_std"]
    runs = (series("ours", [10, 11, 12, 13, 14]) + series("disagreement", [1, 2, 3, 4, 5])  # faithful: holds
            + series("ours", [5, 6, 7, 8, 9], overrides=norm)
            + series("disagreement", [6, 7, 8, 9, 10], overrides=norm))
    verdicts = [check(c, runs) for c in (faithful, fair)]
    assert [v.verdict for v in verdicts] == [HOLDS, INCONCLUSIVE]
    assert verdicts[1].scores["ours"].tolist() == [5, 6, 7, 8, 9]  # only the runs with the protocol's override
    words = robustness(verdicts)
    assert words["acro"] == words["acro@scale-free"] and words["acro"].startswith("**not robust**")
    both = runs[:10] + series("ours", [20, 21, 22, 23, 24], overrides=norm) + series("disagreement", [0] * 5,
                                                                                     overrides=norm)
    assert robustness([check(c, both) for c in (faithful, fair)])["acro"].startswith("**robust**")


def test_a_pinned_claim_counts_clean_runs_of_its_commit_and_says_what_it_set_aside(tmp_path):
    from hx.analysis.claims import load_claims

    pinned, _ = load_claims(registry(tmp_path, PROTOCOL_CLAIM.format(code=A[:7])))
    runs = (series("ours", [10, 11, 12, 13, 14]) + series("disagreement", [1, 2, 3, 4, 5])
            + series("ours", [0, 0, 0], commit=B) + series("disagreement", [9], commit=A + "-dirty"))
    v = check(pinned, runs)
    assert v.verdict == HOLDS and v.code.one and v.set_aside == 4
    assert v.scores["ours"].tolist() == [10, 11, 12, 13, 14]
    with pytest.raises(ValueError, match=r"code='main' is not allowed: expected a commit of 7 to 40 hex digits"):
        load_claims(registry(tmp_path, PROTOCOL_CLAIM.format(code="main")))
    with pytest.raises(KeyError, match="no series 'max'"):
        load_claims(registry(tmp_path, PROTOCOL_CLAIM.format(code="null").replace("series: [ours, disagreement]",
                                                                                  "series: [ours, max]")))


def test_the_same_job_at_another_commit_is_another_run_and_at_the_same_commit_counts_once(tmp_path):
    from hx.analysis.claims_report import gather
    from hx.analysis.export import FORMAT

    def write(folder: str, commit: str) -> None:
        r = run("ours", 0, 1.0, commit=commit)
        path = tmp_path / folder / "acrobot-ours-s0.json"
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps({"format": FORMAT, "job": r.job, "overrides": r.overrides, "identity": r.identity,
                                    "metrics": {k: [list(p) for p in v] for k, v in r.metrics.items()}}))

    write("old", A)
    write("new", B)
    write("again", B)  # the same job and commit exported twice
    kept, dropped, _ = gather([tmp_path], None, "hx")
    assert sorted(r.identity["git_commit"] for r in kept) == [A, B] and dropped == 1


def test_the_records_of_an_exports_directory_are_not_read_as_runs(tmp_path):
    from hx.analysis.export import FORMAT, load_exports

    exported = {"format": FORMAT, "job": "g/acrobot-ours-s0", "overrides": ["env=acrobot", "method=ours", "seed=0"],
                "identity": {"env": "acrobot", "method": "ours", "seed": "0"}, "metrics": {"coverage": [[250, 0.5]]}}
    (tmp_path / "g").mkdir()
    (tmp_path / "g" / "acrobot-ours-s0.json").write_text(json.dumps(exported))
    record(tmp_path, "both", [A, B], ["acrobot/ours"])
    assert [r.job for r in load_exports(tmp_path)] == ["g/acrobot-ours-s0"]
    assert len(load_records([tmp_path])) == 1
