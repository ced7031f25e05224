"""hx's Optuna sweeper as a Hydra plugin: Hydra instantiates plugins only from the ``hydra_plugins``
namespace, which its plugin scan imports; the implementation is :mod:`hx.sweeper.optuna_sweeper`
(docs/tuning.md). Selected by ``hydra/sweeper=hx_optuna`` (conf/hydra/sweeper/hx_optuna.yaml)."""
from hx.sweeper import optuna_sweeper as _impl  # the module, not the class: the scan registers classes it finds here


class HxOptunaSweeper(_impl.OptunaSweeper):
    """One search per method (an Optuna study each); each trial runs one hx job per env (and seed) and
    reports their normalised mean final exploration metric."""
