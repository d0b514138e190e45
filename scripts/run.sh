#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs what is missing, builds, and runs
# the pipeline on a recipe (default: recipes/default.yaml). Extra arguments go to
# `sylva run` (e.g. --jobs 2, --set ecosystem.steps=100, -o DIR).
#
#   scripts/run.sh
#   scripts/run.sh recipes/ci.yaml --jobs 2
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >&2
recipe=recipes/default.yaml
if [ $# -gt 0 ] && [[ "$1" != -* ]]; then recipe=$1; shift; fi
exec build/bin/sylva run "$recipe" "$@"
