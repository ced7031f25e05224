"""``hx-watch RUN_ID``: roll out a logged policy in its env, deterministically, and say what it does.

The run's own ``config.yaml`` artifact rebuilds its env (``env.id`` and its keyword arguments) and
the env's exploration metric; the policy is the run's ``task_policy.zip`` (a transfer) or
``policy.zip`` (an exploration run), loaded with SB3's ``SAC.load`` (``hx.sb3.sac_agent.load_sac``).
Each episode prints its return and the metric's final values; ``--video PATH`` records the episodes
as one mp4 (gymnasium's RecordVideo, which needs moviepy: ``pip install 'hx[video]'``).

    hx-watch 3f2a... --episodes 3 --uri sqlite:///$PWD/mlflow.db --video acrobot.mp4
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

POLICIES = ("task_policy.zip", "policy.zip")  # a transfer's task agent first, else the exploration policy


class Refused(Exception):
    """What hx-watch cannot do with the run it was given, said in one line."""


def _artifacts(client, run_id: str, into: Path) -> tuple[Path, Path]:
    names = {a.path for a in client.list_artifacts(run_id)}
    if "config.yaml" not in names:
        raise Refused(f"run {run_id} has no config.yaml artifact (not a run of hx-run)")
    policy = next((n for n in POLICIES if n in names), None)
    if policy is None:
        raise Refused(f"run {run_id} logged no policy ({' or '.join(POLICIES)}): its exploration policy is not a "
                      "trained agent (MCTS on the chain, random actions)")
    config = Path(client.download_artifacts(run_id, "config.yaml", str(into)))
    return config, Path(client.download_artifacts(run_id, policy, str(into)))


def watch(run_id: str, uri: str, episodes: int = 3, video: Path | None = None, seed: int | None = None) -> list[dict]:
    """Roll out run ``run_id``'s policy for ``episodes`` episodes; one dict per episode (return,
    steps and the env metric's values)."""
    import os

    import gymnasium as gym
    from hydra.utils import instantiate
    from mlflow.tracking import MlflowClient
    from omegaconf import OmegaConf

    import hx.envs  # noqa: F401 - registers hx/<Name>-v0
    from hx.core.config import env_kwargs, is_set
    from hx.sb3.sac_agent import load_sac

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")  # two small files: no bars
    if video is not None:
        from hx.experiments.video import offscreen

        offscreen()  # no display needed, and no XDG_RUNTIME_DIR message from pygame
    client = MlflowClient(tracking_uri=uri)
    try:
        client.get_run(run_id)
    except Exception:  # any lookup failure: no such run here
        raise Refused(f"no run {run_id!r} in the store at {uri}") from None
    with tempfile.TemporaryDirectory() as tmp:
        config, policy_zip = _artifacts(client, run_id, Path(tmp))
        cfg = OmegaConf.load(config)
        agent = load_sac(policy_zip, device="cpu")
        render: dict[str, Any] = {"render_mode": "rgb_array"} if video else {}
        env = gym.make(cfg.env.id, **env_kwargs(cfg.env), **render)
        if video is not None:
            env = gym.wrappers.RecordVideo(env, str(Path(tmp) / "video"), episode_trigger=lambda _: True,
                                           name_prefix="watch", disable_logger=True)
        start = int(cfg.seed if seed is None else seed) + 30000  # away from the run's own episode seeds
        results = []
        for episode in range(episodes):
            metric = instantiate(cfg.env.metric) if is_set(cfg.env.get("metric")) else None
            obs, _ = env.reset(seed=start + episode)
            total, steps, done = 0.0, 0, False
            while not done:
                if metric is not None:
                    metric.update(obs)
                action, _ = agent.predict(obs, deterministic=True)
                obs, reward, terminated, truncated, _ = env.step(action)
                total, steps, done = total + float(reward), steps + 1, terminated or truncated
            if metric is not None:
                metric.update(obs)
            results.append({"episode": episode, "return": total, "steps": steps,
                            **(metric.values() if metric is not None else {})})
        env.close()
        if video is not None:
            clips = sorted((Path(tmp) / "video").glob("*.mp4"))
            if not clips:
                raise Refused("the env recorded no video frames")
            _join(clips, video)
    return results


def _join(clips: list[Path], out: Path) -> None:
    """The episodes' mp4 files as one, at ``out``."""
    import shutil

    out.parent.mkdir(parents=True, exist_ok=True)
    if len(clips) == 1:
        shutil.copyfile(clips[0], out)
        return
    from moviepy import VideoFileClip, concatenate_videoclips

    joined = concatenate_videoclips([VideoFileClip(str(c)) for c in clips])
    joined.write_videofile(str(out), logger=None)


def main(argv: Sequence[str] | None = None) -> int:
    top = argparse.ArgumentParser(prog="hx-watch", description=__doc__.split("\n\n")[0][len("``hx-watch RUN_ID``: "):],
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    top.add_argument("run_id", metavar="RUN_ID", help="an exploration or transfer run's MLflow id")
    top.add_argument("--uri", help="MLflow tracking URI (default: $MLFLOW_TRACKING_URI, else ./mlflow.db)")
    top.add_argument("--episodes", type=int, default=3, help="episodes to roll out (default 3)")
    top.add_argument("--seed", type=int, help="first episode's seed offset (default: the run's seed)")
    top.add_argument("--video", metavar="PATH", type=Path, help="record the episodes as one mp4 at PATH")
    args = top.parse_args(argv)

    from hx.store.tracking import resolve_uri

    uri = resolve_uri(args.uri, Path.cwd())  # else $MLFLOW_TRACKING_URI, else ./mlflow.db
    try:
        results = watch(args.run_id, uri, args.episodes, args.video, args.seed)
    except Refused as err:
        print(f"hx-watch: {err}", file=sys.stderr)
        return 1
    for r in results:
        extra = ", ".join(f"{k} {v:.4g}" for k, v in r.items() if k not in ("episode", "return", "steps"))
        print(f"[hx] episode {r['episode']}: return {r['return']:.4g} in {r['steps']} steps; {extra}")
    if args.video is not None:
        print(f"[hx] video of {len(results)} episodes saved to {args.video}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
