"""The PyTorch module equivalent to raygate's networks (docs/model.md, docs/checkpoint.md):
conv stack, GRU instruction encoder, then Gated-Attention or concatenation. Its state_dict
names and shapes are a raygate checkpoint's. Imports only torch, so scripts/load_checkpoint.py
can load this file without the built extension."""
from __future__ import annotations

import torch
from torch import nn


class RaygateNet(nn.Module):
    """kind "ga": sigmoid(attention(h)) scales each conv3 feature map; "concat": the feature
    maps flattened, then the instruction vector appended."""

    def __init__(self, kind: str = "ga", vocabulary: int = 17, height: int = 168, width: int = 300,
                 embedding: int = 32, hidden: int = 256, fc: int = 512, actions: int = 3):
        super().__init__()
        if kind not in ("ga", "concat"):
            raise ValueError(f"unknown model kind {kind!r} (expected ga or concat)")
        self.kind, self.height, self.width = kind, height, width
        self.conv1 = nn.Conv2d(3, 128, 8, stride=4)
        self.conv2 = nn.Conv2d(128, 64, 4, stride=2)
        self.conv3 = nn.Conv2d(64, 64, 4, stride=2)
        self.embedding = nn.Embedding(vocabulary, embedding)
        self.gru = nn.GRU(embedding, hidden, batch_first=True)
        with torch.no_grad():
            probe = self.features(torch.zeros(1, 3, height, width))
        channels, positions = probe.shape[1], probe.shape[2] * probe.shape[3]
        if kind == "ga":
            self.attention = nn.Linear(hidden, channels)
            fc_in = channels * positions
        else:
            fc_in = channels * positions + hidden
        self.fc = nn.Linear(fc_in, fc)
        self.policy = nn.Linear(fc, actions)

    def features(self, images: torch.Tensor) -> torch.Tensor:
        x = torch.relu(self.conv1(images))
        x = torch.relu(self.conv2(x))
        return torch.relu(self.conv3(x))

    def instruction(self, tokens) -> torch.Tensor:
        """tokens: B token-id lists or arrays, or an int tensor [B, L] padded with -1 -> [B, hidden]:
        the GRU's last hidden state after each instruction's own words (packed, so no padding
        enters)."""
        rows = [torch.as_tensor(t, dtype=torch.long).flatten() for t in tokens]
        rows = [t[t >= 0] for t in rows]
        lengths = torch.tensor([len(t) for t in rows])
        padded = nn.utils.rnn.pad_sequence(rows, batch_first=True)
        packed = nn.utils.rnn.pack_padded_sequence(self.embedding(padded), lengths, batch_first=True,
                                                   enforce_sorted=False)
        _, h = self.gru(packed)
        return h[0]

    def logits(self, images: torch.Tensor, tokens):
        """images [B,3,H,W] in [0,1] -> (logits [B,actions], attention [B,64] or None)."""
        x = self.features(images)
        h = self.instruction(tokens)
        attention = None
        if self.kind == "ga":
            attention = torch.sigmoid(self.attention(h))
            x = (x * attention[:, :, None, None]).flatten(1)
        else:
            x = torch.cat([x.flatten(1), h], dim=1)
        return self.policy(torch.relu(self.fc(x))), attention

    def forward(self, images: torch.Tensor, tokens):
        """-> (probabilities [B,actions], attention [B,64] or None)"""
        logits, attention = self.logits(images, tokens)
        return torch.softmax(logits, dim=1), attention


def frames_to_input(images) -> torch.Tensor:
    """uint8 frames [B,H,W,3] (numpy or torch) -> float [B,3,H,W] in [0,1], as raygate scales them."""
    x = torch.as_tensor(images)
    return x.permute(0, 3, 1, 2).float() * (1.0 / 255.0)
