"""raygate.Env: Gymnasium's own checker, determinism, rewards, the CLI's maps, bad input."""
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import raygate

SMALL = dict(width=64, height=36)


def play_oracle(env, **reset_kwargs):
    """Follows info["oracle_action"] to the end; returns (obs list, rewards, final info)."""
    obs, info = env.reset(**reset_kwargs)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(info["oracle_action"])
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return observations, rewards, info


def test_gymnasium_env_checker_passes():
    check_env(raygate.Env(mode="medium", render_mode="rgb_array", **SMALL))


def test_registered_ids_make_the_env():
    for mode in raygate.MODES:
        env = gym.make(f"raygate/Navigate-{mode}-v0", render_mode="rgb_array", **SMALL)
        assert env.unwrapped.mode == mode
        check_env(env.unwrapped)


def test_observation_holds_frame_instruction_and_tokens():
    env = raygate.Env(seed=4)
    obs, info = env.reset()
    assert obs["image"].shape == (168, 300, 3) and obs["image"].dtype == np.uint8
    assert obs["image"].flags.owndata or obs["image"].base is not None
    words = [raygate.vocabulary()[t] for t in obs["tokens"]]
    assert " ".join(words) == obs["instruction"]
    assert obs["instruction"].startswith("Go to the ")
    assert env.observation_space.contains(obs)
    assert info["oracle_action"] in (0, 1, 2)
    # Frames are fresh arrays: the next step does not overwrite the last one.
    first = obs["image"].copy()
    env.step(2)
    np.testing.assert_array_equal(obs["image"], first)


def test_same_seed_same_episode_and_other_seed_other_map():
    a, b, c = raygate.Env(seed=11, **SMALL), raygate.Env(seed=11, **SMALL), raygate.Env(seed=12, **SMALL)
    for _ in range(3):  # successive resets walk the same episode indices
        oa, ra, ia = play_oracle(a)
        ob, rb, ib = play_oracle(b)
        assert ra == rb and ia == ib
        for x, y in zip(oa, ob):
            np.testing.assert_array_equal(x["image"], y["image"])
        oc, _, ic = play_oracle(c)
        assert ic["episode_seed"] != ia["episode_seed"]
        assert not np.array_equal(oc[0]["image"], oa[0]["image"])
    # reset(seed=...) starts the run over; options pick an episode index.
    _, info = a.reset(seed=11)
    assert info["episode_seed"] == raygate.episode_seed("train", 11, 0)
    _, info = a.reset(options={"episode_index": 2})
    assert info["episode_seed"] == raygate.episode_seed("train", 11, 2)
    assert raygate.episode_seed_parts(info["episode_seed"]) == ("train", 11, 2)
    last = raygate.episode_seed("zsl-eval", 2**32 - 1, 2**24 - 1)
    assert raygate.episode_seed_parts(last) == ("zsl-eval", 2**32 - 1, 2**24 - 1)
    with pytest.raises(ValueError, match="belongs to no stream"):
        raygate.episode_seed_parts(12345)


def test_rewards_and_endings():
    env = raygate.Env(seed=0, **SMALL)
    _, rewards, info = play_oracle(env)
    assert info["outcome"] == "success" and rewards[-1] == 1.0 and set(rewards[:-1]) <= {0.0}
    # Turning on the spot never reaches anything: truncated at the time limit, reward 0.
    env.reset()
    for t in range(30):
        _, reward, terminated, truncated, info = env.step(0)
        assert reward == 0.0 and not terminated
        assert truncated == (t == 29)
    assert info["outcome"] == "timeout" and info["steps"] == 30
    # Walking straight ahead ends at a wrong object on some maps: -0.2, terminated.
    wrong = 0
    for k in range(40):
        env.reset(options={"episode_index": k})
        while True:
            _, reward, terminated, truncated, info = env.step(2)
            if terminated or truncated:
                break
        if info["outcome"] == "wrong_object":
            wrong += 1
            assert terminated and not truncated and reward == pytest.approx(-0.2)
        elif info["outcome"] == "success":
            assert terminated and reward == 1.0
    assert wrong > 0


@pytest.mark.parametrize("mode,split", [("easy", "train"), ("medium", "test")])
def test_oracle_from_info_matches_cli_eval_on_the_same_maps(cli_json, mode, split):
    episodes, seed = 60, 3
    env = raygate.Env(mode=mode, split=split, seed=seed, stream=raygate.eval_stream(split), **SMALL)
    successes, lengths = 0, []
    for _ in range(episodes):
        _, _, info = play_oracle(env)
        successes += info["outcome"] == "success"
        lengths.append(info["steps"])
    cli = cli_json("eval", "--policy", "oracle", "--mode", mode, "--split", split, "--episodes", episodes,
                   "--seed", seed, "--threads", 1, "--width", 64, "--height", 36)
    assert successes / episodes >= 0.9
    assert successes / episodes == pytest.approx(cli["accuracy"], abs=1e-12)
    assert np.mean(lengths) == pytest.approx(cli["mean_length"], abs=1e-9)


def test_render_shows_the_map_beside_the_frame():
    env = raygate.Env(seed=2, render_mode="rgb_array", **SMALL)
    env.reset()
    picture = env.render()
    assert picture.dtype == np.uint8 and picture.ndim == 3 and picture.shape[2] == 3
    assert picture.shape[1] > 2 * picture.shape[0] // 2 and picture.shape[1] > 256
    env.step(2)
    assert not np.array_equal(env.render(), picture)  # the agent moved on the map
    assert raygate.Env(**SMALL).render() is None  # no render_mode: nothing drawn


def test_bad_input_raises_one_clear_error():
    env = raygate.Env(seed=1, **SMALL)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset()
    for bad in (3, -1):
        with pytest.raises(ValueError, match=r"action must be 0 \(turn left\), 1 \(turn right\) or 2"):
            env.step(bad)
    with pytest.raises(TypeError, match="action must be an integer"):
        env.step(1.5)
    env.step(np.int64(2))  # numpy integers are actions
    for _ in range(29):
        env.step(0)
    with pytest.raises(RuntimeError, match="after the episode ended"):
        env.step(0)
    with pytest.raises(ValueError, match="unknown mode 'extreme'"):
        raygate.Env(mode="extreme")
    with pytest.raises(ValueError, match="unknown split"):
        raygate.Env(split="val")
    with pytest.raises(ValueError, match="unknown stream"):
        raygate.Env(stream="eval")
    with pytest.raises(ValueError, match="oracle"):
        raygate.Env(oracle="clever")
    with pytest.raises(ValueError, match=r"seed must be in \[0, 2\^32\)"):
        raygate.Env(seed=-1)
    with pytest.raises(ValueError, match="width"):
        raygate.Env(width=0)
