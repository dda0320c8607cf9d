"""raygate.export_minari: a raygate dataset folder as a Minari dataset (docs/python.md).

Each recorded episode is replayed in raygate.Env from its map seed, so the dataset gets the
final observation and the rewards the shards do not hold; every replayed frame must equal
the recorded one. Observations are stored as MinariObservation gives them: the image
channels-first (a [3, H, W] Box is no image to Minari, so it is kept as it is instead of
JPEG-compressed) and the tokens padded with -1. The environment spec names raygate's
Gymnasium id with that wrapper, so recover_environment() gives the same observation space.
"""
from __future__ import annotations

import json
import os
import shutil
import sys

import gymnasium as gym
import h5py
import numpy as np
from gymnasium import spaces

from . import _core
from .env import STREAMS, eval_stream, observation_space as env_observation_space

# A replay buffers this many episodes before handing them to Minari, so memory stays small.
_EPISODES_PER_WRITE = 64


def _longest_instruction() -> int:
    return max(len(s.split()) for s in _core.instructions("train") + _core.instructions("test"))


class MinariObservation(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """raygate.Env's observations in a form Minari stores exactly: image uint8 [3, H, W],
    instruction as it is, tokens int64 [L] padded with -1 (L: the longest instruction)."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ObservationWrapper.__init__(self, env)
        inner = env_observation_space(env.unwrapped.width, env.unwrapped.height)
        height, width, _ = inner["image"].shape
        self._length = _longest_instruction()
        self.observation_space = spaces.Dict({
            "image": spaces.Box(0, 255, (3, height, width), np.uint8),
            "instruction": inner["instruction"],
            "tokens": spaces.Box(-1, len(_core.vocabulary()) - 1, (self._length,), np.int64),
        })

    def observation(self, obs: dict) -> dict:
        tokens = np.full(self._length, -1, np.int64)
        tokens[:len(obs["tokens"])] = obs["tokens"]
        return {"image": np.ascontiguousarray(obs["image"].transpose(2, 0, 1)), "instruction": obs["instruction"],
                "tokens": tokens}


def _world_of(dataset) -> dict:
    """The Env keyword arguments every shard of the dataset was recorded with."""
    worlds = {}
    for shard in dataset.shards:
        with h5py.File(shard, "r") as f:
            config = json.loads(f.attrs["config"])
        try:
            gen, env = config["generation"], dict(config["env"])
            worlds[shard] = {"mode": gen["mode"], "split": gen["split"], "stream": gen["seed_stream"],
                             "oracle": gen["oracle"].removeprefix("oracle-"), "width": env.pop("width"),
                             "height": env.pop("height"), "config": env}
        except KeyError as e:
            raise ValueError(f"{shard}: its config attribute has no {e.args[0]!r}") from None
    first = next(iter(worlds.values()))
    for shard, world in worlds.items():
        if world != first:
            differs = sorted(k for k in first if world[k] != first[k])[0]
            raise ValueError(f"{shard}: recorded with another {differs} ({world[differs]!r}) than "
                             f"{dataset.shards[0]} ({first[differs]!r}); a Minari dataset holds one environment")
    if first["stream"] not in STREAMS:
        raise ValueError(f"{dataset.shards[0]}: unknown seed stream {first['stream']!r}")
    return first


def _replay(env: gym.Env, dataset, number: int):
    """Episode `number` of the dataset played again in env, as a Minari EpisodeBuffer."""
    from minari.data_collector import EpisodeBuffer
    ep = dataset.episodes[number]
    _, run_seed, index = _core.episode_seed_parts(ep.seed)
    options = {"episode_index": index}
    obs, info = env.reset(seed=run_seed, options=options)
    if info["episode_seed"] != ep.seed or obs["instruction"] != ep.instruction:
        raise ValueError(f"{ep.shard}: episode {ep.row} (map seed {ep.seed}) is another map in this raygate")
    steps = range(ep.first_step, ep.first_step + ep.length)
    actions = dataset.actions[steps.start:steps.stop]
    observations, rewards, terminations, truncations = [obs], [], [], []
    for t, step in enumerate(steps):
        if not np.array_equal(obs["image"], dataset.frame(step).transpose(2, 0, 1)):
            raise ValueError(f"{ep.shard}: episode {ep.row} step {t}: the replayed frame differs from the recorded one")
        obs, reward, terminated, truncated, info = env.step(int(actions[t]))
        observations.append(obs)
        rewards.append(reward)
        terminations.append(terminated)
        truncations.append(truncated)
        if (terminated or truncated) != (t == ep.length - 1):
            raise ValueError(f"{ep.shard}: episode {ep.row} ends at step {t + 1} when replayed, "
                             f"recorded with {ep.length}")
    if info["outcome"] != ep.outcome:
        raise ValueError(f"{ep.shard}: episode {ep.row} replays to {info['outcome']}, recorded {ep.outcome}")
    # Infos, one per observation: the oracle's label and who acted at that state; the final
    # state has neither (-1).
    oracle = np.append(dataset.oracle_actions[steps.start:steps.stop], -1)
    actor = np.append(dataset.actors[steps.start:steps.stop], -1)
    stacked = {key: np.stack([o[key] for o in observations]) for key in ("image", "tokens")}
    stacked["instruction"] = [o["instruction"] for o in observations]
    return EpisodeBuffer(id=number, seed=run_seed, options=options, observations=stacked,
                         actions=actions.astype(np.int64), rewards=rewards, terminations=terminations,
                         truncations=truncations,
                         infos={"oracle_action": oracle, "actor": actor,
                                "episode_seed": np.full(ep.length + 1, ep.seed, np.uint64)})


def export_minari(data: str | os.PathLike, dataset_id: str, *, author: str | None = None,
                  author_email: str | None = None, description: str | None = None):
    """Writes the shards of `data` (a dataset folder or one shard) as the Minari dataset
    `dataset_id` under Minari's datasets folder (MINARI_DATASETS_PATH, else ~/.minari) and
    returns it as minari.MinariDataset (Minari warns when author and author_email are not
    given). Every shard must come from one environment (mode, split, seed stream, oracle,
    frame size, world settings). An id that exists is refused; if the export fails, nothing
    of it is left."""
    import minari
    from minari.storage.datasets_root_dir import get_dataset_path
    from .dataset import Dataset

    dataset = Dataset(data)
    world = _world_of(dataset)
    path = get_dataset_path(dataset_id)
    if os.path.exists(path):
        raise ValueError(f"a Minari dataset {dataset_id!r} exists already ({path})")
    env_id = f"raygate/Navigate-{world['mode']}-v0"
    env = MinariObservation(gym.make(env_id, **world))
    # recover_environment(eval_env=True): the maps `raygate eval` scores this split on.
    eval_env = MinariObservation(gym.make(env_id, **{**world, "stream": eval_stream(world["split"])}))
    try:
        out = None
        for start in range(0, len(dataset.episodes), _EPISODES_PER_WRITE):
            buffers = [_replay(env, dataset, n)
                       for n in range(start, min(start + _EPISODES_PER_WRITE, len(dataset.episodes)))]
            if out is None:
                out = minari.create_dataset_from_buffers(
                    dataset_id, buffers, env=env, eval_env=eval_env,
                    algorithm_name="raygate oracle / DAgger demonstrations", author=author,
                    author_email=author_email,
                    description=description or f"raygate demonstrations from {os.fspath(data)}",
                    data_format="hdf5")
            else:
                out.update_dataset_from_buffer(buffers)
        if out is None:
            raise ValueError(f"{os.fspath(data)}: the dataset holds no episode")
        return out
    except BaseException:
        shutil.rmtree(path, ignore_errors=True)  # it did not exist before: all of it is this export's
        raise
    finally:
        env.close()
        eval_env.close()


def main(argv: list[str] | None = None) -> int:
    import argparse
    p = argparse.ArgumentParser(prog="python -m raygate.minari_export",
                                description="Write a raygate dataset folder as a Minari dataset.")
    p.add_argument("data", help="dataset folder (or one shard) written by raygate generate or dagger")
    p.add_argument("dataset_id", help="Minari dataset id, e.g. raygate/easy-oracle-v0")
    p.add_argument("--author")
    p.add_argument("--author-email")
    p.add_argument("--description")
    a = p.parse_args(argv)
    try:
        out = export_minari(a.data, a.dataset_id, author=a.author, author_email=a.author_email,
                            description=a.description)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"wrote Minari dataset {a.dataset_id}: {out.total_episodes} episodes, {out.total_steps} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
