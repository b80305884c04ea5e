#!/usr/bin/env bash
# Installs the Debian packages fishmocap builds and tests with, only those that
# are missing. Needs root (or sudo) when anything is missing.
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libeigen3-dev libceres-dev libopencv-dev libopencv-contrib-dev libnanoflann-dev libtinygltf-dev
  nlohmann-json3-dev libcli11-dev libtbb-dev libspdlog-dev libboost-dev libembree-dev
  libavformat-dev libavcodec-dev libavutil-dev libswscale-dev
  libgtest-dev libgmock-dev libbenchmark-dev ffmpeg
  pybind11-dev python3-pybind11 python3-pandas python3-pytest python3-matplotlib  # the Python package (docs/python.md)
  blender python3-numpy  # Blender import tests (ctest -L blender); numpy: its glTF importer
  chromium  # the viewer page test (playwright-core drives it headless)
  clang libclang-rt-14-dev  # scripts/fuzz.sh; the second holds libFuzzer (only recommended by clang)
  slurm-wlm munge  # fishmocap batch --slurm and its one-node cluster test (ctest -L slurm)
)

missing=()
for package in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$package")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "Installing missing packages: ${missing[*]}"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
fi

# The test clients from npm (package.json): installed next to the sources.
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
  echo "Installing Node.js and npm"
  sudo_cmd=()
  [ "$(id -u)" -ne 0 ] && sudo_cmd=(sudo)
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y --no-install-recommends nodejs npm
fi
if [ ! -f "$root/node_modules/gltf-validator/package.json" ] || [ ! -f "$root/node_modules/three/package.json" ]; then
  echo "Installing the npm test clients (gltf-validator, three)"
  (cd "$root" && npm install --no-save --loglevel=error)
fi
