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

docs/results.md ("The generator's SVGD variants on the chain") holds the last measured table.
"""
from __future__ import annotations

import argparse
import time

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", nargs="*", choices=sorted(VARIANTS), default=None)
    args = parser.parse_args()
    print(f"chain probe: {args.steps} fit steps, {args.samples} models drawn, seed {args.seed}")
    print("| variant | visited | unvisited | unvisited / visited | fit on visited | fit wall s |")
    print("|---|---|---|---|---|---|")
    for name in args.only or VARIANTS:
        cls, kwargs = VARIANTS[name]
        r = probe(cls, kwargs, steps=args.steps, samples=args.samples, seed=args.seed)
        print(f"| {name} | {r['visited']:.4f} | {r['unvisited']:.4f} | {r['ratio']:.1f} | {r['fit']:.3f} "
              f"| {r['wall_s']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
