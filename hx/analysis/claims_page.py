"""The claims page (docs/claims.md) in Markdown: the table of every claim, then each claim with its
comparisons, its figure, its statistic per seed and its notes."""
from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np

from hx.analysis.claims import Claim
from hx.analysis.equivalence import commit_words
from hx.analysis.significance import ALPHA, POWER, detectable_effect
from hx.analysis.verdicts import (
    CONTRADICTED,
    HOLDS,
    INCONCLUSIVE,
    MAX_SEEDS,
    MIN_SEEDS,
    MIXED_CODE,
    NOT_MEASURED,
    Comparison,
    Verdict,
    robustness,
)

STAT_WORDS = {"auc": "area under the curve (normalized)", "reach": "step first at {level:g} of the maximum",
              "final": "final value", "final_mean": "mean of the last {last} logged values"}


def _stat_words(claim: Claim) -> str:
    return STAT_WORDS[claim.statistic].format(level=claim.level, last=claim.last)


def _number(v: float, sign: bool = False) -> str:
    """A number for the page: whole numbers, and anything of 1000 or more (returns, steps), without
    decimals; the rest (areas, episodes' means) to 3 digits. ``sign``: always with its sign."""
    plus = "+" if sign else ""
    whole = (float(v).is_integer() or abs(v) >= 1000) and abs(v) < 1e7
    return f"{v:{plus}.0f}" if whole else f"{v:{plus}.3g}"


def _p(p: float | None) -> str:
    return "-" if p is None or math.isnan(p) else f"{p:.3g}"


def _score(verdict: Verdict, label: str) -> str:
    x = verdict.scores[label]
    if x.size == 0:
        return "not run"
    std = f" +- {_number(x.std(ddof=1))}" if x.size > 1 else ""
    cens = verdict.censored[label]
    never = f", {cens} never reached" if cens else ""
    return f"{_number(x.mean())}{std} (n={x.size}{never})"


def _difference(c: Comparison) -> str:
    if math.isnan(c.difference):
        return "-"
    interval = f" [{_number(c.low, True)}, {_number(c.high, True)}]" if not math.isnan(c.low) else ""
    return _number(c.difference, True) + interval


def _seeds(c: Comparison) -> str:
    if math.isnan(c.seeds):
        return "-"
    return f"> {MAX_SEEDS}" if c.seeds > MAX_SEEDS else f"{c.seeds:.0f}"


def _g(g: float) -> str:
    return "-" if math.isnan(g) else ("+inf" if g > 0 else "-inf") if math.isinf(g) else f"{g:+.2f}"


def _labels(v: Verdict) -> list[str]:
    claim = v.claim
    words = [f"not decidable at scale={claim.scale}"] if v.undecidable else []
    return words + ([f"below the claim's budget ({claim.budget})"] if claim.budget else [])


def _p_cell(v: Verdict) -> str:
    if v.p is None:
        return "-"
    mark = ", survives" if v.survives else ""
    return f"{_p(v.p)} (Holm {_p(v.holm)}{mark})"


def table(verdicts: list[Verdict]) -> str:
    """The claims table in Markdown: claim, source, each series' statistic, published, the verdict
    with each comparison's difference [interval], n and one-sided p, the claim's p and Holm's."""
    lines = ["| claim | source | statistic | hx, mean +- std over seeds | published | verdict | p (Holm) |",
             "|---|---|---|---|---|---|---|"]
    for v in verdicts:
        c = v.claim
        shown = "; ".join(f"{s.label} {_score(v, s.label)}" for s in c.series)
        published = "; ".join(f"{k} {val}" for k, val in c.published.items()) or "-"
        pairs = "; ".join(
            f"{p.better} vs {p.than}: " + (f"{_difference(p)}, n {p.n[0]}/{p.n[1]}, p {_p(p.p)}" if p.measured
                                            else p.reason)
            for p in v.comparisons
        )
        labels = "".join(f", *{w}*" for w in _labels(v))
        lines.append(f"| {c.id}: {c.says} | {c.source} | {_stat_words(c)} of {c.metric} | {shown} | {published} | "
                     f"**{v.verdict}**{labels}: {pairs} | {_p_cell(v)} |")
    return "\n".join(lines) + "\n"


def comparisons_table(verdict: Verdict) -> str:
    """Every comparison of a claim: n, the difference [interval], both one-sided p, g, its verdict
    (with why, where inconclusive) and the seeds a side for 80 % power."""
    out = ["| comparison | n | difference [95 % interval] | p as claimed / other way | Hedges' g | verdict | "
           f"seeds a side for {POWER * 100:.0f} % power |", "|---|---|---|---|---|---|---|"]
    for c in verdict.comparisons:
        why = f" ({c.reason})" if c.reason else ""
        out.append(f"| {c.better} vs {c.than} | {c.n[0]} vs {c.n[1]} | {_difference(c)} | {_p(c.p)} / "
                   f"{_p(c.p_other)} | {_g(c.g)} | {c.verdict}{why} | {_seeds(c)} |")
    return "\n".join(out)


