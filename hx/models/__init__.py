"""Dynamics models: static ensembles (deterministic and MAX's Gaussian) and the SVGD generator."""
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
