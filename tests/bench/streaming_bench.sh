#!/usr/bin/env bash
# Issue 16's render targets, measured in one run: one render process per forest size, the
# same shot settings (random cameras over forest of the same densities), figures side by side.
#
#   tests/bench/streaming_bench.sh [OUT] [RECIPE | NAME=DATASET ...]    # default: default landscape
#
# For each recipe it generates the dataset (sylva run; stages already up to date are
# skipped); NAME=DATASET renders an existing dataset directory instead, read-only (its frames
# go to OUT/NAME-render-Q), e.g. to compare two sylva-render builds on the same data
# (SYLVA_BIN=dir-with-sylva-render). Then it runs sylva-render on it twice (quality high and
# low, frames 1-8) under /usr/bin/time -v and prints: peak RSS of the render process, time to
# first frame (process start → its first frame's EXR written), the median frame time of the
# other frames (the renderer's log), the median triangles drawn per frame (view and shadow
# maps, from the same log: what the views hold), and the pages and meshes the streaming
# renderer read and released. Ratios are against the first recipe: views of similar density
# draw similar triangles. Record the figures with the machine in BENCHMARKS.md.
# SYLVA_BENCH_FRAMES picks other frames; SYLVA_BENCH_SET='--set render.KEY=VALUE ...' adds
# settings to every render.
# The recipes' shots differ (default and landscape: random cameras; region: a path), so set
# one camera for all, the two that BENCHMARKS.md records:
#   SYLVA_BENCH_SET="--set render.camera.mode=random"        # a jump at every frame: frames 1-8
#   SYLVA_BENCH_FRAMES=101-116 SYLVA_BENCH_SET="--set render.camera.mode=path"   # walking
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${SYLVA_BIN:-$ROOT/build/bin}
OUT=${1:-/tmp/sylva-streaming-bench}
shift || true
RECIPES=("$@")
[ ${#RECIPES[@]} -gt 0 ] || RECIPES=(default landscape)
FRAMES=${SYLVA_BENCH_FRAMES:-1-8}
mkdir -p "$OUT"

median() { sort -n | awk '{a[NR]=$1} END {if (NR == 0) print "nan"; else if (NR % 2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }

printf '%-10s %-5s %10s %10s %10s %10s %12s %s\n' recipe q "RSS MiB" "TTFF s" "steady ms" "M tris" "dataset MiB" "stream (last frame)"
declare -A base_rss base_ttff base_steady base_tris
for recipe in "${RECIPES[@]}"; do
  if [[ $recipe == *=* ]]; then
    dataset=${recipe#*=} recipe=${recipe%%=*}
    [ -f "$dataset/recipe.lock.yaml" ] || { echo "$dataset: no recipe.lock.yaml (not a dataset)" >&2; exit 2; }
    shots=$OUT/$recipe-render
  else
    dataset=$OUT/$recipe
    "$BIN/sylva" run "$ROOT/recipes/$recipe.yaml" -o "$dataset" -q >"$OUT/$recipe.run.log" 2>&1 ||
      { echo "sylva run $recipe failed: $OUT/$recipe.run.log" >&2; exit 1; }
    shots=$dataset/render/bench
  fi
  mib=$(du -sbL --exclude=render "$dataset/" | awk '{printf "%.1f", $1 / 1048576}')
  for q in high low; do
    shot=$shots-$q
    rm -rf "$shot"
    log=$OUT/$recipe-$q.log
    start=$(date +%s.%N)
    (cd "$dataset" && /usr/bin/time -v -o "$OUT/$recipe-$q.time" "$BIN/sylva-render" \
      --recipe recipe.lock.yaml --scene quadtree/scene.sylvascene --materials materials/materials.json \
      --frames "$FRAMES" --set render.quality=$q ${SYLVA_BENCH_SET:-} -o "$shot" >"$log" 2>&1) ||
      { echo "sylva-render failed: $log" >&2; exit 1; }
    first=$(stat -c '%.6Y' "$(ls "$shot"/frame.*.exr | head -1)")
    ttff=$(awk -v a="$start" -v b="$first" 'BEGIN {printf "%.2f", b - a}')
    rss=$(awk -F': ' '/Maximum resident set size/ {printf "%.0f", $2 / 1024}' "$OUT/$recipe-$q.time")
    steady=$(grep -o 'frame [0-9]*: [0-9]* ms' "$log" | awk 'NR > 1 {print $3}' | median)
    tris=$(grep -o 'frame [0-9]*: [0-9]* ms, [0-9.]* M triangles' "$log" | awk 'NR > 1 {print $5}' | median)
    stream=$(grep 'stream:' "$log" | tail -1 | sed 's/.*stream: //')
    printf '%-10s %-5s %10s %10s %10s %10s %12s %s\n' "$recipe" "$q" "$rss" "$ttff" "$steady" "$tris" "$mib" "$stream"
    if [ -z "${base_rss[$q]:-}" ]; then
      base_rss[$q]=$rss base_ttff[$q]=$ttff base_steady[$q]=$steady base_tris[$q]=$tris
    else
      awk -v r="$rss" -v t="$ttff" -v s="$steady" -v m="$tris" -v R="${base_rss[$q]}" -v T="${base_ttff[$q]}" \
        -v S="${base_steady[$q]}" -v M="${base_tris[$q]}" \
        'BEGIN {printf "%-10s %-5s %10.2fx %9.2fx %9.2fx %9.2fx   (vs %s)\n", "  ratio", "", r / R, t / T, s / S, m / M, "the first recipe"}'
    fi
  done
done
