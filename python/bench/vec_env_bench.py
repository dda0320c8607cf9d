#!/usr/bin/env python3
"""raygate.VecEnv's frames/s with the oracle acting, beside the C++ rollouts it is measured
against: `raygate bench generate`'s render_frames_per_second (the same oracle episodes rolled
out and rendered, nothing written), at the same thread count, mode and frame size, in one run.

    PYTHONPATH=build/python .venv/bin/python python/bench/vec_env_bench.py \
        --raygate build/raygate --threads 2 --episodes 1000
"""
import argparse
import json
import subprocess
import time

import numpy as np

import raygate


def vec_env_rate(args) -> tuple[float, int]:
    vec = raygate.VecEnv(args.num_envs, mode=args.mode, oracle=args.oracle, seed=1, threads=args.threads)
    obs, infos = vec.reset()
    frames, finished = args.num_envs, 0
    start = time.perf_counter()
    while finished < args.episodes:
        actions = np.maximum(infos["oracle_action"], 0)
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        frames += args.num_envs
        finished += int(np.count_nonzero(terminated | truncated))
    return frames / (time.perf_counter() - start), frames


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--raygate", default="build/raygate", help="the raygate binary")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--mode", default="hard")
    ap.add_argument("--oracle", default="direct")
    ap.add_argument("--repeats", type=int, default=3, help="runs of each; the best is reported")
    args = ap.parse_args()
    cpp, py = [], []
    for _ in range(args.repeats):  # interleaved, so both see the same machine load
        out = subprocess.run([args.raygate, "bench", "generate", "--episodes", str(args.episodes), "--threads",
                              str(args.threads), "--mode", args.mode, "--oracle", args.oracle, "--json"],
                             check=True, capture_output=True, text=True).stdout
        cpp.append(json.loads(out)["render_frames_per_second"])
        py.append(vec_env_rate(args)[0])
    c, p = max(cpp), max(py)
    print(f"C++ rollouts (raygate bench generate, render + oracle): {c:,.0f} frames/s, {args.threads} threads")
    print(f"raygate.VecEnv({args.num_envs}), oracle acting:           {p:,.0f} frames/s, {args.threads} threads "
          f"({100 * p / c:.0f}% of C++)")


if __name__ == "__main__":
    main()
