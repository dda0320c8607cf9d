"""examples/train_torch.py and examples/dagger.py at a tiny size: each must leave a network
that beats the untrained one on raygate eval's maps (100 episodes: the untrained network
reaches ~0.1, the trained ones ~0.2-0.25, so the margin asked is well outside the noise)."""
import json
import os
import subprocess
import sys

import raygate

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "examples")
SIZE = ["--width", "84", "--height", "48"]


def run_example(name, *args):
    out = subprocess.run([sys.executable, os.path.join(EXAMPLES, name), *map(str, args)], check=True,
                         capture_output=True, text=True, env=dict(os.environ, PYTHONWARNINGS="ignore"))
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_train_torch_beats_the_untrained_network_and_the_cli_reads_its_checkpoint(tmp_path, raygate_binary,
                                                                                 cli_json):
    data = tmp_path / "data"
    subprocess.run([raygate_binary, "generate", "--mode", "easy", "--episodes", "400", "--seed", "1", "--out",
                    str(data), *SIZE, "--quiet"], check=True)
    ckpt = tmp_path / "ga.h5"
    r = run_example("train_torch.py", "--data", data, "--epochs", 6, "--lr", 1e-3, "--eval-episodes", 100,
                    "--out", ckpt)
    assert r["trained"] >= r["untrained"] + 0.06, r
    cli = cli_json("eval", "--checkpoint", ckpt, "--mode", "easy", "--episodes", 100, "--threads", 1)
    assert cli["accuracy"] == r["trained"]  # the same maps, the same sampled actions


def test_dagger_in_python_beats_the_untrained_network():
    r = run_example("dagger.py", "--rounds", 2, "--episodes", 250, "--epochs", 4, *SIZE, "--eval-episodes", 100)
    assert len(r["rounds"]) == 2
    assert r["rounds"][-1] >= r["untrained"] + 0.06, r
