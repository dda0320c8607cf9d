#!/usr/bin/env python3
"""Load a raygate checkpoint (HDF5) into the equivalent PyTorch module.

    /usr/bin/python3 scripts/load_checkpoint.py ckpt.h5
        builds the module, loads the state_dict strictly and prints its tensors.
    /usr/bin/python3 scripts/load_checkpoint.py ckpt.h5 --compare preds.h5 --data DIR
        also runs PyTorch on every state that `raygate predict` wrote to preds.h5 and checks
        the probabilities (and GA attention) agree; exits 1 if they do not.

Needs h5py, numpy and (for the module) torch; see docs/checkpoint.md. The module is the
package's (python/raygate/network.py); from Python, raygate.load_checkpoint(path) does the
same with the CLI's own checks (docs/python.md).
"""
import argparse
import glob
import json
import os
import sys

import h5py
import numpy as np


def read_checkpoint(path):
    """-> (attributes dict, state_dict of numpy arrays in the file's order)."""
    with h5py.File(path, "r") as f:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
        order = json.loads(attrs["parameter_order"])
        state = {name: np.array(f[name], dtype=np.float32) for name in order}
    return attrs, state


def build_module(attrs):
    """The package's RaygateNet (python/raygate/network.py), loaded from its file so this
    script runs without the built extension (raygate.load_checkpoint is the package's way)."""
    import importlib.util

    here = os.path.dirname(os.path.abspath(__file__))
    spec = importlib.util.spec_from_file_location("raygate_network",
                                                  os.path.join(here, "..", "python", "raygate", "network.py"))
    network = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(network)
    vocab = json.loads(attrs["vocabulary"])
    return network.RaygateNet(attrs["model_kind"], len(vocab), int(attrs["image_height"]), int(attrs["image_width"]))


def load(path):
    """The PyTorch module with the checkpoint's weights (strict: every name and shape)."""
    import torch

    attrs, state = read_checkpoint(path)
    net = build_module(attrs)
    net.load_state_dict({k: torch.from_numpy(v) for k, v in state.items()}, strict=True)
    return net.eval(), attrs


def shard_files(folder):
    if os.path.isfile(folder):
        return [folder]
    return sorted(p for p in glob.glob(os.path.join(folder, "*.h5")) if ".tmp-" not in p)


def compare(net, attrs, preds_path, data_dirs, limit):
    import torch

    shards = [p for d in data_dirs for p in shard_files(d)]
    with h5py.File(preds_path, "r") as p:
        probs = np.array(p["probabilities"])
        shard_of = np.array(p["shard"])
        row_of = np.array(p["row"])
        attention = np.array(p["attention"]) if "attention" in p else None
    n = min(limit, len(probs))
    worst_p, worst_a = 0.0, 0.0
    files = {}
    try:
        for i in range(n):
            k = int(shard_of[i])
            if k not in files:
                files[k] = h5py.File(shards[k], "r")
            s = files[k]
            frame = np.array(s["frames"][row_of[i]], dtype=np.float32) / 255.0
            tokens = episode_tokens(s, int(s["episode"][row_of[i]]))
            image = torch.from_numpy(frame).permute(2, 0, 1)[None]
            with torch.no_grad():
                pr, at = net(image, [tokens])
            worst_p = max(worst_p, float(np.abs(pr.numpy()[0] - probs[i]).max()))
            if attention is not None:
                worst_a = max(worst_a, float(np.abs(at.numpy()[0] - attention[i]).max()))
    finally:
        for f in files.values():
            f.close()
    print(f"compared {n} states: max |dp| = {worst_p:.2e}, max |da| = {worst_a:.2e}")
    return worst_p < 1e-4 and worst_a < 1e-4


def episode_tokens(shard, episode):
    """Token ids of an episode's instruction, from the episode table (docs/dataset.md)."""
    table = shard["episodes"]
    if isinstance(table, h5py.Group):
        tokens = table["tokens"][episode]
        if "token_count" in table:
            tokens = tokens[: int(table["token_count"][episode])]
    else:
        tokens = table[episode]["tokens"]
    return [int(t) for t in np.asarray(tokens).ravel() if t >= 0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("--compare", metavar="PREDS_H5", help="output of raygate predict to check against")
    ap.add_argument("--data", nargs="+", default=[], help="the dataset folders given to raygate predict")
    ap.add_argument("--limit", type=int, default=64, help="states to compare (default 64)")
    args = ap.parse_args()
    net, attrs = load(args.checkpoint)
    print(f"{args.checkpoint}: {attrs['model_kind']} model, image {attrs['image_height']}x{attrs['image_width']}, "
          f"epoch {attrs['epoch']}, {sum(p.numel() for p in net.parameters())} parameters")
    for name, t in net.state_dict().items():
        print(f"  {name} {list(t.shape)}")
    if args.compare:
        if not compare(net, attrs, args.compare, args.data, args.limit):
            print("MISMATCH between raygate and PyTorch", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