def undecidable_words(verdict: Verdict) -> str:
    """Of a claim not decidable at its scale: which comparisons, and what would decide them."""
    parts = []
    for c in verdict.undecidable:
        d = abs(c.difference) / c.spread if c.spread else 0.0
        least = detectable_effect(MAX_SEEDS)
        parts.append(f"{c.better} vs {c.than} differ by {d:.2f} pooled standard deviations, and {MAX_SEEDS} seeds "
                     f"a side would detect a difference of {_number(least * c.spread)} or more ({least:.2f} of them)")
    larger = "`scale=paper` (the supplement's sizes)" if verdict.claim.scale != "paper" else "larger model sizes"
    return ("; ".join(parts) + ". What would decide it: runs in which the methods separate by more than their "
            f"spread over seeds, at {larger} or with a longer budget")


def code_words(verdict: Verdict) -> str:
    """The claim's pinned code and the runs of other code it set aside, where it has a pin."""
    claim = verdict.claim
    if claim.code is None:
        return ""
    aside = (f"; {verdict.set_aside} run(s) of its series at other code are set aside" if verdict.set_aside
             else "")
    return f"Pinned to the code of commit `{claim.code[:7]}` (clean runs only){aside}."


def verdict_words(verdict: Verdict, tested: int) -> str:
    """The claim's verdict in a sentence: its p and Holm's, what no verdict means, and its labels."""
    claim, v = verdict.claim, verdict
    if v.verdict == MIXED_CODE:
        words = f"**{MIXED_CODE}**, no verdict: {v.code.reason}."
    elif v.verdict == NOT_MEASURED:
        words = f"**{NOT_MEASURED}**."
    else:
        which = "the largest of its comparisons'" if len(v.comparisons) > 1 else "its comparison's"
        survives = ("survives" if v.survives else "does not survive") if v.verdict in (HOLDS, CONTRADICTED) else ""
        words = (f"**{v.verdict}**: p = {_p(v.p)} ({v.side}, {which}); Holm-adjusted over the page's {tested} claims "
                 f"with a p: {_p(v.holm)}" + (f", which {survives} at {ALPHA}" if survives else "") + ".")
    if v.code.records:
        cited = ", ".join(f"`{p.parent.parent.name}/{p.parent.name}/{p.name}`" for p in v.code.records)
        words += f" Its runs' commits are one version by the equivalence record(s) {cited}."
    if v.undecidable:
        words += f" **Not decidable at scale={claim.scale}**: {undecidable_words(v)}."
    if claim.budget:
        words += (f" **Below the claim's budget** ({claim.budget}): the supplement's numbers are for the "
                  "longer budget.")
    return words


