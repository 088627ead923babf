#!/usr/bin/env bash
# Installs the Debian packages Formations needs (when run as root), then configures and builds.
# Usage: scripts/setup.sh [BUILD_DIR]   (default: build). Re-running is fast: only changed files rebuild.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"

packages=(cmake g++ make pkg-config libbullet-dev libeigen3-dev libgtest-dev nlohmann-json3-dev
          libbenchmark-dev libosmesa6-dev libegl-dev libgl-dev libstb-dev libtinyobjloader-dev
          fonts-dejavu-core gnuplot-nox zlib1g-dev ffmpeg doxygen)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  if [[ $(id -u) -eq 0 ]]; then
    echo "setup: installing ${missing[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >&2
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
  else
    echo "setup: missing Debian packages. Run as root:" >&2
    echo "  apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
fi

jobs="$(nproc 2>/dev/null || echo 2)"
if [[ ! -f "$build/CMakeCache.txt" ]]; then
  cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo >&2
fi
cmake --build "$build" -j "$jobs" >&2
