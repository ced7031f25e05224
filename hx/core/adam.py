"""torch's Adam and AdamW without the import of torch._dynamo that their first use costs.

torch wraps four methods of every optimizer (``add_param_group``, which the constructor calls,
``zero_grad``, ``state_dict``, ``load_state_dict``) in ``torch._disable_dynamo``, and Adam's
``step`` in ``_use_grad_for_differentiable``. The first imports torch._dynamo at its first call, to
build the "do not compile this" wrapper; the second imports it at every step, to place a graph
break before and after it. Both are for ``torch.compile`` alone, and a process that never compiles
pays only the import: torch._dynamo brings sympy, torch._inductor's config and torch.distributed,
1.5-3 s of CPU on the 2-core machine (docs/benchmarks.md, "Start-up").

:class:`EagerAdam` and :class:`EagerAdamW` compute what torch's classes compute (the same kernels,
fused or not, the same state; tests/test_startup.py compares them step by step). While
torch._dynamo is not loaded, nothing can be compiling, and each of those methods runs torch's own
function beneath the wrappers (``step`` in the grad mode the wrapper would set); once torch._dynamo
is loaded (something compiled, or imported it) each calls torch's wrapped method, so a compiled
graph treats these optimizers as it treats torch's. Only wrappers known to be these are looked
through: if a torch release wraps a method in anything else, that method is torch's as it stands.
"""
from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch
from torch.optim import Optimizer

#: (file, function) of the wrappers looked through: ``torch._disable_dynamo``'s, the step's
#: ``_use_grad_for_differentiable`` and the profiling hook ``Optimizer`` puts on a class's step
#: (which it puts on these classes' own ``step`` too).
KNOWN_WRAPPERS = {("_compile.py", "inner"), ("optimizer.py", "_use_grad"), ("optimizer.py", "wrapper")}


def unwrapped(method: Callable[..., Any]) -> Callable[..., Any] | None:
    """The function beneath ``method``'s known wrappers; None where any wrapper is another one."""
    fn = method
    while hasattr(fn, "__wrapped__"):
        code = getattr(fn, "__code__", None)
        if code is None or (Path(code.co_filename).name, code.co_name) not in KNOWN_WRAPPERS:
            return None
        fn = fn.__wrapped__
    return fn


_ADD_PARAM_GROUP = unwrapped(Optimizer.add_param_group)
_ZERO_GRAD = unwrapped(Optimizer.zero_grad)
_STATE_DICT = unwrapped(Optimizer.state_dict)
_LOAD_STATE_DICT = unwrapped(Optimizer.load_state_dict)


def beneath_profile_hook(step: Callable[..., Any]) -> Callable[..., Any]:
    """A class's ``step`` without the profiling hook the first optimizer of that class puts on it."""
    code = getattr(step, "__code__", None)
    if hasattr(step, "__wrapped__") and code is not None and (Path(code.co_filename).name, code.co_name) == (
            "optimizer.py", "wrapper"):
        return step.__wrapped__  # functools.wraps sets it
    return step


_ADAM_STEP_DECORATED = beneath_profile_hook(torch.optim.Adam.step)  # torch's, dynamo wrapper included
_ADAM_STEP = unwrapped(_ADAM_STEP_DECORATED)


def compiling_possible() -> bool:
    """Whether torch._dynamo is loaded: before it is, nothing in the process can be compiling."""
    return "torch._dynamo" in sys.modules


class _Eager(Optimizer):
    """The five methods, run beneath torch's dynamo wrappers while nothing can be compiling."""

    def add_param_group(self, param_group: dict[str, Any]) -> None:
        if _ADD_PARAM_GROUP is None or compiling_possible():
            return super().add_param_group(param_group)
        return _ADD_PARAM_GROUP(self, param_group)

    def zero_grad(self, set_to_none: bool = True) -> None:
        if _ZERO_GRAD is None or compiling_possible():
            return super().zero_grad(set_to_none)
        return _ZERO_GRAD(self, set_to_none)

    def state_dict(self) -> dict[str, Any]:
        if _STATE_DICT is None or compiling_possible():
            return super().state_dict()
        return _STATE_DICT(self)

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        if _LOAD_STATE_DICT is None or compiling_possible():
            return super().load_state_dict(state_dict)
        return _LOAD_STATE_DICT(self, state_dict)

    def step(self, closure: Callable[[], float] | None = None) -> float | None:  # type: ignore[override]  # torch's overloads
        if _ADAM_STEP is None or compiling_possible():  # torch's step: its class's profiling hook is on this one
            return _ADAM_STEP_DECORATED(self, closure)
        if closure is None and _fused_step(self):
            return None
        with torch.set_grad_enabled(self.defaults["differentiable"]):  # what _use_grad_for_differentiable sets
            return _ADAM_STEP(self, closure)


def _fused_groups(opt: Optimizer) -> list[tuple[dict[str, Any], list[torch.Tensor], list[torch.Tensor]]] | None:
    """Each group with its parameters and their gradients, where every group is one :func:`_fused_step`
    can take; else None."""
    if getattr(opt, "grad_scale", None) is not None or getattr(opt, "found_inf", None) is not None:
        return None  # a GradScaler's: torch's step handles them
    groups = []
    for group in opt.param_groups:
        if (not group["fused"] or group["amsgrad"] or group["differentiable"]
                or any(isinstance(group[k], torch.Tensor) for k in ("lr", "weight_decay", "eps"))
                or any(isinstance(b, torch.Tensor) for b in group["betas"])):
            return None
        params = group["params"]
        if not params:
            continue
        device, dtype = params[0].device, params[0].dtype
        grads = []
        for p in params:
            if p.grad is None or p.grad.is_sparse or p not in opt.state or p.device != device or p.dtype != dtype:
                return None
            grads.append(p.grad)
        groups.append((group, params, grads))
    return groups


def _fused_step(opt: Optimizer) -> bool:
    """torch's fused Adam (AdamW) step, without the per-call Python around its kernel.

    For a fused group whose parameters all have a gradient and a state already (every step after
    the first), of one device and dtype, torch's ``Adam.step`` checks each parameter again, groups
    the tensors by device and dtype and then adds 1 to every step count and calls
    ``torch._fused_adam_`` (``_fused_adamw_``) on them; this makes the same two calls on the same
    lists, so it computes what torch computes, bit for bit (tests/test_startup.py). Returns False,
    having done nothing, wherever torch's step is needed (the first step, a parameter without a
    gradient, amsgrad, a tensor lr, a GradScaler's state, a group not fused).
    """
    groups = _fused_groups(opt)
    if groups is None:
        return False
    with torch.no_grad():
        for group, params, grads in groups:
            states = [opt.state[p] for p in params]
            steps = [s["step"] for s in states]
            torch._foreach_add_(steps, 1)
            fused = torch._fused_adamw_ if group.get("decoupled_weight_decay", False) else torch._fused_adam_
            beta1, beta2 = group["betas"]
            fused(params, grads, [s["exp_avg"] for s in states], [s["exp_avg_sq"] for s in states],
                  [], steps, amsgrad=False, lr=group["lr"], beta1=beta1, beta2=beta2,
                  weight_decay=group["weight_decay"], eps=group["eps"], maximize=group["maximize"],
                  grad_scale=None, found_inf=None)
    return True


class EagerAdam(_Eager, torch.optim.Adam):
    """``torch.optim.Adam`` (coupled L2 weight decay), with no torch._dynamo import."""


class EagerAdamW(_Eager, torch.optim.AdamW):
    """``torch.optim.AdamW`` (decoupled weight decay), with no torch._dynamo import."""
