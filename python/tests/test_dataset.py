"""raygate.Dataset over shards that `raygate generate` wrote: the frames and labels are the
ones raygate.Env shows for the same maps, and a DataLoader with workers reads them."""
import subprocess

import numpy as np
import pytest
import torch

import raygate


@pytest.fixture(scope="module")
def shards(raygate_binary, tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    for seed in (1, 2):
        subprocess.run([raygate_binary, "generate", "--mode", "medium", "--episodes", "3", "--seed", str(seed),
                        "--out", str(out), "--width", "64", "--height", "36", "--threads", "1", "--quiet"],
                       check=True, capture_output=True)
    return out


def test_dataset_steps_are_the_env_states_with_the_oracle_labels(shards):
    ds = raygate.Dataset(shards)
    assert len(ds.shards) == 2 and len(ds.episodes) == 6
    assert len(ds) == sum(ep.length for ep in ds.episodes)
    env = raygate.Env(mode="medium", width=64, height=36)
    for ep in ds.episodes:
        stream, run_seed, index = raygate.episode_seed_parts(ep.seed)
        assert stream == "train"
        obs, info = env.reset(seed=run_seed, options={"episode_index": index})
        assert info["episode_seed"] == ep.seed and obs["instruction"] == ep.instruction
        np.testing.assert_array_equal(obs["tokens"], ep.tokens)
        for t in range(ep.length):
            image, tokens, action = ds[ep.first_step + t]
            np.testing.assert_array_equal(image.numpy(), obs["image"])
            assert action.item() == info["oracle_action"]
            assert tokens[: len(ep.tokens)].tolist() == ep.tokens.tolist() and (tokens[len(ep.tokens):] == -1).all()
            obs, _, terminated, truncated, info = env.step(info["oracle_action"])
        assert terminated or truncated
        assert info["outcome"] == ep.outcome


def test_dataloader_with_two_workers_reads_every_step(shards):
    ds = raygate.Dataset(shards)
    loader = torch.utils.data.DataLoader(ds, batch_size=7, num_workers=2)
    images, actions = [], []
    for image, tokens, action in loader:
        assert image.dtype == torch.uint8 and image.shape[1:] == (36, 64, 3) and tokens.dtype == torch.int64
        images.append(image)
        actions.append(action)
    images, actions = torch.cat(images), torch.cat(actions)
    assert len(images) == len(ds)
    for i in (0, len(ds) // 2, len(ds) - 1):
        assert torch.equal(images[i], ds[i][0]) and actions[i] == ds[i][2]


def test_dataset_bad_paths_raise(tmp_path, shards):
    with pytest.raises(ValueError, match="no such dataset"):
        raygate.Dataset(tmp_path / "missing")
    with pytest.raises(ValueError, match="no \\*.h5 shard"):
        raygate.Dataset(tmp_path)
    (tmp_path / "notes.h5").write_text("not hdf5")
    with pytest.raises(ValueError, match="notes.h5: not a raygate shard"):
        raygate.Dataset(tmp_path)
    with pytest.raises(IndexError, match="out of range"):
        raygate.Dataset(shards)[10**6]
