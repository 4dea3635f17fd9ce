#!/usr/bin/env bash
# The demo: installs what is missing, builds, then runs vmap's main job on an embedded default.
# Records a teach run of the simulated Pioneer around the `room` world, imports it into a fresh
# map, selects its key images, exports a contact sheet, inspects and checks the map, then lets the
# robot repeat the route by itself in the simulator from 1 m along it (navd run --sim), which
# prints the run's summary (demo-out/RUN.json has every frame).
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
"$mapctl" import "$out/map.db" --name teach --images "$out/teach/frames" \
  --camera "$out/teach/camera.yaml" --odometry "$out/teach/odometry.csv"
echo "== mapctl select-keys (lines + points)"
"$mapctl" select-keys "$out/map.db" --sequence teach --features lines+points
echo "== mapctl export: contact sheet of the key images"
"$mapctl" export "$out/map.db" --sequence teach --contact-sheet "$out/key_images.png"
echo "== mapctl inspect"
"$mapctl" inspect "$out/map.db"
echo "== mapctl check"
"$mapctl" -q check "$out/map.db"
echo "== navd run: the robot repeats the route in the simulator, from 1 m along it"
# navd run prints the run's summary; RUN.json has it with every frame, also when the run failed.
"$navd" run --db "$out/map.db" --route teach --sim "$root/data/worlds/room.yaml" --start-at 1.0 \
  --report "$out/RUN.json"
echo "demo output in $out"
