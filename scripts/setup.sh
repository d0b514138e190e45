#!/usr/bin/env bash
# Installs every Debian package Sylva needs (only what is missing), then configures and
# builds. Idempotent: a second run installs nothing and rebuilds only what changed.
#
#   scripts/setup.sh            # packages + Release build in build/
#   SYLVA_BUILD_DIR=b scripts/setup.sh
#   SYLVA_SKIP_BUILD=1 scripts/setup.sh   # packages only
set -euo pipefail
cd "$(dirname "$0")/.."

# Build and library packages (see ../shared/reference/dependencies.md for why each).
PACKAGES=(
  cmake ninja-build g++ pkgconf git
  libyaml-cpp-dev libglm-dev libcli11-dev libtbb-dev libgtest-dev libgmock-dev
  libtinygltf-dev nlohmann-json3-dev libstb-dev
  libdraco-dev draco libeigen3-dev libmeshoptimizer-dev libxxhash-dev
  libopenimageio-dev openimageio-tools libopenexr-dev openexr libimath-dev
  libosmesa6-dev libegl-dev libegl-mesa0 python3-glad
  libassimp-dev
  libpng-dev   # sylva-dataset writes its PNGs with libpng directly (OIIO takes 0.3 s to load)
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} package(s): ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get -o DPkg::Lock::Timeout=600 install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

[ "${SYLVA_SKIP_BUILD:-0}" = 1 ] && exit 0

BUILD_DIR=${SYLVA_BUILD_DIR:-build}
BUILD_TYPE=${SYLVA_BUILD_TYPE:-Release}
if [ ! -f "$BUILD_DIR/build.ninja" ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="$BUILD_TYPE" ${SYLVA_CMAKE_ARGS:-} >/dev/null
fi
cmake --build "$BUILD_DIR" -j "$(nproc)"
