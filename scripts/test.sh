#!/usr/bin/env bash
# Installs missing dependencies, builds, and runs the whole test suite with CTest.
# The exit code is the suite's. Tests that need ../shared/data skip when it is absent.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=${VMAP_BUILD_DIR:-$root/build}
"$root/scripts/build.sh" "$@"
cd "$build"
ctest --output-on-failure -j "$(nproc)" --timeout 900
