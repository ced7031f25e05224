"""hydra/sweeper=hx_optuna's keys: ``search_by`` (one search per value), and the name ``study_name`` gives
each search in Optuna's storage (docs/tuning.md)."""
from __future__ import annotations

import pytest

from hx.core.params import ConfigError
from hx.sweeper.optuna_sweeper import OptunaSweeper, search_name


def test_the_former_key_study_by_is_refused_with_its_new_name():
    sweeper = OptunaSweeper(n_trials=1, search={"model.lr": {"low": 1e-4, "high": 1e-2}}, study_by=["method"])
    with pytest.raises(ConfigError, match=r"hydra.sweeper.study_by is not a key of hx_optuna: it is "
                                          r"hydra.sweeper.search_by now"):
        sweeper._sweep([])


def test_a_search_is_named_by_its_sweep_and_search_by_values():
    labels = {"method": "ours", "env": "antmaze"}
    assert search_name("{sweep}-{search}", "lr_search", labels) == "lr_search-ours-antmaze"
    assert search_name("lr_search-{study}-small", "lr_search", labels) == "lr_search-ours-antmaze-small"  # as before
    assert search_name("{method}/{env}", "s", labels) == "ours/antmaze"
    with pytest.raises(ConfigError, match=r"hydra.sweeper.study_name='\{seed\}' is not allowed: KeyError\('seed'\); "
                                          r"its fields are \{sweep\}, \{search\}, \{method\}, \{env\}"):
        search_name("{seed}", "s", labels)
