#!/usr/bin/env bash
# Configures and builds vmap in build/ (or $VMAP_BUILD_DIR). Extra arguments go to cmake, e.g.
#   scripts/build.sh -DVMAP_SANITIZE=address -DVMAP_WERROR=ON
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${VMAP_BUILD_DIR:-$root/build}
"$root/scripts/deps.sh"
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
elif [[ $# -gt 0 ]]; then
  cmake "$build" "$@" >/dev/null
fi
cmake --build "$build" -j "$(nproc)"
