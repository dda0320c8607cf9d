"""The recurrent network (ga-lstm) from Python: a checkpoint raygate trains loads into
RaygateRecurrentNet and runs as the CLI runs it, and raygate.evaluate carries its memory
as `raygate eval` does, episode for episode."""
import subprocess

import h5py
import numpy as np
import pytest
import torch

import raygate
from raygate.network import frames_to_input

H, W = 48, 84


def trained_checkpoint(tmp_path, raygate_binary):
    data, path = tmp_path / "data", tmp_path / "ga-lstm.h5"
    subprocess.run([raygate_binary, "generate", "--mode", "easy", "--episodes", "6", "--seed", "1", "--out", str(data),
                    "--width", str(W), "--height", str(H), "--threads", "1", "--quiet"], check=True)
    subprocess.run([raygate_binary, "train", "--model", "ga-lstm", "--data", str(data), "--out", str(path),
                    "--epochs", "1", "--threads", "1", "--quiet"], check=True)
    return data, path


def test_a_trained_checkpoint_runs_in_pytorch_as_in_predict(tmp_path, raygate_binary):
    data, path = trained_checkpoint(tmp_path, raygate_binary)
    net = raygate.load_checkpoint(path)
    assert isinstance(net, raygate.RaygateRecurrentNet) and net.kind == "ga-lstm"
    preds = tmp_path / "preds.h5"
    subprocess.run([raygate_binary, "predict", "--checkpoint", str(path), "--data", str(data), "--out", str(preds),
                    "--threads", "1", "--quiet"], check=True)
    with h5py.File(preds, "r") as f:
        cli, rows = np.array(f["probabilities"]), np.array(f["row"])
    ds = raygate.Dataset(data)
    assert list(rows) == list(range(len(ds)))  # one shard, in dataset order
    # Episode by episode, each from its first step, as predict runs it.
    mine = []
    for ep in ds.episodes:
        images = torch.stack([ds[i][0] for i in range(ep.first_step, ep.first_step + ep.length)])
        with torch.no_grad():
            p, _ = net(frames_to_input(images), ep.tokens)
        mine.append(p.numpy())
    np.testing.assert_allclose(np.concatenate(mine), cli, atol=1e-5)
    # Saved back from PyTorch, the CLI accepts it and the tensors are the same.
    raygate.save_checkpoint(net, tmp_path / "back.h5", epoch=1)
    back = raygate.load_checkpoint(tmp_path / "back.h5")
    for (name, a), (name_b, b) in zip(net.state_dict().items(), back.state_dict().items()):
        assert name == name_b and torch.equal(a, b)


def decisive_recurrent_net(seed):
    """A random recurrent network whose policy layer is scaled up (no near-ties for float
    rounding to flip) and which walks forward about half of the time."""
    torch.manual_seed(seed)
    net = raygate.RaygateRecurrentNet(len(raygate.vocabulary()), H, W).eval()
    env = raygate.Env(mode="easy", seed=99, width=W, height=H)
    margins = []
    with torch.no_grad():
        net.actor_linear.weight.mul_(40)
        net.actor_linear.bias.mul_(40)
        for k in range(8):
            obs, _ = env.reset(options={"episode_index": k})
            p, _, _ = net.step(frames_to_input(obs["image"][None]), [obs["tokens"]], [0])
            logits = torch.log(p)
            margins.append(float(logits[0, 2] - logits[0, :2].max()))
        net.actor_linear.bias[2] -= float(np.median(margins))
    return net


def test_python_and_cli_greedy_evaluations_of_a_recurrent_net_agree(tmp_path, cli_json):
    net = decisive_recurrent_net(2)
    path = tmp_path / "net.h5"
    raygate.save_checkpoint(net, path)
    episodes, seed = 24, 5
    py = raygate.evaluate(raygate.load_checkpoint(path), "easy", "train", episodes, seed, actions="greedy",
                          width=W, height=H, batch=10)
    cli = cli_json("eval", "--checkpoint", path, "--mode", "easy", "--split", "train", "--episodes", episodes,
                   "--seed", seed, "--actions", "greedy", "--threads", 1)
    assert py["outcomes"] == cli["outcomes"]
    assert py["lengths"] == cli["lengths"]
    assert py["accuracy"] == pytest.approx(cli["accuracy"], abs=1e-12)
    assert max(py["lengths"]) > 3  # episodes long enough for the memory to matter
