#!/usr/bin/env python3
"""A small DAgger loop entirely in Python: raygate.VecEnv plays the episodes, the oracle's
action for every visited state comes from info["oracle_action"], PyTorch trains the network.

Round 0 is behavioural cloning (the oracle acts); in round r >= 1 the oracle acts with
probability beta = 0.5^r at each step and the network otherwise, every state labelled by
the oracle; the network is trained on all states gathered so far and scored after each
round on `raygate eval`'s maps.

    PYTHONPATH=build/python .venv/bin/python examples/dagger.py --mode easy --rounds 3

Prints one JSON line: {"untrained": accuracy, "rounds": [accuracy after each round], ...}.
"""
import argparse
import json

import numpy as np
import torch

import raygate
from raygate.evaluation import choose
from raygate.network import frames_to_input
from train_torch import train_epochs, vec_env_accuracy

LONGEST = max(len(t.split()) for t in raygate.instructions("train") + raygate.instructions("test"))


def collect(net, beta, args, round_index):
    """States of args.episodes episodes (train seed stream, this round's run seed) with the
    oracle's labels: (images uint8 [N,H,W,3], tokens [N,LONGEST] padded with -1, labels [N])."""
    rng = np.random.default_rng([args.seed, round_index])
    vec = raygate.VecEnv(args.num_envs, mode=args.mode, seed=args.seed * 1000 + round_index, width=args.width,
                         height=args.height, threads=args.threads)
    obs, infos = vec.reset()
    images, tokens, labels = [], [], []
    finished = 0
    while finished < args.episodes:
        running = infos["oracle_action"] >= 0  # the others start anew on this step
        with torch.no_grad():
            probabilities, _ = net(frames_to_input(obs["image"]), obs["tokens"])
        learner = choose(probabilities.numpy(), infos["episode_seed"], infos["steps"], "sample")
        actions = np.where(rng.random(args.num_envs) < beta, np.maximum(infos["oracle_action"], 0), learner)
        for i in np.flatnonzero(running):
            images.append(obs["image"][i])
            row = np.full(LONGEST, -1, dtype=np.int64)
            row[: len(obs["tokens"][i])] = obs["tokens"][i]
            tokens.append(row)
            labels.append(infos["oracle_action"][i])
        obs, _, terminated, truncated, infos = vec.step(actions)
        finished += int(np.count_nonzero(terminated | truncated))
    return np.stack(images), np.stack(tokens), np.asarray(labels, dtype=np.int64)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mode", default="easy", choices=list(raygate.MODES))
    ap.add_argument("--model", default="ga", choices=["ga", "concat"])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--episodes", type=int, default=300, help="episodes gathered per round")
    ap.add_argument("--epochs", type=int, default=4, help="epochs over all states gathered, per round")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--width", type=int, default=300)
    ap.add_argument("--height", type=int, default=168)
    ap.add_argument("--num-envs", type=int, default=16)
    ap.add_argument("--eval-episodes", type=int, default=200)
    ap.add_argument("--eval-seed", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0, help="VecEnv threads (0 = all cores)")
    ap.add_argument("--out", help="write the final network as a raygate checkpoint")
    args = ap.parse_args()

    torch.manual_seed(args.seed)
    net = raygate.RaygateNet(args.model, len(raygate.vocabulary()), args.height, args.width).eval()
    score = lambda: vec_env_accuracy(net, args.mode, "train", args.eval_episodes, args.eval_seed, args.width,
                                     args.height, args.num_envs, args.threads)
    untrained = score()
    gathered, accuracies = None, []
    for r in range(args.rounds):
        beta = 1.0 if r == 0 else 0.5 ** r
        new = collect(net, beta, args, r)
        gathered = new if gathered is None else tuple(np.concatenate([a, b]) for a, b in zip(gathered, new))
        data = torch.utils.data.TensorDataset(*(torch.from_numpy(a) for a in gathered))
        train_epochs(net, data, args.epochs, args.batch, args.lr, seed=args.seed + r)
        accuracies.append(score())
    if args.out:
        raygate.save_checkpoint(net, args.out, epoch=args.rounds)
    print(json.dumps({"untrained": untrained, "rounds": accuracies, "states": len(gathered[2]), "mode": args.mode}))


if __name__ == "__main__":
    main()
