"""The chain probe: how much spread a model keeps off its data after fitting it.

The chain's model (E=5 MLPs of 4 x 256 tanh, one-hot next states, the chain recipe's fit: AdamW lr
1e-3, weight decay 1e-6, batch 64) is fitted for ``--steps`` minibatch steps on 300 fixed
transitions of states 0-19 of the 40-state chain (both actions), then ``--samples`` models are
drawn (a static ensemble has its 5). Printed per model variant: the variance of the predictions
across models, summed over the 40 output dims, averaged over the 40 visited and the 40 unvisited
(state, action) inputs, their ratio, the mean prediction of the true next state on the visited
inputs (how well the data is fitted) and the wall time of the fit.

    python -m benchmarks.generator_probe                       # every variant below
    python -m benchmarks.generator_probe --only functional_pointwise functional_exact --steps 200
    python -m benchmarks.generator_probe --env acrobot          # the continuous probe

``--env acrobot`` (or any continuous env) probes the models as ``scale=small`` builds them for it
(``hx-run env=<env> method=ours scale=small <variant overrides>``; ``--scale paper`` for the
published sizes): fitted on 2000 transitions of uniformly random actions (their fit schedule's steps
once per 50 transitions, as in a run; a schedule that refits from scratch, as ``scale=paper``'s
does, is fitted once on all 2000, which is its last refit and all that a run's model then holds), the
spread (variance across models of the normalized predictions, summed over outputs) is measured on
500 held-out transitions of the same random policy ("near") and on 500 inputs far from the data:
each a data input pushed, in the normalized input space, by 2 data-ranges along one random
coordinate direction ("far"); with the held-out MSE of the models' mean prediction (normalized
targets: how well the data is fitted).

docs/results.md ("The generator's SVGD variants on the chain") holds the last measured table.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from hx.envs.chain import ChainEnv
from hx.models.ensemble import Ensemble
from hx.models.generator import Generator

CHAIN_MODEL = dict(ensemble_size=5, hidden_sizes=[256, 256, 256, 256], activation="tanh",
                   target="next_state", normalize=False, lr=1e-3, weight_decay=1e-6,
                   decoupled_weight_decay=True)
VARIANTS: dict[str, tuple[type, dict]] = {
    "ensemble": (Ensemble, {}),
    "amortized": (Generator, dict(prior_points="none", repulsion=1e-3)),
    "amortized_domain": (Generator, dict(prior_points="domain")),
    "paired": (Generator, dict(svgd="paired", repulsion=1e-3)),
    "paired_repel": (Generator, dict(svgd="paired_repel", repulsion=1e-3)),
    "functional_joint": (Generator, dict(svgd="functional", measurement="domain", repulsion=1.0)),
    "functional_pointwise": (Generator, dict(svgd="functional", measurement="domain", repulsion=1.0,
                                             kernel="pointwise")),
    "functional_exact": (Generator, dict(svgd="functional", measurement="domain", repulsion=1.0,
                                         kernel="pointwise", likelihood="domain")),
}


def chain_data(n_states: int = 40, visited: int = 20, n: int = 300, seed: int = 0):
    """Fixed transitions of states ``< visited`` and every (state, action) input of the chain."""
    env = ChainEnv(n_states=n_states, layout_seed=0)
    table = torch.as_tensor(env.transition_table(), dtype=torch.long)  # (S, A) next state
    eye, acts = torch.eye(n_states), torch.eye(2)
    g = torch.Generator().manual_seed(seed)
    s = torch.randint(0, visited, (n,), generator=g)
    a = torch.randint(0, 2, (n,), generator=g)
    all_s = torch.arange(n_states).repeat_interleave(2)
    all_a = torch.arange(2).repeat(n_states)
    return (eye[s], acts[a], eye[table[s, a]]), (eye[all_s], acts[all_a], table[all_s, all_a], all_s < visited)


def shipped_chain_generator(device: torch.device):
    """``env=chain method=ours``'s model as the config tree builds it, given the chain's input domain,
    and ``chain_data``'s fixed transitions (obs, act, next_obs) on ``device``."""
    from benchmarks.builders import build_model, compose_config

    cfg = compose_config(["env=chain", "method=ours"])
    (obs, act, nxt), (all_obs, all_act, _, _) = chain_data(int(cfg.env.n_states))
    model = build_model(cfg, obs.shape[1], act.shape[1], device)
    model.set_input_domain(all_obs.to(device), all_act.to(device))
    return model, [t.to(device) for t in (obs, act, nxt)]


def probe(cls: type, kwargs: dict, *, steps: int, samples: int, seed: int = 0) -> dict:
    (obs, act, nxt), (all_obs, all_act, all_next, seen) = chain_data()
    torch.manual_seed(seed)
    model = cls(obs_dim=obs.shape[1], act_dim=2, fit={"steps": steps, "batch_size": 64}, **CHAIN_MODEL, **kwargs)
    model.set_input_domain(all_obs, all_act)
    start = time.perf_counter()
    model.fit(obs, act, nxt)
    wall = time.perf_counter() - start
    with torch.no_grad():
        drawn = model.sample(samples) if isinstance(model, Generator) else model.sample()
        pred = drawn.predict(all_obs, all_act).mean  # (m, 80, 40)
    var = pred.var(0).sum(-1)  # (80,)
    hit = pred.mean(0)[torch.arange(len(all_next)), all_next]  # (80,) mean prob of the true next state
    return {"visited": float(var[seen].mean()), "unvisited": float(var[~seen].mean()),
            "ratio": float(var[~seen].mean() / var[seen].mean().clamp_min(1e-12)),
            "fit": float(hit[seen].mean()), "wall_s": wall}


