"""raygate.VecEnv: N raygate episodes stepped at once in C++ threads (the GIL released)."""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .env import MODES, SPLITS, STREAMS, _choice, _run_seed, env_config, episode_index, observation_space


class VecEnv(VectorEnv):
    """num_envs raygate episodes in lockstep, as one gymnasium.vector.VectorEnv.

    Autoreset is Gymnasium's next-step mode (metadata["autoreset_mode"]): the step after a
    sub-environment terminated or truncated ignores its action, starts its next episode and
    returns that episode's first observation with reward 0. Episode indices of the run seed
    are handed out in order: reset gives sub-environment i episode i, each later episode
    takes the next unused index (in sub-environment order within a step), so the maps do not
    depend on thread timing. infos holds arrays: oracle_action (-1 where the episode has
    ended), episode_seed, steps, instruction_id, and outcome with its mask _outcome.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int, mode: str = "easy", split: str = "train", seed: int | None = None,
                 width: int = 300, height: int = 168, stream: str = "train", oracle: str = "direct",
                 config: dict | None = None, threads: int = 0):
        _choice("mode", mode, MODES), _choice("split", split, SPLITS), _choice("stream", stream, STREAMS)
        self.mode, self.split, self.stream = mode, split, stream
        self._games = _core.Games(int(num_envs), env_config(width, height, config), mode, split, oracle, stream,
                                  int(threads))
        self.num_envs = self._games.num_envs
        self.single_observation_space = observation_space(self._games.width, self._games.height)
        self.single_action_space = spaces.Discrete(3)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._run_seed = None if seed is None else _run_seed(seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """seed: the run seed; options={"episode_index": k}: sub-environment i starts episode k + i."""
        if seed is not None:
            self._run_seed = _run_seed(seed)
        elif self._run_seed is None:
            self._run_seed = int(np.random.SeedSequence().generate_state(1)[0])
        out = self._games.reset(self._run_seed, episode_index(options) or 0)
        return self._obs(out), self._infos(out)

    def step(self, actions):
        out = self._games.step(np.asarray(actions))
        return self._obs(out), out["reward"], out["terminated"], out["truncated"], self._infos(out)

    @staticmethod
    def _obs(out: dict) -> dict:
        return {"image": out["image"], "instruction": out["instruction"], "tokens": out["tokens"]}

    @staticmethod
    def _infos(out: dict) -> dict:
        infos = {k: out[k] for k in ("oracle_action", "episode_seed", "steps", "instruction_id")}
        n = len(out["reward"])
        infos.update({f"_{k}": np.ones(n, dtype=bool) for k in list(infos)})
        infos["outcome"] = np.array(out["outcome"], dtype=object)
        infos["_outcome"] = out["has_outcome"]
        return infos
