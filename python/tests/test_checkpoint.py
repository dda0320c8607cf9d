"""raygate.save_checkpoint / load_checkpoint / evaluate against the CLI: a network made in
PyTorch is evaluated by `raygate eval` and by raygate.evaluate with the same results."""
import json
import subprocess

import h5py
import numpy as np
import pytest
import torch

import raygate
from raygate.network import frames_to_input

H, W = 48, 84  # the smallest frames the conv stack takes, for speed


def decisive_net(kind, seed):
    """A random network whose policy layer is scaled up, so its greedy choice is never a
    near-tie that float rounding between PyTorch and raygate's C++ could flip, and whose
    forward bias is set so that it walks forward in about half of the states (a network
    that only turns would make the comparison with the CLI empty)."""
    torch.manual_seed(seed)
    net = raygate.RaygateNet(kind, len(raygate.vocabulary()), H, W).eval()
    env = raygate.Env(mode="easy", seed=99, width=W, height=H)
    images, tokens = [], []
    for k in range(16):
        obs, info = env.reset(options={"episode_index": k})
        for _ in range(k % 4):
            obs, *_ = env.step(k % 2)
        images.append(obs["image"])
        tokens.append(obs["tokens"])
    with torch.no_grad():
        net.policy.weight.mul_(40)
        net.policy.bias.mul_(40)
        logits, _ = net.logits(frames_to_input(np.stack(images)), tokens)
        margin = logits[:, 2] - logits[:, :2].max(dim=1).values
        net.policy.bias[2] -= margin.median()
    return net


@pytest.mark.parametrize("kind", ["ga", "concat"])
def test_saved_checkpoint_loads_back_and_into_the_cli(tmp_path, raygate_binary, kind):
    net = decisive_net(kind, 1)
    path = tmp_path / f"{kind}.h5"
    raygate.save_checkpoint(net, path, epoch=3)
    back = raygate.load_checkpoint(path)
    assert back.kind == kind and back.raygate_attributes["epoch"] == 3
    for (name, a), (name_b, b) in zip(net.state_dict().items(), back.state_dict().items()):
        assert name == name_b and torch.equal(a, b)
    with h5py.File(path, "r") as f:
        assert json.loads(f.attrs["parameter_order"]) == list(net.state_dict())
    # raygate predict runs it on recorded states: its probabilities are PyTorch's.
    data, preds = tmp_path / "data", tmp_path / "preds.h5"
    subprocess.run([raygate_binary, "generate", "--mode", "easy", "--episodes", "2", "--seed", "1", "--out", str(data),
                    "--width", str(W), "--height", str(H), "--threads", "1", "--quiet"], check=True)
    subprocess.run([raygate_binary, "predict", "--checkpoint", str(path), "--data", str(data), "--out", str(preds),
                    "--threads", "1", "--quiet"], check=True)
    ds = raygate.Dataset(data)
    with h5py.File(preds, "r") as f:
        cli_probabilities, rows = np.array(f["probabilities"]), np.array(f["row"])
    assert len(rows) == len(ds)
    images = torch.stack([ds[int(r)][0] for r in rows])
    tokens = [ds[int(r)][1] for r in rows]
    with torch.no_grad():
        probabilities, _ = back(frames_to_input(images), tokens)
    np.testing.assert_allclose(probabilities.numpy(), cli_probabilities, atol=1e-5)


