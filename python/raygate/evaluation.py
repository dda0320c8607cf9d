"""raygate.evaluate: a policy's accuracy on the maps `raygate eval` uses, scored the same way."""
from __future__ import annotations

from collections import Counter

import numpy as np

from . import _core
from .env import MODES, SPLITS, _choice, _run_seed, env_config, eval_stream


def torch_policy(net):
    """A policy from a RaygateNet: batch of observations -> probabilities [B, 3]. A
    RaygateRecurrentNet keeps each row's (h, c) from one call to the next and starts it anew
    where obs["steps"] is 0 (a game's first step), as raygate's learned policy does."""
    import torch
    from .network import frames_to_input

    if getattr(net, "kind", None) != "ga-lstm":
        def policy(obs):
            with torch.no_grad():
                probabilities, _ = net(frames_to_input(obs["image"]), obs["tokens"])
            return probabilities.numpy()
        return policy

    memory = {}

    def recurrent_policy(obs):
        steps = torch.as_tensor(np.asarray(obs["steps"]), dtype=torch.long)
        state = memory.get("state")
        if state is not None and state[0].shape[0] != len(steps):  # another batch of games
            if bool((steps != 0).any()):
                raise ValueError("a recurrent policy must see every step of its games, from their first")
            state = None
        if state is not None:
            fresh = (steps == 0)[:, None]
            state = tuple(torch.where(fresh, torch.zeros_like(s), s) for s in state)
        with torch.no_grad():
            probabilities, _, memory["state"] = net.step(frames_to_input(obs["image"]), obs["tokens"], steps, state)
        return probabilities.numpy()
    return recurrent_policy


def choose(probabilities: np.ndarray, episode_seeds, steps, actions: str) -> np.ndarray:
    """greedy: the first most probable action; sample: the action whose cumulative
    probability first exceeds the coin of (episode seed, step). The CLI's own choice
    (train::choose_action)."""
    return _core.choose_actions(probabilities, np.asarray(episode_seeds, dtype=np.uint64),
                                np.asarray(steps, dtype=np.int64), actions)


def evaluate(policy, mode: str, split: str = "train", episodes: int = 500, seed: int = 0, actions: str = "sample",
             width: int = 300, height: int = 168, batch: int = 64, config: dict | None = None, threads: int = 0):
    """Runs `policy` on episodes 0..episodes-1 of the evaluation stream for (split, seed):
    the maps of `raygate eval --mode MODE --split SPLIT --episodes N --seed SEED`.

    policy: a RaygateNet or RaygateRecurrentNet, or a callable mapping a batch of observations
    {"image": uint8 [B,H,W,3], "instruction": B strings, "tokens": B int arrays, "steps": [B]
    each game's step index (0 at its first)} to probabilities [B, 3]; row i is game i of its
    batch of `batch` games throughout, so a policy with memory can keep it by row.
    actions: "sample" (drawn with the CLI's coin of episode seed and step) or "greedy".
    Returns a dict with raygate eval's keys (accuracy, ci_low, ci_high, episodes,
    mean_length, wrong_object_rate, timeout_rate, mode, split) plus successes,
    wrong_object, timeouts and per-episode lists episode_seeds, outcomes, lengths.
    """
    _choice("mode", mode, MODES), _choice("split", split, SPLITS), _choice("actions", actions, ("greedy", "sample"))
    seed = _run_seed(seed)
    if not 0 < episodes <= _core.max_episodes_per_run:
        raise ValueError(f"episodes must be in 1 .. 2^24, got {episodes}")
    if not callable(policy):
        raise TypeError("policy must be a RaygateNet or a callable from observations to probabilities")
    if hasattr(policy, "state_dict"):
        policy = torch_policy(policy)
    cfg = env_config(width, height, config)
    stream = eval_stream(split)
    seeds, outcomes, lengths = [], [], []
    for first in range(0, episodes, batch):
        n = min(batch, episodes - first)
        games = _core.Games(n, cfg, mode, split, "direct", stream, threads)
        out = games.reset(seed, first)
        done = np.zeros(n, dtype=bool)
        result = [None] * n
        while not done.all():
            obs = {"image": out["image"], "instruction": out["instruction"], "tokens": out["tokens"],
                   "steps": out["steps"]}
            probabilities = np.asarray(policy(obs))
            if probabilities.shape != (n, 3):
                raise ValueError(f"policy returned shape {probabilities.shape}, expected ({n}, 3)")
            chosen = choose(probabilities, out["episode_seed"], out["steps"], actions)
            chosen[done] = 0  # a finished game starts anew in the next step; its result is kept
            out = games.step(chosen)
            for i in np.flatnonzero(out["has_outcome"] & ~done):
                result[i] = (int(out["episode_seed"][i]), out["outcome"][i], int(out["steps"][i]))
            done |= out["has_outcome"]
        for s, o, l in result:
            seeds.append(s), outcomes.append(o), lengths.append(l)
    counts = Counter(outcomes)
    low, high = _core.wilson_interval(counts["success"], episodes)
    return {
        "accuracy": counts["success"] / episodes, "ci_low": low, "ci_high": high, "episodes": episodes,
        "mean_length": float(np.mean(lengths)), "wrong_object_rate": counts["wrong_object"] / episodes,
        "timeout_rate": counts["timeout"] / episodes, "mode": mode, "split": split,
        "successes": counts["success"], "wrong_object": counts["wrong_object"], "timeouts": counts["timeout"],
        "episode_seeds": seeds, "outcomes": outcomes, "lengths": lengths,
    }
