#!/usr/bin/env python3
"""Trains raygate's GA (or Concat) network in PyTorch on a raygate dataset and evaluates it
with raygate.VecEnv on `raygate eval`'s maps, before and after training.

    raygate generate --mode easy --episodes 300 --seed 1 --out data-easy
    PYTHONPATH=build/python .venv/bin/python examples/train_torch.py --data data-easy --out ga-torch.h5
    raygate eval --checkpoint ga-torch.h5 --mode easy      # the CLI scores the same network

Prints one JSON line: {"untrained": accuracy, "trained": accuracy, ...}.
"""
import argparse
import json

import numpy as np
import torch

import raygate
from raygate.evaluation import choose
from raygate.network import frames_to_input


def train_epochs(net, dataset, epochs, batch, lr, workers=0, seed=0):
    """Cross-entropy on the oracle's labels, RMSProp as `raygate train` uses it. Returns the
    last epoch's mean loss."""
    torch.manual_seed(seed)
    loader = torch.utils.data.DataLoader(dataset, batch_size=batch, shuffle=True, num_workers=workers)
    optimiser = torch.optim.RMSprop(net.parameters(), lr=lr, alpha=0.99, eps=1e-5)
    net.train()
    for _ in range(epochs):
        total, n = 0.0, 0
        for images, tokens, actions in loader:
            logits, _ = net.logits(frames_to_input(images), tokens)
            loss = torch.nn.functional.cross_entropy(logits, actions)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total, n = total + loss.item() * len(actions), n + len(actions)
    net.eval()
    return total / max(n, 1)


def vec_env_accuracy(net, mode, split, episodes, seed, width, height, num_envs=16, threads=0):
    """Share of evaluation episodes 0..episodes-1 (raygate eval's maps for split and seed)
    that reach the target, the network acting with actions sampled by the CLI's coins."""
    vec = raygate.VecEnv(num_envs, mode=mode, split=split, seed=seed, stream=raygate.eval_stream(split),
                         width=width, height=height, threads=threads)
    obs, infos = vec.reset()
    outcomes = {}
    while len(outcomes) < episodes:
        with torch.no_grad():
            probabilities, _ = net(frames_to_input(obs["image"]), obs["tokens"])
        actions = choose(probabilities.numpy(), infos["episode_seed"], infos["steps"], "sample")
        obs, _, terminated, truncated, infos = vec.step(actions)
        for i in np.flatnonzero(terminated | truncated):
            index = int(infos["episode_seed"][i]) & 0xFFFFFF
            if index < episodes:
                outcomes[index] = infos["outcome"][i]
    return sum(o == "success" for o in outcomes.values()) / episodes


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", required=True, help="dataset folder (raygate generate)")
    ap.add_argument("--model", default="ga", choices=["ga", "concat"])
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=4e-4)
    ap.add_argument("--workers", type=int, default=0, help="DataLoader worker processes")
    ap.add_argument("--eval-episodes", type=int, default=200)
    ap.add_argument("--eval-seed", type=int, default=0)
    ap.add_argument("--seed", type=int, default=0, help="initial weights and shuffle")
    ap.add_argument("--threads", type=int, default=0, help="VecEnv threads (0 = all cores)")
    ap.add_argument("--out", help="also write the trained network as a raygate checkpoint")
    args = ap.parse_args()

    data = raygate.Dataset(args.data)
    mode, split = data.episodes[0].mode, data.episodes[0].split
    torch.manual_seed(args.seed)
    net = raygate.RaygateNet(args.model, len(raygate.vocabulary()), data.height, data.width).eval()
    score = lambda: vec_env_accuracy(net, mode, split, args.eval_episodes, args.eval_seed, data.width, data.height,
                                     threads=args.threads)
    untrained = score()
    loss = train_epochs(net, data, args.epochs, args.batch, args.lr, args.workers, args.seed)
    trained = score()
    if args.out:
        raygate.save_checkpoint(net, args.out, epoch=args.epochs)
    print(json.dumps({"untrained": untrained, "trained": trained, "loss": loss, "states": len(data), "mode": mode,
                      "split": split, "episodes": args.eval_episodes}))


if __name__ == "__main__":
    main()
