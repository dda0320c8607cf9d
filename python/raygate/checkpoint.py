"""raygate checkpoints (docs/checkpoint.md) to and from PyTorch modules. Reading and writing
go through the C++ checkpoint code, so the checks and the file are the CLI's own."""
from __future__ import annotations

import json
import os

import h5py
import numpy as np
import torch

from . import _core
from .network import RaygateNet


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def load_checkpoint(path: str | os.PathLike) -> RaygateNet:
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
    sizes = json.loads(attrs.get("model_config", "{}") or "{}")
    net = RaygateNet(attrs["model_kind"], len(json.loads(attrs["vocabulary"])), int(attrs["image_height"]),
                     int(attrs["image_width"]),
                     **{k: int(sizes[k]) for k in ("embedding", "hidden", "fc", "actions") if k in sizes})
    net.load_state_dict(state, strict=True)
    net.raygate_attributes = attrs
    return net.eval()


def save_checkpoint(module: RaygateNet, path: str | os.PathLike, epoch: int = 0, note: str = "") -> None:
    """Writes module's state_dict as a checkpoint `raygate eval --checkpoint`, `predict` and
    `attention` accept (atomically, with the tensors' checksums). The module must be a
    RaygateNet (or have its state_dict names and shapes); ValueError when a tensor does not
    fit the C++ network of that kind and image size."""
    kind = getattr(module, "kind", None)
    if kind not in ("ga", "concat"):
        raise ValueError("save_checkpoint needs a RaygateNet (module.kind 'ga' or 'concat')")
    state = module.state_dict()
    sizes = {"embedding": state["embedding.weight"].shape[1], "hidden": state["gru.weight_hh_l0"].shape[1],
             "fc": state["fc.weight"].shape[0], "actions": state["policy.weight"].shape[0]}
    tensors = [(name, t.detach().cpu().float().contiguous().numpy()) for name, t in state.items()]
    train_config = {"written_by": "raygate.save_checkpoint (PyTorch)"}
    if note:
        train_config["note"] = note
    _core.write_checkpoint(os.fspath(path), kind, int(module.height), int(module.width), sizes, tensors, int(epoch),
                           json.dumps(train_config))