def seed_table(verdict: Verdict) -> str:
    """The claim's statistic per seed: the defaults' rows (what the verdict compares), then each
    ablation's (none of which enters the verdict), with the overrides each ablation adds."""
    rows = verdict.per_seed
    seeds = sorted({s for r in rows for s in r.per_seed})
    head = ["setting", "series", *(f"seed {s}" for s in seeds), "mean"]
    claim = verdict.claim
    compared = claim.compared
    words = (f"The {_stat_words(claim)} per seed: the defaults' rows of {', '.join(compared)} are what the "
             "verdict compares")
    if any(r.series not in compared for r in rows if r.setting == "defaults"):
        words += " (the others are context)"
    if any(r.setting != "defaults" for r in rows):
        words += "; the ablations' rows are not part of it"
    if any(r.never for r in rows):
        words += "; (never): the run did not get there, its budget counts (a lower bound)"
    out = [words + ".", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        setting = r.setting + (f" (`{' '.join(r.overrides)}`)" if r.overrides else "")
        cells = [_number(r.per_seed[s]) + (" (never)" if s in r.never else "") if s in r.per_seed else "-"
                 for s in seeds]
        values = list(r.per_seed.values())
        average = float(np.mean(values))
        whole = all(float(v).is_integer() for v in values) and abs(average) >= 1000  # a step, not 5.6 episodes
        mean = f"{average:.0f}" if whole else _number(average)
        out.append("| " + " | ".join([setting, r.series, *cells, mean]) + " |")
    return "\n".join(out)


def _counts(verdicts: list[Verdict]) -> str:
    robust = robustness(verdicts)
    based = {v.claim.protocol_of or v.claim.id for v in verdicts if v.claim.id in robust}
    robust_bases = {v.claim.protocol_of or v.claim.id for v in verdicts if robust.get(v.claim.id, "").startswith(
        "**robust**")}
    protocols = (f" Of the {len(based)} claim(s) scored under a second protocol, {len(robust_bases)} are robust "
                 "(the same holds or contradicted under each)." if based else "")
    counts = Counter(v.verdict for v in verdicts)
    tested = [v for v in verdicts if v.p is not None]
    survive = Counter(v.verdict for v in verdicts if v.survives)
    undecidable = sum(1 for v in verdicts if v.undecidable)
    return (f"Verdicts: {counts[HOLDS]} hold, {counts[CONTRADICTED]} contradicted, {counts[INCONCLUSIVE]} "
            f"inconclusive, {counts[MIXED_CODE]} mixed code (no verdict), {counts[NOT_MEASURED]} not measured yet; "
            f"after Holm's correction over the {len(tested)} claims with a p: {survive[HOLDS]} hold, "
            f"{survive[CONTRADICTED]} contradicted. {undecidable} claim(s) are not decidable at their scale "
            f"(a comparison would take more than {MAX_SEEDS} seeds a side)." + protocols)


def _rule() -> str:
    return (
        "Each comparison of a claim is an exact one-sided permutation test of the difference of the two series' "
        "means over seeds (every relabelling of the seeds; a seeded Monte Carlo of 20,000 beyond 200,000 of them) "
        "beside the stratified bootstrap interval (95 %) of that difference: **holds** when p < 0.05 and the interval "
        "excludes 0 on the claimed side, **contradicted** when the other direction's p < 0.05 and the interval is on "
        f"the other side, **inconclusive** otherwise, and always with fewer than {MIN_SEEDS} seeds a side (3 vs 3 "
        "allows no p below 0.05). A claim over several baselines holds only when every comparison does (its p is "
        "the largest), and is contradicted only when every one is. **mixed code**: its runs do not come from one "
        "version of the code (one clean commit, or commits that an equivalence record under "
        "`results/equivalence/` declares behaviour-identical), so it gets no verdict. Every claim's p is adjusted "
        "by Holm's method over the page. Each inconclusive comparison gives the seeds a side that would detect its "
        f"difference with {POWER * 100:.0f} % power at its pooled spread. How each figure is computed, with a worked "
        "example: [statistics.md](statistics.md#the-verdict-rule)."
    )


def page(verdicts: list[Verdict], figures: dict[str, str], dropped: int, sources: str) -> str:
    """The Markdown page: how it was made, the counts, the table, then each claim in a section."""
    tested = sum(1 for v in verdicts if v.p is not None)
    robust = robustness(verdicts)
    out = [
        "# What hx says about the paper's claims",
        "",
        "Generated by `hx-report claims --page docs/claims.md` from " + sources + ". " + _rule() + " "
        "The registry is `studies/claims.yaml`; "
        "how its runs are made, what they cost and what `scale=small` leaves out: [claims_study.md](claims_study.md); "
        "the same study at paper scale on a Slurm cluster, one command, with the GPU-hours each run needs: "
        "[claims_study.md, paper scale](claims_study.md#the-same-study-at-paper-scale-on-a-cluster).",
        "",
        _counts(verdicts)
        + (f" {dropped} duplicate run(s) were dropped (one run per env, method, seed, scale and overrides)."
           if dropped else ""),
        "",
        table(verdicts),
    ]
    for v in verdicts:
        c = v.claim
        runs = [r for label in c.series for r in v.runs[label.label]]
        out += [
            f"## {c.id}",
            "",
            f"*{c.source}*: {c.says}.",
            "",
            f"Statistic: the {_stat_words(c)} of `{c.metric}` per run (env={c.env}, scale={c.scale}; "
            + (f"runs at commit {commit_words(runs)})." if runs else "no runs yet)."),
            "",
            " ".join(w for w in (verdict_words(v, tested), code_words(v),
                                 (robust[c.id] + ".") if c.id in robust else "") if w),
            "",
            comparisons_table(v),
            "",
        ]
        if c.id in figures:
            out += [f"![{c.id}]({figures[c.id]})", ""]
        if v.per_seed:
            out += [seed_table(v), ""]
        if c.notes:
            out += [c.notes.strip(), ""]
    return "\n".join(out)


def figure_paths(verdicts: list[Verdict], page_path: Path) -> dict[str, str]:
    """Each claim with runs: its figure's path relative to the page (``<page stem>/<claim>.png``)."""
    return {v.claim.id: f"{page_path.stem}/{v.claim.id}.png" for v in verdicts if any(v.runs.values())}
