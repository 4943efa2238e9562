#!/usr/bin/env bash
# Regenerates every sample file in data/ with our own generator (`crest generate`), bit for bit:
# the generator is seeded and uses its own random transforms. Run after building (scripts/setup.sh).
# data/example.png is the README picture: the main job's --render output on data/part_scan.ply.
set -euo pipefail
cd "$(dirname "$0")/.."
crest=build/apps/crest
[ -x "$crest" ] || { echo "make_data: build first (bash scripts/setup.sh)" >&2; exit 1; }
q=--quiet
# A CAD-like part (sharp and rounded edges, a groove, a filleted boss) sampled as a noisy scan:
# 60k points, Gaussian noise of 0.15 x spacing along the normal, 0.2% outliers, no normals.
$crest generate $q --surface part --count 60000 --seed 7 --noise 0.15 --outliers 0.002 --fields points -o data/part_scan.ply
# A smooth free-form object: a bumpy ellipsoid-like blob, 40k points, light noise.
$crest generate $q --surface blob --count 40000 --seed 3 --noise 0.05 --fields points -o data/freeform.ply
# An organized depth image (PCD, 200 x 150, NaN where a ray hits nothing) of a box, a ball, a
# floor and a back wall; depth noise 0.5 mm at 1 m growing as z^2; 1% of the pixels dropped.
$crest generate $q --surface depth_scene --image 200x150 --seed 5 --noise 0.5 --outliers 0.01 --fields points -o data/depth_scene.pcd
# A triangle soup: the ellipsoid (semi-axes 1.5, 1, 0.6) meshed on a 96 x 48 grid, as binary STL
# (every vertex repeated once per face; the reader welds them back).
$crest generate $q --surface ellipsoid --mesh 96 -o data/ellipsoid_soup.stl
# The README picture.
mkdir -p out
$crest extract $q data/part_scan.ply -o out/part_lines.ply --render data/example.png --size 640x480 --line-width 3
ls -l data