@pytest.mark.parametrize("kind,mode", [("ga", "easy"), ("concat", "medium")])
def test_python_and_cli_greedy_evaluations_agree(tmp_path, cli_json, kind, mode):
    net = decisive_net(kind, 2)
    path = tmp_path / "net.h5"
    raygate.save_checkpoint(net, path)
    episodes, seed = 40, 5
    py = raygate.evaluate(raygate.load_checkpoint(path), mode, "train", episodes, seed, actions="greedy",
                          width=W, height=H, batch=16)
    cli = cli_json("eval", "--checkpoint", path, "--mode", mode, "--split", "train", "--episodes", episodes,
                   "--seed", seed, "--actions", "greedy", "--threads", 1)
    assert py["episode_seeds"] == [raygate.episode_seed("mt-eval", seed, i) for i in range(episodes)]
    for key in ("accuracy", "ci_low", "ci_high", "mean_length", "wrong_object_rate", "timeout_rate"):
        assert py[key] == pytest.approx(cli[key], abs=1e-12), key
    # Episode for episode: the same outcome after the same number of actions.
    assert py["outcomes"] == cli["outcomes"]
    assert py["lengths"] == cli["lengths"]
    # Per instruction: which episodes succeeded, grouped as the CLI reports them.
    by_text = {}
    for s, o in zip(py["episode_seeds"], py["outcomes"]):
        stream, run_seed, index = raygate.episode_seed_parts(s)
        env = raygate.Env(mode=mode, stream=stream, seed=run_seed, width=W, height=H)
        text = env.reset(options={"episode_index": index})[0]["instruction"]
        e = by_text.setdefault(text, [0, 0])
        e[0] += 1
        e[1] += o == "success"
    assert {t: [v["episodes"], v["successes"]] for t, v in cli["by_instruction"].items()} == by_text
    # Not a degenerate policy: it moves, so the comparison means something.
    assert py["wrong_object"] + py["successes"] > 0


def test_evaluate_sampled_actions_agree_with_the_cli(tmp_path, cli_json):
    net = decisive_net("ga", 3)
    with torch.no_grad():
        net.policy.weight.div_(40)  # soft probabilities: the coins decide
        net.policy.bias.div_(40)
    path = tmp_path / "soft.h5"
    raygate.save_checkpoint(net, path)
    py = raygate.evaluate(raygate.load_checkpoint(path), "easy", "test", 30, 7, actions="sample", width=W, height=H)
    cli = cli_json("eval", "--checkpoint", path, "--mode", "easy", "--split", "test", "--episodes", 30,
                   "--seed", 7, "--actions", "sample", "--threads", 1)
    # A coin within ~1e-7 of a cumulative probability could fall either side; at 30 episodes
    # of at most 30 steps that is far less likely than one in a thousand.
    assert py["mean_length"] == pytest.approx(cli["mean_length"], abs=1e-12)
    assert py["accuracy"] == pytest.approx(cli["accuracy"], abs=1e-12)
    assert py["outcomes"] == cli["outcomes"] and py["lengths"] == cli["lengths"]


def test_evaluate_with_a_callable_plays_the_eval_maps():
    """A policy that always walks forward: evaluate's per-episode results are Env's on the
    same evaluation maps."""
    def forward(obs):
        p = np.zeros((len(obs["instruction"]), 3), dtype=np.float32)
        p[:, 2] = 1
        return p
    py = raygate.evaluate(forward, "easy", "test", 20, 1, actions="greedy", width=W, height=H, batch=6)
    env = raygate.Env(mode="easy", split="test", stream="zsl-eval", seed=1, width=W, height=H)
    for k in range(20):
        _, info = env.reset(options={"episode_index": k})
        assert info["episode_seed"] == py["episode_seeds"][k]
        while "outcome" not in info:
            *_, info = env.step(2)
        assert (info["outcome"], info["steps"]) == (py["outcomes"][k], py["lengths"][k])
    assert py["successes"] + py["wrong_object"] + py["timeouts"] == 20


def test_bad_checkpoints_and_policies_raise(tmp_path):
    bad = tmp_path / "notes.h5"
    bad.write_text("not a checkpoint")
    with pytest.raises(ValueError, match="notes.h5"):
        raygate.load_checkpoint(bad)
    with pytest.raises(ValueError, match="no such checkpoint"):
        raygate.load_checkpoint(tmp_path / "missing.h5")
    net = decisive_net("ga", 4)
    net.fc = torch.nn.Linear(100, 512)  # a network of another size
    with pytest.raises(ValueError, match=r"fc.weight has shape \[512,100\]"):
        raygate.save_checkpoint(net, tmp_path / "other.h5")
    assert not (tmp_path / "other.h5").exists()
    with pytest.raises(ValueError, match="policy returned shape"):
        raygate.evaluate(lambda obs: np.ones((1, 2)), "easy", episodes=2, width=W, height=H)
    with pytest.raises(ValueError, match="unknown actions"):
        raygate.evaluate(lambda obs: None, "easy", actions="best", width=W, height=H)
