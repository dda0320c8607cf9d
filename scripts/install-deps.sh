#!/usr/bin/env bash
# Installs the Debian packages raygate needs; quiet and quick when they are all present.
set -euo pipefail
packages=(cmake g++ make pkg-config libeigen3-dev libopencv-dev libhdf5-dev libceres-dev
          libgtest-dev libcli11-dev nlohmann-json3-dev libdeflate-dev libopenblas-dev openmpi-bin libopenmpi-dev
          python3-h5py python3-numpy python3-venv python3-pytest pybind11-dev
          "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "installing: ${missing[*]}" >&2
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
