#!/usr/bin/env bash
# The demo: installs what is missing, builds, then runs vmap's main job on an embedded default.
# Records a teach run of the simulated Pioneer around the `room` world, imports it into a fresh
# map, selects its key images, exports a contact sheet, inspects and checks the map, then lets the
# robot repeat the route by itself in the simulator from 1 m along it (navd run --sim), which
# prints the run's summary (demo-out/RUN.json has every frame). Then the graph: two teach runs of
# the `junction` world (west_south and west_east share the west corridor) in a second map,
# linked by `mapctl link --auto`, a place named at the east end, a route planned from the start of
# west_south to it across the junction, and the graph drawn as demo-out/junction/graph.svg.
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
echo "== the graph: two teach runs of the T junction, linked, and a route planned across them"
j=$out/junction
mkdir -p "$j"
for run in west_south west_east; do
  seed=1
  [[ $run == west_east ]] && seed=2
  "$navd" record --sim "$root/data/worlds/junction.yaml" --path "$run" --out "$j/$run" --seed "$seed"
  "$mapctl" -q import "$j/map.db" --name "$run" --images "$j/$run/frames" --camera "$j/$run/camera.yaml" \
    --odometry "$j/$run/odometry.csv"
  "$mapctl" -q select-keys "$j/map.db" --sequence "$run" --features lines+points
done
"$mapctl" -q link "$j/map.db" --auto
"$mapctl" place "$j/map.db" east_end west_east:-1
"$mapctl" plan "$j/map.db" --from west_south:0 --to east_end --save west_to_east
"$mapctl" route list "$j/map.db"
"$mapctl" export "$j/map.db" --graph "$j/graph.svg" --route west_to_east
"$mapctl" -q check "$j/map.db"
echo "demo output in $out"
