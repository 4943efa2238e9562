#!/usr/bin/env bash
# Set up, build, and run the main job on a bundled sample: crest lines of a scanned part.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
mkdir -p out
build/apps/crest extract data/part_scan.ply -o out/part_lines.ply --render out/part_lines.png "$@"
echo "wrote out/part_lines.ply and out/part_lines.png"
