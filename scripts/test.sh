#!/usr/bin/env bash
# Runs every test of Sylva on a fresh Debian 12 machine: installs the packages (build and
# test-only), builds, installs the npm validators the tests call (gltf-validator,
# glTF-Transform, three.js + Playwright for headless Chromium), runs ctest, then runs every
# libFuzzer target briefly (clang builds them; skipped with a message without clang).
#
#   scripts/test.sh                 # everything
#   scripts/test.sh -R lsystem      # extra arguments go to ctest
#   SYLVA_FUZZ_SECONDS=0 scripts/test.sh   # no fuzzing
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

scripts/setup.sh

# ---- test-only packages: Node.js for the JS validators, Chromium for three.js, COLMAP
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
need=()
command -v node >/dev/null 2>&1 || need+=(nodejs)
command -v npm >/dev/null 2>&1 || need+=(npm)
if ls tests/export/package.json >/dev/null 2>&1; then
  command -v chromium >/dev/null 2>&1 || need+=(chromium)
fi
command -v clang++ >/dev/null 2>&1 || need+=(clang)
# COLMAP 3.8 (CPU SIFT, headless with QT_QPA_PLATFORM=offscreen) reads and re-triangulates the
# COLMAP models of the dataset writers (tests/writers).
command -v colmap >/dev/null 2>&1 || need+=(colmap)
# sqlite3 maps the written COLMAP image ids to the ones colmap's feature_extractor gave (by name).
command -v sqlite3 >/dev/null 2>&1 || need+=(sqlite3)
dpkg-query -W -f='${Status}' libclang-rt-14-dev 2>/dev/null | grep -q "install ok installed" || need+=(libclang-rt-14-dev)
if [ ${#need[@]} -gt 0 ]; then
  echo "test: installing ${need[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi

# ---- npm packages of the external validators (pinned by their package-lock.json)
for dir in tests/validators tests/export stages/export/viewer; do
  if [ -f "$dir/package.json" ]; then
    if [ ! -d "$dir/node_modules" ] || [ "$dir/package.json" -nt "$dir/node_modules" ]; then
      echo "test: npm install in $dir"
      if [ -f "$dir/package-lock.json" ]; then
        (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error >/dev/null)
      else
        (cd "$dir" && npm install --no-audit --no-fund --loglevel=error >/dev/null)
      fi
      touch "$dir/node_modules"
    fi
  fi
done
export NO_COLOR=1 FORCE_COLOR=0

# ---- unit, stage, end-to-end and validator tests
ctest --test-dir build --output-on-failure -j "$(nproc)" "$@"

# ---- fuzzing: every libFuzzer target for a few seconds (a crash, hang or OOM fails the run)
# One target per parser and reader (tests/fuzz/README.md); the reproducers of past findings
# (tests/fuzz/regressions/) replay first. The build holds only what the targets need.
FUZZ_SECONDS=${SYLVA_FUZZ_SECONDS:-10}
if [ "$#" -eq 0 ] && [ "$FUZZ_SECONDS" != 0 ]; then
  if command -v clang++ >/dev/null 2>&1; then
    if [ ! -f build-fuzz/build.ninja ]; then
      CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DSYLVA_BUILD_FUZZ=ON -DSYLVA_ONLY="lsystem;materials;fuzz" -DSYLVA_BUILD_BENCH=OFF >/dev/null
    fi
    # shellcheck disable=SC2046
    cmake --build build-fuzz --target $(tests/fuzz/run_fuzzers.sh --list) -j "$(nproc)"
    tests/fuzz/run_fuzzers.sh build-fuzz "$FUZZ_SECONDS"
  else
    echo "fuzz: SKIPPED (clang++ not available)"
  fi
fi
