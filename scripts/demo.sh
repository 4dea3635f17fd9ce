#!/usr/bin/env bash
# The demo: installs what is missing, builds, then runs vmap's main job on an embedded default.
# Today: make a sample teach sequence, import it into a fresh map, inspect and check the map.
# Output goes to demo-out/ (or $VMAP_DEMO_DIR).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${VMAP_BUILD_DIR:-$root/build}
out=${VMAP_DEMO_DIR:-$root/demo-out}
"$root/scripts/build.sh"
mapctl=$build/mapctl/mapctl
rm -rf "$out"
mkdir -p "$out"
echo "== sample teach sequence"
"$build/tests/vmap_make_sample" "$out/teach" 24
echo "== mapctl import"
"$mapctl" import "$out/map.db" --name demo --images "$out/teach/frames" \
  --camera "$out/teach/camera.yaml" --odometry "$out/teach/odometry.csv"
echo "== mapctl inspect"
"$mapctl" inspect "$out/map.db"
echo "== mapctl check"
"$mapctl" check "$out/map.db"
