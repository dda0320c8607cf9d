"""raygate from Python: the C++ raycaster world, its oracle and evaluation as a Gymnasium
environment (docs/python.md)."""
import gymnasium as _gym

from . import _core
from ._core import __version__, episode_seed, episode_seed_parts, vocabulary, instructions
from .env import ACTIONS, MODES, STREAMS, Env, eval_stream
from .vec_env import VecEnv

# The parts that need PyTorch load on first use, so `import raygate` stays light.
_lazy = {"Dataset": ".dataset", "load_checkpoint": ".checkpoint", "save_checkpoint": ".checkpoint",
         "RaygateNet": ".network", "RaygateRecurrentNet": ".network", "evaluate": ".evaluation",
         "export_minari": ".minari_export"}


def __getattr__(name):
    if name in _lazy:
        import importlib
        return getattr(importlib.import_module(_lazy[name], __name__), name)
    raise AttributeError(f"module 'raygate' has no attribute {name!r}")


__all__ = ["Env", "VecEnv", "Dataset", "load_checkpoint", "save_checkpoint", "RaygateNet", "RaygateRecurrentNet", "evaluate", "export_minari", "ACTIONS", "MODES", "STREAMS", "episode_seed", "eval_stream", "vocabulary", "instructions"]

# gymnasium.make("raygate/Navigate-easy-v0", ...)
for _mode in MODES:
    _id = f"raygate/Navigate-{_mode}-v0"
    if _id not in _gym.registry:
        _gym.register(id=_id, entry_point="raygate.env:Env", kwargs={"mode": _mode})
