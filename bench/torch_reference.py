#!/usr/bin/python3
"""The paper's imitation-learning networks (Concat and Gated-Attention) in PyTorch: the
reference raygate's Eigen trainer is measured and checked against.

  torch_reference.py bench [--model ga|concat] [--batch 32] [--infer-batch 64] [--steps N]
                           [--threads N] [--json]
      training samples/s (forward, Huber loss on the softmax, backward, RMSprop) at
      3x168x300 and batched inference frames/s, on synthetic data.

  torch_reference.py compare IN OUT --model ga|concat --height H --width W [--lr LR] [...]
      reads named tensors (weights as a state_dict, frames, tokens, actions) from IN, runs one
      forward, the Huber loss, backward and one RMSprop step, and writes the probabilities,
      attention, loss, gradients and updated weights to OUT (used by tests/nn_torch_test.cpp).

Tensor files: bench/tensor_file.py. Runs with Debian's python3-torch (/usr/bin/python3).
"""
import argparse
import json
import os
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

# tensor_file.py sits beside this script (found from any working directory, also under -P).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from tensor_file import read_tensors, write_tensors  # noqa: E402


class Network(nn.Module):
    """conv 128 8x8/4, 64 4x4/2, 64 4x4/2 (ReLU each); embedding + GRU (last state);
    GA: sigmoid(Linear 256->64) gates each feature map, or Concat: [flatten, instruction];
    then Linear 512 + ReLU and Linear 3 (policy logits). state_dict names match raygate's."""

    def __init__(self, kind, height=168, width=300, vocabulary=17, embedding=32, hidden=256, fc=512, actions=3):
        super().__init__()
        self.kind = kind
        self.conv1 = nn.Conv2d(3, 128, 8, stride=4)
        self.conv2 = nn.Conv2d(128, 64, 4, stride=2)
        self.conv3 = nn.Conv2d(64, 64, 4, stride=2)
        with torch.no_grad():
            features = self.convs(torch.zeros(1, 3, height, width)).numel()
        self.embedding = nn.Embedding(vocabulary, embedding)
        self.gru = nn.GRU(embedding, hidden, batch_first=True)
        if kind == "ga":
            self.attention = nn.Linear(hidden, 64)
        self.fc = nn.Linear(features + (hidden if kind == "concat" else 0), fc)
        self.policy = nn.Linear(fc, actions)

    def convs(self, x):
        x = F.relu(self.conv1(x))
        x = F.relu(self.conv2(x))
        return F.relu(self.conv3(x))

    def forward(self, frames, instructions):
        """frames [B,3,H,W] in [0,1]; instructions: B LongTensors of token ids (no padding)."""
        x = self.convs(frames)
        words = [self.embedding(t) for t in instructions]
        packed = nn.utils.rnn.pack_sequence(words, enforce_sorted=False)
        _, h = self.gru(packed)
        h = h[0]  # [B, hidden]: each instruction's last state
        gates = None
        if self.kind == "ga":
            gates = torch.sigmoid(self.attention(h))
            x = (x * gates[:, :, None, None]).flatten(1)
        else:
            x = torch.cat([x.flatten(1), h], 1)
        logits = self.policy(F.relu(self.fc(x)))
        return logits, torch.softmax(logits, 1), gates


def huber_on_policy(probabilities, actions):
    return nn.HuberLoss(delta=1.0)(probabilities, F.one_hot(actions, probabilities.shape[1]).to(probabilities.dtype))


def compare(args):
    torch.set_num_threads(1)
    t = read_tensors(args.input)
    net = Network(args.model, args.height, args.width, args.vocabulary, args.embedding, args.hidden, args.fc)
    state = {k: t[k] for k in net.state_dict()}
    net.load_state_dict(state)
    frames = t["frames"]
    batch = frames.shape[0]
    instructions = [t["tokens.%d" % b].long() for b in range(batch)]
    actions = t["actions"].long()
    optimiser = torch.optim.RMSprop(net.parameters(), lr=args.lr, alpha=0.99, eps=1e-8)
    logits, probabilities, gates = net(frames, instructions)
    loss = huber_on_policy(probabilities, actions)
    optimiser.zero_grad()
    loss.backward()
    out = {"logits": logits, "probabilities": probabilities, "loss": loss.reshape(1)}
    if gates is not None:
        out["attention"] = gates
    for name, p in net.named_parameters():
        out["grad." + name] = p.grad
    optimiser.step()
    for name, p in net.named_parameters():
        out["step." + name] = p
    write_tensors(args.output, out)