CONTINUOUS: dict[str, list[str]] = {
    "ensemble": ["method=disagreement"],
    "amortized": ["method=ours"],
    "paired": ["method=ours", "model.svgd=paired"],  # the authors' sign: the kernel term attracts
    "paired_repel": ["method=ours", "model.svgd=paired_repel"],
    "shared_z": ["method=ours", "model.z_sharing=shared"],
    "authors": ["method=ours", "model=generator_authors"],  # docs/generator_authors.md
    "authors_repel": ["method=ours", "model=generator_authors", "model.svgd=paired_repel"],
    "functional_joint_box": ["method=ours", "model.svgd=functional", "model.repulsion=1.0", "model.measurement=box"],
    "functional_pointwise_box": ["method=ours", "model.svgd=functional", "model.repulsion=1.0",
                                 "model.measurement=box", "model.kernel=pointwise"],
}


def continuous_probe(env_name: str, overrides: list[str], *, samples: int, seed: int = 0,
                     n_train: int = 2000, n_test: int = 500, scale: str = "small") -> dict:
    from benchmarks.builders import build_model, compose_config, make_env

    cfg = compose_config([f"env={env_name}", f"scale={scale}", f"seed={seed}", *overrides])
    env = make_env(cfg)
    env.action_space.seed(seed)
    rows, (obs, _) = [], env.reset(seed=seed)
    for _ in range(n_train + n_test):
        act = env.action_space.sample()
        nxt, _, term, trunc, _ = env.step(act)
        rows.append((obs, act, nxt))
        obs = env.reset()[0] if term or trunc else nxt
    o, a, n = (torch.as_tensor(np.array(col), dtype=torch.float32) for col in zip(*rows, strict=True))
    torch.manual_seed(seed)
    model = build_model(cfg, o.shape[1], a.shape[1], torch.device("cpu"))
    every = n_train if model.schedule.from_scratch else 50  # from scratch: only the last refit counts
    start = time.perf_counter()
    for end in range(every, n_train + 1, every):
        model.fit(o[:end], a[:end], n[:end])
    wall = time.perf_counter() - start
    x_test = model.input_norm.normalize(torch.cat([o[n_train:], a[n_train:]], 1))  # (T, in)
    x_data = model.input_norm.normalize(torch.cat([o[:n_train], a[:n_train]], 1))
    width = x_data.max(0).values - x_data.min(0).values  # (in,)
    g = torch.Generator().manual_seed(seed + 1)
    axis = torch.randint(0, x_test.shape[1], (x_test.shape[0],), generator=g)
    sign = torch.randint(0, 2, (x_test.shape[0],), generator=g) * 2.0 - 1.0
    x_far = x_test.clone()
    x_far[torch.arange(len(axis)), axis] += sign * 2.0 * width[axis]
    with torch.no_grad():
        drawn = model.sample(samples) if isinstance(model, Generator) else model.sample()
        near = drawn.predict_normalized(x_test)[0].var(0).sum(-1).mean()
        far = drawn.predict_normalized(x_far)[0].var(0).sum(-1).mean()
    mse = model.evaluate(o[n_train:], a[n_train:], n[n_train:])  # after the spreads: their draws stay the same
    return {"near": float(near), "far": float(far), "ratio": float(far / near.clamp_min(1e-12)), "mse": mse,
            "wall_s": wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("--env", default="chain", help="chain, or a continuous env (acrobot, antmaze, ...)")
    parser.add_argument("--scale", default="small", help="continuous envs: the scale preset of the models")
    args = parser.parse_args()
    if args.env != "chain":
        print(f"continuous probe on {args.env} (scale={args.scale} models), {args.samples} models drawn, "
              f"seed {args.seed}")
        print("| variant | near (held-out, same policy) | far (2 ranges out) | far / near | held-out MSE "
              "| fit wall s |")
        print("|---|---|---|---|---|---|")
        for name in args.only or CONTINUOUS:
            r = continuous_probe(args.env, CONTINUOUS[name], samples=args.samples, seed=args.seed, scale=args.scale)
            print(f"| {name} | {r['near']:.4f} | {r['far']:.4f} | {r['ratio']:.1f} | {r['mse']:.4f} "
                  f"| {r['wall_s']:.0f} |", flush=True)
        return
    print(f"chain probe: {args.steps} fit steps, {args.samples} models drawn, seed {args.seed}")
    print("| variant | visited | unvisited | unvisited / visited | fit on visited | fit wall s |")
    print("|---|---|---|---|---|---|")
    for name in args.only or VARIANTS:
        cls, kwargs = VARIANTS[name]
        r = probe(cls, kwargs, steps=args.steps, samples=args.samples, seed=args.seed)
        print(
            f"| {name} | {r['visited']:.4f} | {r['unvisited']:.4f} | {r['ratio']:.1f} | {r['fit']:.3f} "
            f"| {r['wall_s']:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
