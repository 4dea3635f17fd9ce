#!/usr/bin/env bash
# Installs missing dependencies, builds, and runs the whole test suite with CTest.
# The exit code is the suite's. Tests that need ../shared/data skip when it is absent.
#   scripts/test.sh --quick   builds and runs only the tests labelled unit (the quick target:
#                             no simulator closed loop, a couple of minutes once built)
# Other arguments go to cmake, as for scripts/build.sh.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${VMAP_BUILD_DIR:-$root/build}
if [[ ${1:-} == --quick ]]; then
  shift
  "$root/scripts/deps.sh"
  generator=()
  command -v ninja >/dev/null && generator=(-G Ninja)
  if [[ ! -f $build/CMakeCache.txt ]]; then  # configured as scripts/build.sh does
    cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=RelWithDebInfo "$@" >/dev/null
  elif [[ $# -gt 0 ]]; then
    cmake "$build" "$@" >/dev/null
  fi
  exec cmake --build "$build" -j "$(nproc)" --target quick
fi
"$root/scripts/build.sh" "$@"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 900