# ---- speed -----------------------------------------------------------------------------
def synthetic(batch, height, width, vocabulary, seed):
    g = torch.Generator().manual_seed(seed)
    frames = torch.randint(0, 256, (batch, 3, height, width), generator=g).float() / 255
    instructions = [torch.randint(0, vocabulary, (int(torch.randint(4, 8, (1,), generator=g)),), generator=g) for _ in range(batch)]
    actions = torch.randint(0, 3, (batch,), generator=g)
    return frames, instructions, actions


def bench(args):
    # Debian's build starts with one intra-op thread: use every core unless told otherwise.
    torch.set_num_threads(args.threads or os.cpu_count())
    torch.manual_seed(1)
    net = Network(args.model)
    optimiser = torch.optim.RMSprop(net.parameters(), lr=1e-4, alpha=0.99, eps=1e-8)
    frames, instructions, actions = synthetic(args.batch, 168, 300, 17, 2)

    def train_step():
        optimiser.zero_grad()
        _, probabilities, _ = net(frames, instructions)
        loss = huber_on_policy(probabilities, actions)
        loss.backward()
        optimiser.step()
        return loss.item()

    for _ in range(args.warmup):
        train_step()
    t0 = time.perf_counter()
    for _ in range(args.steps):
        train_step()
    train_seconds = time.perf_counter() - t0

    frames, instructions, _ = synthetic(args.infer_batch, 168, 300, 17, 3)
    with torch.no_grad():
        for _ in range(args.warmup):
            net(frames, instructions)
        t0 = time.perf_counter()
        for _ in range(args.steps):
            net(frames, instructions)
        infer_seconds = time.perf_counter() - t0
    report = {
        "model": args.model,
        "torch": torch.__version__,
        "threads": torch.get_num_threads(),
        "batch": args.batch,
        "infer_batch": args.infer_batch,
        "steps": args.steps,
        "train_samples_per_second": args.batch * args.steps / train_seconds,
        "infer_frames_per_second": args.infer_batch * args.steps / infer_seconds,
    }
    if args.json:
        print(json.dumps(report))
    else:
        print("pytorch %s %s: %d threads\n  train: %.1f samples/s (batch %d)\n  infer: %.1f frames/s (batch %d)" % (
            report["torch"], args.model, report["threads"], report["train_samples_per_second"], args.batch,
            report["infer_frames_per_second"], args.infer_batch))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("bench", help="training samples/s and inference frames/s at 3x168x300")
    b.add_argument("--model", choices=["ga", "concat"], default="ga")
    b.add_argument("--batch", type=int, default=32)
    b.add_argument("--infer-batch", type=int, default=64)
    b.add_argument("--steps", type=int, default=5)
    b.add_argument("--warmup", type=int, default=1)
    b.add_argument("--threads", type=int, default=0, help="0: all cores")
    b.add_argument("--json", action="store_true")
    c = sub.add_parser("compare", help="one forward/backward/RMSprop step on weights and inputs from a file")
    c.add_argument("input")
    c.add_argument("output")
    c.add_argument("--model", choices=["ga", "concat"], required=True)
    c.add_argument("--height", type=int, required=True)
    c.add_argument("--width", type=int, required=True)
    c.add_argument("--vocabulary", type=int, default=17)
    c.add_argument("--embedding", type=int, default=32)
    c.add_argument("--hidden", type=int, default=256)
    c.add_argument("--fc", type=int, default=512)
    c.add_argument("--lr", type=float, default=1e-3)
    args = parser.parse_args()
    if args.command == "bench":
        bench(args)
    else:
        compare(args)


if __name__ == "__main__":
    sys.exit(main())
