"""raygate.export_minari, checked with Minari itself: the dataset it writes opens with
minari.load_dataset, holds the shards' frames, actions, labels and lengths exactly, and
recovers a raygate environment that replays its episodes."""
import os
import shutil
import subprocess

import h5py
import minari
import numpy as np
import pytest

import raygate
from raygate import minari_export


@pytest.fixture(scope="module")
def run_dir(raygate_binary, tmp_path_factory):
    """Two DAgger rounds: the oracle acts in round 1, the learner in round 2."""
    out = tmp_path_factory.mktemp("dagger") / "run"
    subprocess.run([raygate_binary, "dagger", "--model", "concat", "--mode", "easy", "--rounds", "2",
                    "--episodes-per-round", "6", "--epochs", "1", "--eval-episodes", "0", "--width", "76",
                    "--height", "44", "--threads", "1", "--quiet", "--out", str(out)], check=True, capture_output=True)
    return out


@pytest.fixture()
def minari_root(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    return tmp_path / "minari"


def test_exported_episodes_are_the_shards(run_dir, minari_root):
    shards = raygate.Dataset(run_dir / "data")
    assert set(shards.actors) == {0, 1}  # both who-acted kinds are exported
    raygate.export_minari(run_dir / "data", "raygate/easy-dagger-v0", author="raygate tests",
                          author_email="tests@raygate.invalid")
    data = minari.load_dataset("raygate/easy-dagger-v0")
    assert data.total_episodes == len(shards.episodes) and data.total_steps == len(shards)
    assert data.observation_space["image"].shape == (3, 44, 76)
    for ep, recorded in zip(data.iterate_episodes(), shards.episodes):
        steps = slice(recorded.first_step, recorded.first_step + recorded.length)
        assert len(ep.actions) == recorded.length and len(ep.observations["image"]) == recorded.length + 1
        frames = np.stack([shards.frame(i) for i in range(steps.start, steps.stop)])
        np.testing.assert_array_equal(ep.observations["image"][:-1].transpose(0, 2, 3, 1), frames)
        np.testing.assert_array_equal(ep.actions, shards.actions[steps])
        np.testing.assert_array_equal(ep.infos["oracle_action"][:-1], shards.oracle_actions[steps])
        np.testing.assert_array_equal(ep.infos["actor"][:-1], shards.actors[steps])
        assert ep.observations["instruction"][0] == recorded.instruction
        tokens = ep.observations["tokens"][0]
        assert tokens[:len(recorded.tokens)].tolist() == recorded.tokens.tolist() and (tokens[len(recorded.tokens):] == -1).all()
        reward = {"success": 1.0, "wrong_object": -0.2, "timeout": 0.0}[recorded.outcome]
        assert ep.rewards.sum() == pytest.approx(reward)
        assert bool(ep.terminations[-1]) == (recorded.outcome != "timeout") and not ep.terminations[:-1].any()


def test_recovered_environment_replays_an_episode(run_dir, minari_root):
    raygate.export_minari(run_dir / "data", "easy-dagger-v0")
    data = minari.load_dataset("easy-dagger-v0")
    env = data.recover_environment()
    assert isinstance(env.unwrapped, raygate.Env) and env.observation_space == data.observation_space
    assert env.unwrapped.stream == "train" and data.recover_environment(eval_env=True).unwrapped.stream == "mt-eval"
    meta = next(iter(data.storage.get_episode_metadata([3])))
    ep = data[3]
    obs, _ = env.reset(seed=meta["seed"], options={"episode_index": int(meta["options"]["episode_index"])})
    for t, action in enumerate(ep.actions):
        np.testing.assert_array_equal(obs["image"], ep.observations["image"][t])
        obs, reward, terminated, truncated, _ = env.step(int(action))
        assert reward == ep.rewards[t]
    np.testing.assert_array_equal(obs["image"], ep.observations["image"][-1])
    assert terminated or truncated


def test_bad_exports_raise_and_leave_nothing(run_dir, minari_root, tmp_path, monkeypatch):
    with pytest.raises(ValueError, match="no such dataset"):
        raygate.export_minari(tmp_path / "missing", "x-v0")
    raygate.export_minari(run_dir / "data", "taken-v0")
    written = sorted(os.listdir(minari_root / "taken-v0" / "data"))
    with pytest.raises(ValueError, match="exists already"):
        raygate.export_minari(run_dir / "data", "taken-v0")
    assert sorted(os.listdir(minari_root / "taken-v0" / "data")) == written
    assert minari.load_dataset("taken-v0").total_episodes == 12

    real = minari_export._replay

    def fails_late(env, dataset, number):  # after Minari has written the first episodes
        if number == 9:
            raise ValueError("episode 9 cannot be replayed")
        return real(env, dataset, number)
    monkeypatch.setattr(minari_export, "_EPISODES_PER_WRITE", 4)
    monkeypatch.setattr(minari_export, "_replay", fails_late)
    with pytest.raises(ValueError, match="episode 9"):
        raygate.export_minari(run_dir / "data", "half-v0")
    assert not (minari_root / "half-v0").exists()


def test_frames_that_do_not_replay_are_refused(run_dir, minari_root, tmp_path):
    shard = sorted((run_dir / "data").glob("*.h5"))[0]
    copy = tmp_path / "changed.h5"
    copy.write_bytes(shard.read_bytes())
    with h5py.File(copy, "r+") as f:
        frame = f["frames"][2]
        f["frames"][2] = 255 - frame
    with pytest.raises(ValueError, match="the replayed frame differs from the recorded one"):
        raygate.export_minari(copy, "changed-v0")
    assert not (minari_root / "changed-v0").exists()


def test_shards_of_two_environments_are_refused(raygate_binary, run_dir, minari_root, tmp_path):
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    shutil.copy(sorted((run_dir / "data").glob("*.h5"))[0], mixed)
    subprocess.run([raygate_binary, "generate", "--mode", "medium", "--episodes", "2", "--seed", "3", "--out",
                    str(mixed), "--width", "76", "--height", "44", "--threads", "1", "--quiet"],
                   check=True, capture_output=True)
    with pytest.raises(ValueError, match="recorded with another mode .* a Minari dataset holds one environment"):
        raygate.export_minari(mixed, "mixed-v0")
    assert not (minari_root / "mixed-v0").exists()


def test_command_line(run_dir, minari_root, capsys):
    assert minari_export.main([str(run_dir / "data"), "cli-v0"]) == 0
    assert "12 episodes" in capsys.readouterr().out
    assert minari_export.main([str(run_dir / "missing"), "cli2-v0"]) == 1
    assert capsys.readouterr().err.startswith("error: ")
