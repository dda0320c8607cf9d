"""raygate.Env: one raygate episode at a time as a Gymnasium environment.

The world, renderer and oracle are the C++ ones (raygate._core); this file adds Gymnasium's
spaces, seeding and info dictionaries.
"""
from __future__ import annotations

import json
import operator
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core

MODES = ("easy", "medium", "hard")
SPLITS = ("train", "test")
STREAMS = ("train", "mt-eval", "zsl-eval")
ACTIONS = ("turn_left", "turn_right", "forward")


def eval_stream(split: str) -> str:
    """The seed stream `raygate eval` draws its maps from for a split (eval/accuracy.hpp)."""
    return "mt-eval" if split == "train" else "zsl-eval"


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ValueError(f"unknown {name} {value!r} (expected {', '.join(allowed)})")
    return value


def _run_seed(seed: int, what: str = "seed") -> int:
    seed = operator.index(seed)
    if not 0 <= seed < 2**32:
        raise ValueError(f"{what} must be in [0, 2^32), got {seed}")
    return seed


def env_config(width: int, height: int, config: dict | None) -> str:
    """EnvConfig JSON (generator/config.hpp keys) with the frame size on top."""
    c = dict(config or {})
    c["width"], c["height"] = int(width), int(height)
    return json.dumps(c)


def episode_index(options: dict[str, Any] | None) -> int | None:
    """reset()'s one option, {"episode_index": k}: k, or None when not given."""
    options = options or {}
    unknown = set(options) - {"episode_index"}
    if unknown:
        raise ValueError(f"unknown reset option {sorted(unknown)[0]!r} (expected episode_index)")
    return operator.index(options["episode_index"]) if "episode_index" in options else None


def observation_space(width: int, height: int) -> spaces.Dict:
    texts = _core.instructions("train") + _core.instructions("test")
    charset = frozenset("".join(texts))
    return spaces.Dict({
        "image": spaces.Box(0, 255, (height, width, 3), np.uint8),
        "instruction": spaces.Text(max_length=max(map(len, texts)), min_length=1, charset=charset),
        # The instruction's token ids (raygate.vocabulary()), as many as it has words.
        "tokens": spaces.Sequence(spaces.Discrete(len(_core.vocabulary())), stack=True),
    })


class Env(gym.Env):
    """A raygate episode: go to the object the instruction names.

    Episode k after reset(seed=s) is played on the map of episode_seed(stream, s, k), the
    CLI's derivation: stream "train" is `raygate generate`'s, "mt-eval" (split train) and
    "zsl-eval" (split test) are `raygate eval`'s. Actions: 0 turn left, 1 turn right,
    2 forward. Rewards: +1 at the target, -0.2 at a wrong object (both terminate); after
    max_steps (30) actions the episode is truncated.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, mode: str = "easy", split: str = "train", seed: int | None = None, width: int = 300,
                 height: int = 168, stream: str = "train", oracle: str = "direct", config: dict | None = None,
                 render_mode: str | None = None, map_size: int = 0):
        self.mode = _choice("mode", mode, MODES)
        self.split = _choice("split", split, SPLITS)
        self.stream = _choice("stream", stream, STREAMS)
        if render_mode is not None:
            _choice("render_mode", render_mode, tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        self._game = _core.Game(env_config(width, height, config), mode, split, oracle)
        self.width, self.height = self._game.width, self._game.height
        self.observation_space = observation_space(self.width, self.height)
        self.action_space = spaces.Discrete(3)
        self.reward_range = (-0.2, 1.0)
        self._map_size = map_size
        self._run_seed = None if seed is None else _run_seed(seed)
        self._index = 0
        self._done = True

    @property
    def run_seed(self) -> int | None:
        return self._run_seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """seed: the run seed (episodes count from 0 again); options={"episode_index": k}
        plays episode k of the current run seed."""
        super().reset(seed=seed)
        if seed is not None:
            self._run_seed, self._index = _run_seed(seed), 0
        elif self._run_seed is None:
            self._run_seed = int(self.np_random.integers(2**32))
        index = episode_index(options)
        if index is not None:
            self._index = index
        index = self._index
        self._index += 1
        image = self._game.reset(_core.episode_seed(self.stream, self._run_seed, index))
        self._done = False
        info = self._info()
        info["episode_index"] = index
        return self._obs(image), info

    def step(self, action):
        try:
            a = operator.index(action)
        except TypeError:
            raise TypeError(f"action must be an integer 0, 1 or 2, got {action!r}") from None
        image, reward, terminated, truncated = self._game.step(a)
        self._done = terminated or truncated
        return self._obs(image), float(reward), bool(terminated), bool(truncated), self._info()

    def render(self):
        if self.render_mode == "rgb_array":
            return self._game.render_map(self._map_size)
        return None

    def oracle_action(self) -> int:
        """The oracle's action for the current state (what info["oracle_action"] holds)."""
        return self._game.oracle_action()

    def _obs(self, image: np.ndarray) -> dict:
        return {"image": image, "instruction": self._game.instruction, "tokens": self._game.tokens}

    def _info(self) -> dict:
        g = self._game
        info = {"episode_seed": g.episode_seed, "steps": g.steps, "instruction_id": g.instruction_id}
        if self._done:
            info["outcome"] = g.outcome  # "success" | "wrong_object" | "timeout"
        else:
            info["oracle_action"] = g.oracle_action()
        return info
