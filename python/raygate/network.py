"""The PyTorch modules equivalent to raygate's networks (docs/model.md, docs/checkpoint.md):
conv stack, GRU instruction encoder, then Gated-Attention or concatenation, or the recurrent
Gated-Attention network. Their state_dict names and shapes are a raygate checkpoint's.
Imports only torch, so scripts/load_checkpoint.py can load this file without the built
extension."""
from __future__ import annotations

import torch
from torch import nn


def _add_encoder(net: nn.Module, vocabulary: int, height: int, width: int, embedding: int, hidden: int):
    """The layers both networks start with, in state_dict order: conv1..3, embedding, gru.
    -> conv3's (channels, positions) at this image size."""
    net.conv1 = nn.Conv2d(3, 128, 8, stride=4)
    net.conv2 = nn.Conv2d(128, 64, 4, stride=2)
    net.conv3 = nn.Conv2d(64, 64, 4, stride=2)
    net.embedding = nn.Embedding(vocabulary, embedding)
    net.gru = nn.GRU(embedding, hidden, batch_first=True)
    with torch.no_grad():
        probe = RaygateNet.features(net, torch.zeros(1, 3, height, width))
    return probe.shape[1], probe.shape[2] * probe.shape[3]


class RaygateNet(nn.Module):
    """kind "ga": sigmoid(attention(h)) scales each conv3 feature map; "concat": the feature
    maps flattened, then the instruction vector appended."""

    def __init__(self, kind: str = "ga", vocabulary: int = 17, height: int = 168, width: int = 300,
                 embedding: int = 32, hidden: int = 256, fc: int = 512, actions: int = 3):
        super().__init__()
        if kind not in ("ga", "concat"):
            raise ValueError(f"unknown model kind {kind!r} (expected ga or concat)")
        self.kind, self.height, self.width = kind, height, width
        channels, positions = _add_encoder(self, vocabulary, height, width, embedding, hidden)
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


class RaygateRecurrentNet(nn.Module):
    """kind "ga-lstm": the paper's recurrent Gated-Attention network after the authors'
    A3C_LSTM_GA module without its value head (docs/model.md): the same convolutions, GRU and
    gated attention as RaygateNet's "ga", then linear (ReLU), an LSTMCell whose (h, c) starts
    at zero at each episode's first step, the step index's embedding beside h, and
    actor_linear. Its state_dict is a ga-lstm checkpoint's."""

    def __init__(self, vocabulary: int = 17, height: int = 168, width: int = 300, embedding: int = 32,
                 hidden: int = 256, linear: int = 256, lstm: int = 256, time_embedding: int = 32,
                 max_steps: int = 30, actions: int = 3):
        super().__init__()
        self.kind, self.height, self.width = "ga-lstm", height, width
        channels, positions = _add_encoder(self, vocabulary, height, width, embedding, hidden)
        self.attention = nn.Linear(hidden, channels)
        self.time_emb_layer = nn.Embedding(max_steps + 1, time_embedding)
        self.linear = nn.Linear(channels * positions, linear)
        self.lstm = nn.LSTMCell(linear, lstm)
        self.actor_linear = nn.Linear(lstm + time_embedding, actions)

    features = RaygateNet.features
    instruction = RaygateNet.instruction

    def step(self, images: torch.Tensor, tokens, steps, state=None):
        """One step of B episodes: images [B,3,H,W] in [0,1], tokens B instructions, steps [B]
        each episode's step index, state (h, c) [B, lstm] each from the previous step (None:
        zero, an episode's start). -> (probabilities [B,actions], attention [B,64], (h, c))."""
        steps = torch.as_tensor(steps, dtype=torch.long)
        attention = torch.sigmoid(self.attention(self.instruction(tokens)))
        x = (self.features(images) * attention[:, :, None, None]).flatten(1)
        h, c = self.lstm(torch.relu(self.linear(x)), state)
        logits = self.actor_linear(torch.cat([h, self.time_emb_layer(steps)], dim=1))
        return torch.softmax(logits, dim=1), attention, (h, c)

    def forward(self, images: torch.Tensor, tokens):
        """One whole episode: images [T,3,H,W] (its steps in order), tokens its instruction ->
        (probabilities [T,actions], attention [1,64])."""
        state, rows = None, []
        for t in range(images.shape[0]):
            p, attention, state = self.step(images[t:t + 1], [tokens], [t], state)
            rows.append(p)
        return torch.cat(rows), attention
