"""raygate checkpoints (docs/checkpoint.md) to and from PyTorch modules. Reading and writing
go through the C++ checkpoint code, so the checks and the file are the CLI's own."""
from __future__ import annotations

import json
import os

import h5py
import numpy as np
import torch

from . import _core
from .network import RaygateNet, RaygateRecurrentNet

# Each kind's construction sizes in a checkpoint's model_config, beyond the image size.
_SIZES = {"ga": ("embedding", "hidden", "fc", "actions"), "concat": ("embedding", "hidden", "fc", "actions"),
          "ga-lstm": ("embedding", "hidden", "linear", "lstm", "time_embedding", "max_steps", "actions")}


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def load_checkpoint(path: str | os.PathLike) -> RaygateNet | RaygateRecurrentNet:
    """The PyTorch module of a checkpoint, in eval mode, loaded with strict=True. Checked
    first as `raygate eval` checks it (ValueError naming the file: not a checkpoint, corrupt
    tensor, wrong shapes...). The root attributes are in module.raygate_attributes."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such checkpoint file")
    _core.check_checkpoint(path)
    with h5py.File(path, "r") as f:
        attrs = {k: (_text(v) if isinstance(v, (bytes, str)) else v.item() if hasattr(v, "item") else v)
                 for k, v in f.attrs.items()}
        order = json.loads(attrs["parameter_order"])
        state = {name: torch.from_numpy(np.array(f[name], dtype=np.float32)) for name in order}
    config = json.loads(attrs.get("model_config", "{}") or "{}")
    kind = attrs["model_kind"]
    sizes = {k: int(config[k]) for k in _SIZES[kind] if k in config}
    vocabulary, height, width = len(json.loads(attrs["vocabulary"])), int(attrs["image_height"]), int(attrs["image_width"])
    if kind == "ga-lstm":
        net = RaygateRecurrentNet(vocabulary, height, width, **sizes)
    else:
        net = RaygateNet(kind, vocabulary, height, width, **sizes)
    net.load_state_dict(state, strict=True)
    net.raygate_attributes = attrs
    return net.eval()


def save_checkpoint(module: RaygateNet | RaygateRecurrentNet, path: str | os.PathLike, epoch: int = 0,
                    note: str = "") -> None:
    """Writes module's state_dict as a checkpoint `raygate eval --checkpoint`, `predict` and
    `attention` accept (atomically, with the tensors' checksums). The module must be a
    RaygateNet or RaygateRecurrentNet (or have its state_dict names and shapes); ValueError
    when a tensor does not fit the C++ network of that kind and image size."""
    kind = getattr(module, "kind", None)
    if kind not in _SIZES:
        raise ValueError("save_checkpoint needs a RaygateNet or RaygateRecurrentNet (module.kind 'ga', 'concat' "
                         "or 'ga-lstm')")
    state = module.state_dict()
    shape = {name: t.shape for name, t in state.items()}
    if kind == "ga-lstm":
        sizes = {"embedding": shape["embedding.weight"][1], "hidden": shape["gru.weight_hh_l0"][1],
                 "linear": shape["linear.weight"][0], "lstm": shape["lstm.weight_hh"][1],
                 "time_embedding": shape["time_emb_layer.weight"][1],
                 "max_steps": shape["time_emb_layer.weight"][0] - 1, "actions": shape["actor_linear.weight"][0]}
    else:
        sizes = {"embedding": shape["embedding.weight"][1], "hidden": shape["gru.weight_hh_l0"][1],
                 "fc": shape["fc.weight"][0], "actions": shape["policy.weight"][0]}
    tensors = [(name, t.detach().cpu().float().contiguous().numpy()) for name, t in state.items()]
    train_config = {"written_by": "raygate.save_checkpoint (PyTorch)"}
    if note:
        train_config["note"] = note
    _core.write_checkpoint(os.fspath(path), kind, int(module.height), int(module.width), sizes, tensors, int(epoch),
                           json.dumps(train_config))
