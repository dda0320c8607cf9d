"""raygate.Dataset: the shards of a dataset folder (docs/dataset.md) as a PyTorch map-style
dataset of steps, frames decompressed only when asked for (one HDF5 chunk per frame)."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass

import h5py
import numpy as np
import torch

SCHEMA_VERSION = 1


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def _joined(parts: list) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0, np.int64)


@dataclass(frozen=True)
class Episode:
    """One recorded episode: its map seed, instruction and where its steps are."""
    shard: str
    row: int
    seed: int
    mode: str
    split: str
    instruction: str
    tokens: np.ndarray  # int64 token ids (no padding)
    outcome: str
    length: int
    first_step: int  # global index of its first step in the Dataset


def _check_shard(path: str, f: h5py.File) -> None:
    if _text(f.attrs.get("format", b"")) != "raygate-shard":
        raise ValueError(f"{path}: not a raygate shard (no format attribute 'raygate-shard')")
    version = int(f.attrs["schema_version"])
    if version > SCHEMA_VERSION:
        raise ValueError(f"{path}: written by a newer raygate (schema {version} > {SCHEMA_VERSION})")


class Dataset(torch.utils.data.Dataset):
    """Every *.h5 shard of `path` (a folder, or one shard), in name order.

    len(ds) is the number of recorded states; ds[i] is (image, tokens, oracle_action):
    image a uint8 torch tensor [H, W, 3] (as stored; permute for a network), tokens an int64
    tensor padded with -1 to the longest instruction of the dataset, oracle_action an int64
    scalar tensor. ds.episodes lists the episodes; ds.oracle_actions, ds.actions and
    ds.actors hold every step's label, the action taken and who took it (0 the oracle, 1 a
    DAgger learner). Works with DataLoader(num_workers=...): each worker process opens its
    own file handles.
    """

    def __init__(self, path: str | os.PathLike):
        path = os.fspath(path)
        if os.path.isdir(path):
            shards = sorted(os.path.join(path, n) for n in os.listdir(path) if n.endswith(".h5"))
            if not shards:
                raise ValueError(f"{path}: not a raygate dataset (no *.h5 shard in the folder)")
        elif os.path.isfile(path):
            shards = [path]
        else:
            raise ValueError(f"{path}: no such dataset folder or shard")
        self.shards = shards
        self.episodes: list[Episode] = []
        oracle_actions, actions, actors, offsets = [], [], [], [0]
        self.height = self.width = None
        longest = 0
        for s in shards:
            try:
                f = h5py.File(s, "r")
            except OSError as e:
                raise ValueError(f"{s}: not a raygate shard ({e})") from None
            with f:
                _check_shard(s, f)
                h, w = int(f.attrs["height"]), int(f.attrs["width"])
                if self.height is None:
                    self.height, self.width = h, w
                elif (h, w) != (self.height, self.width):
                    raise ValueError(f"{s}: frames of {h}x{w}, the dataset's are {self.height}x{self.width}")
                e = f["episodes"]
                tokens, lengths = e["tokens"][:], e["length"][:]
                first = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
                for r in range(len(lengths)):
                    t = tokens[r][tokens[r] >= 0].astype(np.int64)
                    longest = max(longest, len(t))
                    self.episodes.append(Episode(
                        shard=s, row=r, seed=int(e["seed"][r]), mode=_text(e["mode"][r]), split=_text(e["split"][r]),
                        instruction=_text(e["instruction"][r]), tokens=t, outcome=_text(e["outcome"][r]),
                        length=int(lengths[r]), first_step=offsets[-1] + int(first[r])))
                oracle_actions.append(f["oracle_action"][:].astype(np.int64))
                actions.append(f["action"][:].astype(np.int64))
                actors.append(f["actor"][:].astype(np.int64))
                episode_rows = f["episode"][:]
                offsets.append(offsets[-1] + len(episode_rows))
                self.vocabulary = json.loads(_text(f.attrs["vocabulary"])) if "vocabulary" in f.attrs else None
        self.oracle_actions, self.actions, self.actors = _joined(oracle_actions), _joined(actions), _joined(actors)
        self._offsets = np.asarray(offsets, dtype=np.int64)
        # Per step: the episode it belongs to (global episode number).
        self.step_episode = np.repeat(np.arange(len(self.episodes)), [ep.length for ep in self.episodes])
        self._padded_tokens = np.full((len(self.episodes), max(longest, 1)), -1, dtype=np.int64)
        for i, ep in enumerate(self.episodes):
            self._padded_tokens[i, :len(ep.tokens)] = ep.tokens
        self._files: dict[str, h5py.File] = {}
        self._pid = None

    def __len__(self) -> int:
        return int(self._offsets[-1])

    def _frames(self, shard_index: int):
        if self._pid != os.getpid():  # a DataLoader worker: h5py handles are not shared across fork
            self._files, self._pid = {}, os.getpid()
        s = self.shards[shard_index]
        if s not in self._files:
            self._files[s] = h5py.File(s, "r")
        return self._files[s]["frames"]

    def frame(self, i: int) -> np.ndarray:
        """Step i's frame, uint8 [H, W, 3] (decompresses that one chunk)."""
        i = self._index(i)
        shard = int(np.searchsorted(self._offsets, i, side="right") - 1)
        return self._frames(shard)[i - self._offsets[shard]]

    def _index(self, i: int) -> int:
        n = len(self)
        i = int(i)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"step {i} out of range for a dataset of {n} steps")
        return i

    def __getitem__(self, i: int):
        i = self._index(i)
        return (torch.from_numpy(self.frame(i)), torch.from_numpy(self._padded_tokens[self.step_episode[i]]),
                torch.tensor(self.oracle_actions[i]))

    def __getstate__(self):  # DataLoader workers re-open the files
        state = dict(self.__dict__)
        state["_files"], state["_pid"] = {}, None
        return state
