"""A progress bar over SB3's ``learn``, counted in the caller's steps (SB3's own
``ProgressBarCallback`` counts the agent's steps of one ``learn`` call)."""
from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback
from tqdm.auto import tqdm


class ProgressBar(BaseCallback):
    """A tqdm bar from ``initial`` to ``total``, one tick per env step; close it when ``learn`` ends.

    Args:
        total: the caller's last step.
        initial: the caller's steps before the agent's step 0.
        desc: the bar's label.
    """

    def __init__(self, total: int, *, initial: int = 0, desc: str = "") -> None:
        super().__init__()
        self.bar = tqdm(total=total, initial=initial, unit="step", desc=desc, dynamic_ncols=True, mininterval=1.0)

    def advance(self, steps: int) -> None:
        """Move the bar on by ``steps`` (a resumed run's steps already taken)."""
        self.bar.update(steps)

    def show(self, **values: str) -> None:
        """Show ``values`` after the bar (e.g. the latest evaluation's return)."""
        self.bar.set_postfix(values)

    def _on_step(self) -> bool:
        self.bar.update(1)
        return True

    def close(self) -> None:
        self.bar.close()
