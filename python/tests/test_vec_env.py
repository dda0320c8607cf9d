"""raygate.VecEnv: the same episodes as Env, next-step autoreset, thread-count independence."""
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import raygate

SMALL = dict(width=64, height=36)


def run_oracle(vec, steps):
    """Steps with the oracle's actions; returns {episode_seed: (outcome, length)} of the
    episodes that ended, and the first frame of every episode started."""
    obs, infos = vec.reset()
    first = {int(s): obs["image"][i].copy() for i, s in enumerate(infos["episode_seed"])}
    ended = {}
    for _ in range(steps):
        actions = np.where(infos["oracle_action"] >= 0, infos["oracle_action"], 0)
        prev_done = infos["_outcome"].copy()
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        assert vec.observation_space.contains(obs)
        for i in range(vec.num_envs):
            seed = int(infos["episode_seed"][i])
            if prev_done[i]:  # autoreset step: the next episode's first observation, reward 0
                assert rewards[i] == 0 and not terminated[i] and not truncated[i] and infos["steps"][i] == 0
                first[seed] = obs["image"][i].copy()
            elif terminated[i] or truncated[i]:
                ended[seed] = (infos["outcome"][i], int(infos["steps"][i]), float(rewards[i]))
    return ended, first


def test_vec_env_is_a_gymnasium_vector_env_with_next_step_autoreset():
    vec = raygate.VecEnv(3, seed=1, **SMALL)
    assert isinstance(vec, VectorEnv) and vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, infos = vec.reset()
    assert obs["image"].shape == (3, 36, 64, 3) and obs["image"].dtype == np.uint8
    assert vec.observation_space.contains(obs) and len(obs["instruction"]) == 3
    assert list(infos["episode_seed"]) == [raygate.episode_seed("train", 1, i) for i in range(3)]


def test_vec_env_plays_the_episodes_env_plays():
    vec = raygate.VecEnv(4, mode="medium", seed=9, threads=2, **SMALL)
    ended, first = run_oracle(vec, 80)
    assert len(ended) >= 8
    env = raygate.Env(mode="medium", seed=9, **SMALL)
    for seed, (outcome, length, last_reward) in ended.items():
        obs, info = env.reset(options={"episode_index": raygate.episode_seed_parts(seed)[2]})
        assert info["episode_seed"] == seed
        np.testing.assert_array_equal(obs["image"], first[seed])
        while True:
            obs, reward, terminated, truncated, info = env.step(info["oracle_action"])
            if terminated or truncated:
                break
        assert (info["outcome"], info["steps"], reward) == (outcome, length, last_reward)
    successes = sum(o == "success" for o, _, _ in ended.values())
    assert successes >= 0.8 * len(ended)


def test_vec_env_results_do_not_depend_on_the_thread_count():
    one = run_oracle(raygate.VecEnv(5, seed=4, threads=1, **SMALL), 50)
    two = run_oracle(raygate.VecEnv(5, seed=4, threads=2, **SMALL), 50)
    assert one[0] == two[0]
    assert one[1].keys() == two[1].keys()
    for seed in one[1]:
        np.testing.assert_array_equal(one[1][seed], two[1][seed])


def test_vec_env_bad_input_raises():
    vec = raygate.VecEnv(2, seed=0, **SMALL)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step([0, 0])
    vec.reset()
    with pytest.raises(ValueError, match="1-d array of 2 actions"):
        vec.step([0, 1, 2])
    with pytest.raises(ValueError, match="action must be 0"):
        vec.step([0, 7])
    with pytest.raises(ValueError, match="at most 2\\^24 episodes"):
        vec.reset(options={"episode_index": 2**24 - 1})  # the second sub-environment's is past the stream
    with pytest.raises(ValueError, match="num_envs must be positive"):
        raygate.VecEnv(0)
    with pytest.raises(ValueError, match="unknown mode"):
        raygate.VecEnv(2, mode="nightmare")


def test_vec_env_step_releases_the_gil():
    """With a switch interval far longer than the test, a thread that never blocks keeps the
    GIL except where it is released: the main thread can see the stepping thread inside the
    C++ step only if the step lets go of the GIL (without gil_scoped_release it sees 0; the
    step builds its arrays in place, as numpy's copies would release the GIL themselves)."""
    import sys
    import threading
    import time

    vec = raygate.VecEnv(256, seed=2, threads=1, **SMALL)
    vec.reset()
    forward = np.full(256, 2, dtype=np.int64)  # made beforehand: numpy may release the GIL itself
    state = {"inside": False, "done": False}
    seen_inside = 0

    def stepper():
        for _ in range(40):
            state["inside"] = True
            vec._games.step(forward)  # the C++ step alone, no numpy around it
            state["inside"] = False
        state["done"] = True

    interval = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    try:
        t = threading.Thread(target=stepper)
        t.start()
        while not state["done"]:
            seen_inside += state["inside"]
            time.sleep(0.0002)  # blocks, so lets the stepper have the GIL
        t.join()
    finally:
        sys.setswitchinterval(interval)
    assert seen_inside > 0
