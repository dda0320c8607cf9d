#!/usr/bin/python3
"""The paper's recurrent Gated-Attention network in PyTorch: the authors' A3C_LSTM_GA module
(Chaplot et al., AAAI 2018) without its value head, named as raygate's RecurrentNetwork
(train/recurrent_model.hpp), the reference that network is checked against.

  torch_lstm_reference.py compare IN OUT --height H --width W [--lr LR] [sizes]
      reads named tensors from IN (the weights as a state_dict, loaded with strict=True and
      in raygate's order; frames, one per step, episode after episode; tokens.<e> per episode;
      lengths; actions), runs the episodes (each LSTM state from zero, one step at a time as
      the authors' rollouts did), the cross-entropy loss over all steps, backward and one
      RMSprop step, and writes logits, probabilities, loss, gradients and updated weights to
      OUT (used by tests/recurrent_torch_test.cpp).

Tensor files: bench/tensor_file.py. Runs with Debian's python3-torch (/usr/bin/python3).
"""
import argparse
import os
import sys

import torch
import torch.nn as nn
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from tensor_file import read_tensors, write_tensors  # noqa: E402


class RecurrentNetwork(nn.Module):
    """conv 128 8x8/4, 64 4x4/2, 64 4x4/2 (ReLU each); embedding + GRU (last state);
    attention = sigmoid(Linear 256->64) gates each feature map; linear 256 + ReLU;
    LSTMCell 256; [h, time_emb_layer(t)] -> actor_linear (logits). state_dict names match
    raygate's (the authors' attn_linear is `attention` here, as in raygate's GA checkpoints)."""

    def __init__(self, height=168, width=300, vocabulary=17, embedding=32, hidden=256, linear=256, lstm=256,
                 time_embedding=32, max_steps=30, actions=3):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 128, 8, stride=4)
        self.conv2 = nn.Conv2d(128, 64, 4, stride=2)
        self.conv3 = nn.Conv2d(64, 64, 4, stride=2)
        with torch.no_grad():
            features = self.convs(torch.zeros(1, 3, height, width)).numel()
        self.embedding = nn.Embedding(vocabulary, embedding)
        self.gru = nn.GRU(embedding, hidden, batch_first=True)
        self.attention = nn.Linear(hidden, 64)
        self.time_emb_layer = nn.Embedding(max_steps + 1, time_embedding)
        self.linear = nn.Linear(features, linear)
        self.lstm = nn.LSTMCell(linear, lstm)
        self.actor_linear = nn.Linear(lstm + time_embedding, actions)

    def convs(self, x):
        x = F.relu(self.conv1(x))
        x = F.relu(self.conv2(x))
        return F.relu(self.conv3(x))

    def forward(self, frames, instructions, lengths):
        """frames [N,3,H,W] in [0,1], episode after episode; instructions: one LongTensor of
        token ids per episode; lengths: steps per episode (sum N). Returns logits [N, actions]."""
        words = [self.embedding(t) for t in instructions]
        _, h = self.gru(nn.utils.rnn.pack_sequence(words, enforce_sorted=False))
        gates = torch.sigmoid(self.attention(h[0]))  # [E, 64]
        x = self.convs(frames)
        x = x * torch.repeat_interleave(gates, torch.tensor(lengths), 0)[:, :, None, None]
        x = F.relu(self.linear(x.flatten(1)))
        rows, steps, start = [], [], 0
        for length in lengths:  # each episode from a zero state, one step at a time
            hx = torch.zeros(1, self.lstm.hidden_size)
            cx = torch.zeros(1, self.lstm.hidden_size)
            for t in range(length):
                hx, cx = self.lstm(x[start + t:start + t + 1], (hx, cx))
                rows.append(hx)
                steps.append(t)
            start += length
        time = self.time_emb_layer(torch.tensor(steps))
        return self.actor_linear(torch.cat([torch.cat(rows, 0), time], 1)), gates


def compare(args):
    torch.set_num_threads(1)
    t = read_tensors(args.input)
    net = RecurrentNetwork(args.height, args.width, args.vocabulary, args.embedding, args.hidden, args.linear, args.lstm,
                           args.time_embedding, args.max_steps)
    inputs = ("frames", "lengths", "actions")
    state = {k: v for k, v in t.items() if k not in inputs and not k.startswith("tokens.")}
    if list(state) != list(net.state_dict()):
        sys.exit("parameter order differs: file %s, module %s" % (list(state), list(net.state_dict())))
    net.load_state_dict(state, strict=True)
    lengths = [int(v) for v in t["lengths"]]
    instructions = [t["tokens.%d" % e].long() for e in range(len(lengths))]
    optimiser = torch.optim.RMSprop(net.parameters(), lr=args.lr, alpha=0.99, eps=1e-8)
    logits, gates = net(t["frames"], instructions, lengths)
    loss = nn.CrossEntropyLoss()(logits, t["actions"].long())
    optimiser.zero_grad()
    loss.backward()
    out = {"logits": logits, "probabilities": torch.softmax(logits, 1), "attention": gates, "loss": loss.reshape(1)}
    for name, p in net.named_parameters():
        out["grad." + name] = p.grad
    optimiser.step()
    for name, p in net.named_parameters():
        out["step." + name] = p
    write_tensors(args.output, out)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare", help="episodes, cross-entropy, backward and one RMSprop step from a file")
    c.add_argument("input")
    c.add_argument("output")
    c.add_argument("--height", type=int, required=True)
    c.add_argument("--width", type=int, required=True)
    c.add_argument("--vocabulary", type=int, default=17)
    c.add_argument("--embedding", type=int, default=32)
    c.add_argument("--hidden", type=int, default=256)
    c.add_argument("--linear", type=int, default=256)
    c.add_argument("--lstm", type=int, default=256)
    c.add_argument("--time-embedding", type=int, default=32)
    c.add_argument("--max-steps", type=int, default=30)
    c.add_argument("--lr", type=float, default=1e-3)
    args = parser.parse_args()
    compare(args)


if __name__ == "__main__":
    sys.exit(main())
