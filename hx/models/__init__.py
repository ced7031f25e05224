"""Dynamics models: static ensembles (deterministic and MAX's Gaussian) and the SVGD generator.

The names below are imported from their modules on first use (PEP 562), so that importing
``hx.models.contracts`` (the models' declarations, read by start-up validation) imports no torch.
"""
from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hx.models.base import DynamicsModel
    from hx.models.ensemble import Ensemble, StaticEnsemble
    from hx.models.generator import Generator
    from hx.models.layers import ensemble_forward
    from hx.models.max_ensemble import MaxEnsemble
    from hx.models.minibatch_indices import IndexSampler
    from hx.models.normalizer import Standardizer
    from hx.models.prediction import Prediction
    from hx.models.sampled_models import SampledModels
    from hx.models.schedule import FitSchedule

#: each name of the package and the module that defines it
_MODULES = {
    "DynamicsModel": "base", "Ensemble": "ensemble", "StaticEnsemble": "ensemble", "Generator": "generator",
    "ensemble_forward": "layers", "MaxEnsemble": "max_ensemble", "IndexSampler": "minibatch_indices",
    "Standardizer": "normalizer", "Prediction": "prediction", "SampledModels": "sampled_models",
    "FitSchedule": "schedule",
}


def __getattr__(name: str) -> Any:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_MODULES[name]}"), name)


__all__ = [
    "DynamicsModel",
    "Ensemble",
    "FitSchedule",
    "Generator",
    "IndexSampler",
    "MaxEnsemble",
    "Prediction",
    "SampledModels",
    "Standardizer",
    "StaticEnsemble",
    "ensemble_forward",
]
