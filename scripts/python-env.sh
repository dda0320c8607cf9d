#!/usr/bin/env bash
# The Python environment of the raygate module: .venv over Debian's interpreter with its
# site packages (python3-torch 1.13.1 was built for Debian's numpy 1.24, so numpy must stay
# that one), plus the PyPI packages pinned to versions that accept numpy 1.24 (Minari's
# storage imports PIL: Debian's python3-pil). Quiet and quick when everything is present.
# CMake builds the module for .venv/bin/python.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh python3-torch python3-pil
venv=${RAYGATE_VENV:-.venv}
pypi=(gymnasium==1.2.3 minari==0.5.3)
[ -x "$venv/bin/python" ] || /usr/bin/python3 -m venv --system-site-packages "$venv"
# numpy is pinned to the installed Debian one so pip never replaces it under torch.
numpy=$("$venv/bin/python" -c 'import numpy; print(numpy.__version__)')
if ! "$venv/bin/python" - "${pypi[@]}" <<'PY'
import sys
from importlib.metadata import version, PackageNotFoundError
for spec in sys.argv[1:]:
    name, want = spec.split("==")
    try:
        if version(name) != want: sys.exit(1)
    except PackageNotFoundError:
        sys.exit(1)
PY
then
  "$venv/bin/pip" install -q --disable-pip-version-check "${pypi[@]}" "numpy==$numpy"
fi
