"""A learner's loss that is NaN or inf stops the run with :class:`Diverged`, naming what and when."""
from __future__ import annotations

import math


class Diverged(FloatingPointError):
    """A loss became NaN or inf; the message names what and the env step."""


def check_loss(loss: float, what: str, step: int) -> float:
    """``loss`` if finite, else :class:`Diverged` naming ``what`` and ``step``."""
    if not math.isfinite(loss):
        raise Diverged(f"{what} loss is {loss} at env step {step}: the fit diverged (a smaller learning "
                       "rate, or inputs without NaN, would avoid it)")
    return loss
