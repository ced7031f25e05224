"""The published numbers that hx's tables are compared with, kept once, as data, with their source.

Everything here is transcribed from the supplementary material of Ratzlaff et al. (ICML 2020); no other
module repeats these values. The test suite compares the method presets in ``conf/`` against
:data:`TABLE1`, so a preset that drifts from the paper fails there.
"""
from __future__ import annotations

SOURCE = (
    "Ratzlaff, Bai, Fuxin, Xu, \"Implicit Generative Modeling for Efficient Exploration\", ICML 2020 "
    "(PMLR 119:7985-7995, arXiv 1911.08017), supplementary material, section \"Hyper-parameter "
    "Comparison\": Table 1 (SAC hyper-parameters per method) and Table 2 (HalfCheetah return after 1M "
    "steps, mean +- std over 3 trials)."
)

# --- Table 1: SAC hyper-parameters per method -------------------------------------------------------

#: Table 1's rows: (key, label). The key is the field of conf/sac/*.yaml it is read from; "hidden_size"
#: is every entry of ``sac.hidden_sizes`` (the supplement gives one width).
TABLE1_ROWS: tuple[tuple[str, str], ...] = (
    ("learning_rate", "learning rate"),
    ("batch_size", "batch size"),
    ("alpha", "alpha"),
    ("hidden_size", "hidden size"),
    ("gamma", "gamma"),
    ("tau", "tau"),
    ("reward_scale", "reward scale"),
)

#: Table 1's columns: (hx method name, the supplement's column label).
TABLE1_METHODS: tuple[tuple[str, str], ...] = (
    ("ours", "Ours"),
    ("max", "MAX"),
    ("disagreement", "Disagreement"),
    ("icm", "ICM"),
    ("sac", "SAC Baseline"),
)

_EXPLORATION = {  # Shyam et al. (2019)'s settings, shared by the four exploration methods
    "learning_rate": 1e-3, "batch_size": 4096, "alpha": 0.02, "hidden_size": 256,
    "gamma": 0.99, "tau": 5e-3, "reward_scale": 1.0,
}
_SAC_V1 = {  # Haarnoja et al. (2018)'s HalfCheetah settings
    "learning_rate": 3e-4, "batch_size": 256, "alpha": 1.0, "hidden_size": 256,
    "gamma": 0.99, "tau": 5e-3, "reward_scale": 5.0,
}

#: method -> {row key -> published value}
TABLE1: dict[str, dict[str, float]] = {
    "ours": dict(_EXPLORATION),
    "max": dict(_EXPLORATION),
    "disagreement": dict(_EXPLORATION),
    "icm": dict(_EXPLORATION),
    "sac": dict(_SAC_V1),
}

# --- Table 2: HalfCheetah return after 1M steps, mean +- std over 3 trials ---------------------------

#: Table 2's rows: (value of the run param ``transfer.agent.name``, label).
TABLE2_ROWS: tuple[tuple[str, str], ...] = (
    ("sac_v1", "SAC v1 (lr 3e-4, batch 256, alpha 1, reward scale 5)"),
    ("exp", "exp (lr 1e-3, batch 4096, alpha 0.02, reward scale 1)"),
)

#: Table 2's columns: (method tag, value of ``transfer.warmup``, label).
TABLE2_COLUMNS: tuple[tuple[str, bool, str], ...] = (
    ("ours", False, "ours"),
    ("ours", True, "ours (warm-up)"),
    ("sac", False, "SAC"),
    ("sac", True, "SAC (warm-up)"),
)

#: (agent, method, warmup) -> (mean, std) of the return after 1M steps.
TABLE2: dict[tuple[str, str, bool], tuple[float, float]] = {
    ("sac_v1", "ours", False): (9701.0, 210.0),
    ("sac_v1", "ours", True): (10999.0, 355.0),
    ("sac_v1", "sac", False): (7273.0, 537.0),
    ("sac_v1", "sac", True): (9363.0, 277.0),
    ("exp", "ours", False): (9631.0, 559.0),
    ("exp", "ours", True): (11269.0, 395.0),
    ("exp", "sac", False): (6902.0, 696.0),
    ("exp", "sac", True): (9321.0, 677.0),
}
TABLE2_STEPS = 1_000_000  # env steps of every Table 2 run, exploration and warm-up included
TABLE2_TRIALS = 3

#: Said wherever hx's returns are compared with Table 2 (docs/methods.md section 5).
SAC_VERSION_NOTE = (
    "hx trains with Stable-Baselines3's SAC, which is SAC v2 (no value network); the paper's SAC v1 had one."
)

#: A reference point for the chain, from MAX's own paper (not the supplement, and MAX's chain, not hx's).
CHAIN_NOTE = (
    "For scale: MAX (Shyam et al., ICML 2019) reports 100% of transitions explored on its randomized chain "
    "in about 15 episodes, its baselines about 40% after 60 episodes."
)
