#!/usr/bin/env bash
# Installs whatever crest needs that is missing (Debian 12, as root), then configures and
# builds into ./build. Idempotent and quiet when everything is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
pkgs=(build-essential cmake pkg-config git libpcl-dev libflann-dev libeigen3-dev libspectra-dev
      libgtest-dev libpng-dev)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi
jobs=$(nproc 2>/dev/null || echo 2)
mkdir -p build
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >build/.configure.log 2>&1 ||
  { cat build/.configure.log >&2; exit 1; }
cmake --build build -j"$jobs" >build/.build.log 2>&1 || { tail -n 60 build/.build.log >&2; exit 1; }
