"""Shared fixtures: the raygate binary the Python results are compared with."""
import os
import subprocess
import json

import pytest


@pytest.fixture(scope="session")
def raygate_binary():
    """CTest passes the binary it built; a missing one fails (never skips): the comparisons
    with the CLI are the point of these tests."""
    path = os.environ.get("RAYGATE_BINARY", "")
    if not path or not os.access(path, os.X_OK):
        pytest.fail(f"RAYGATE_BINARY is not an executable raygate binary: {path!r} (run the tests through ctest)")
    return path


@pytest.fixture(scope="session")
def cli_json(raygate_binary):
    """Runs `raygate ARGS... --json` and returns its JSON object."""
    def run(*args):
        out = subprocess.run([raygate_binary, *map(str, args), "--json"], check=True, capture_output=True, text=True)
        return json.loads(out.stdout)
    return run
