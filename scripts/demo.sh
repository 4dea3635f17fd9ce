#!/usr/bin/env bash
# The demo: installs what is missing, builds, then runs vmap's main job on an embedded default.
# Today: record a teach run of the simulated Pioneer around the `room` world, import it into a
# fresh map, select its key images, export a contact sheet, inspect and check the map.
# Output goes to demo-out/ (or $VMAP_DEMO_DIR).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${VMAP_BUILD_DIR:-$root/build}
out=${VMAP_DEMO_DIR:-$root/demo-out}
"$root/scripts/build.sh"
mapctl=$build/mapctl/mapctl
navd=$build/navd/navd
rm -rf "$out"
mkdir -p "$out"
echo "== navd record: teach run in the simulated room"
"$navd" record --sim "$root/data/worlds/room.yaml" --out "$out/teach" --seed 1
echo "== mapctl import"
"$mapctl" import "$out/map.db" --name room --images "$out/teach/frames" \
  --camera "$out/teach/camera.yaml" --odometry "$out/teach/odometry.csv"
echo "== mapctl select-keys (lines + points)"
"$mapctl" select-keys "$out/map.db" --sequence room --features lines+points
echo "== mapctl export: contact sheet of the key images"
"$mapctl" export "$out/map.db" --sequence room --contact-sheet "$out/key_images.png"
echo "== mapctl inspect"
"$mapctl" inspect "$out/map.db"
echo "== mapctl check"
"$mapctl" -q check "$out/map.db"
echo "demo output in $out"
