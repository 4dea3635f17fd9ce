#!/usr/bin/env bash
# Behaviour check of a navigation change: runs the same closed-loop cases with two navd binaries
# (before and after the change) on the maps a `navd bench-sim --work WORK` left, and compares
# every frame's commands and state. A refactoring must give identical frames (to the bit: the
# reports print doubles with 17 significant digits); a deliberate change shows where it differs.
#
#   scripts/nav_behaviour_check.sh OLD_NAVD NEW_NAVD WORK [OUT]
#
# WORK: a bench-sim work folder (its WORLD/{lines,lines_points,mi}.db maps of the teach route).
# OUT: where the reports go (default: a temporary folder). Exit 0 when every case is identical.
set -euo pipefail
if [[ $# -lt 3 ]]; then
  sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
old=$1 new=$2 work=$3 out=${4:-$(mktemp -d)}
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
mkdir -p "$out"
# world family law start-fraction light seed: every family and law in every world, both starts,
# both lights, walkers on, at 7.5 and at the default 15 frames/s.
cases=(
  "room lines weighted 0 0.7 1 7.5"
  "room lines_points weighted 0.3 1.3 1 7.5"
  "room lines_points least-squares 0 1.3 2 7.5"
  "room mi weighted 0.3 0.7 1 7.5"
  "room mi weighted 0 1.3 2 15"
  "room lines_points weighted 0 0.7 3 15"
  "corridor lines weighted 0.3 1.3 1 7.5"
  "corridor lines_points least-squares 0.3 0.7 1 7.5"
  "corridor mi weighted 0 0.7 1 7.5"
  "room_corridor lines weighted 0.3 0.7 2 15"
  "room_corridor lines_points weighted 0 1.3 1 7.5"
  "room_corridor mi weighted 0.3 1.3 1 7.5"
)
length() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["length_m"])' "$1"; }
status=0
for c in "${cases[@]}"; do
  read -r world family law fraction light seed fps <<<"$c"
  db=$work/$world/$family.db
  [[ -f $db ]] || { echo "skip $c: no $db"; continue; }
  start=$(python3 -c "print($fraction * $(length "$work/$world/teach.json"))")
  name="${world}_${family}_${law}_${fraction}_${light}_s${seed}_${fps}"
  for which in old new; do
    bin=$old
    [[ $which == new ]] && bin=$new
    args=(run --sim "$root/data/worlds/$world.yaml" --db "$db" --route teach --law "$law" --light "$light"
          --occluders on --seed "$seed" --fps "$fps" --report "$out/$name.$which.json" -q)
    [[ $fraction != 0 ]] && args+=(--start-at "$start")
    "$bin" "${args[@]}" >/dev/null 2>&1 || true
  done
  python3 - "$out/$name.old.json" "$out/$name.new.json" "$name" <<'PY' || status=1
import json, sys
old, new, name = (json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), sys.argv[3])
# Every field of every frame but its processing time.
strip = lambda f: {k: v for k, v in f.items() if k != "ms"}
fo, fn = old["frames"], new["frames"]
diff = [i for i, (a, b) in enumerate(zip(fo, fn)) if strip(a) != strip(b)]
s = old["summary"]
same = len(fo) == len(fn) and not diff
print(f"{'identical' if same else 'DIFFERENT'} {name}: {len(fo)} / {len(fn)} frames, "
      f"success {s.get('success')} / {new['summary'].get('success')}, lateral p95 "
      f"{s['lateral_error_m']['p95']:.4f} / {new['summary']['lateral_error_m']['p95']:.4f} m"
      + (f", first different frame {diff[0]}" if diff else ""))
sys.exit(0 if same else 1)
PY
done
exit $status
