#!/usr/bin/env bash
# Issue 18's writers target: sylva-dataset's time per frame against sylva-render's on the same
# shot (target: <= 15 % of the render time per frame at 1400x780).
#
#   tests/bench/writers_bench.sh [DATASET] [OUT]   # default: /tmp/def16 (the default recipe)
#
# DATASET is a generated dataset with a rendered shot render/main (recipe.lock.yaml,
# quadtree/, materials/, ecosystem/plants.csv). The script copies the shot's frames into a
# scratch shot under OUT and runs, each REPS times (median reported):
#   - sylva-dataset with every format (camera mode overridden to fixed so that flow is
#     computed for all but the last frame, as for a camera path; random cameras skip it);
#   - sylva-dataset with one format at a time;
#   - sylva-render of the same frames and quality (its per-frame log times), unless
#     SYLVA_BENCH_RENDER=0.
# Figures: the writers' time inside the process (their log line) and the process wall time
# (it adds ~0.3 s of dynamic linking and recipe loading, once per shot), per frame.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${SYLVA_BIN:-$ROOT/build/bin}
DATA=${1:-/tmp/def16}
OUT=${2:-/tmp/sylva-writers-bench}
REPS=${SYLVA_BENCH_REPS:-3}
THREADS=${SYLVA_THREADS:-0}
SHOT=$DATA/render/main
[ -f "$SHOT/cameras.json" ] || { echo "no rendered shot in $SHOT" >&2; exit 1; }
mkdir -p "$OUT"
frames=$(ls "$SHOT" | grep -c '^frame\.[0-9]*\.exr$')
median() { sort -n | awk '{a[NR]=$1} END {if (NR == 0) print "nan"; else if (NR % 2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }

scratch=$OUT/shot
rm -rf "$scratch"
mkdir -p "$scratch"
cp "$SHOT"/frame.*.exr "$SHOT"/frame.*.png "$SHOT"/cameras.json "$SHOT"/classes.json "$scratch"/

run_writers() {  # label, extra args...
  local label=$1
  shift
  local inside=() wall=()
  for _ in $(seq "$REPS"); do
    local start end log=$OUT/$label.log
    start=$(date +%s.%N)
    "$BIN/sylva-dataset" --recipe "$DATA/recipe.lock.yaml" --plants "$DATA/ecosystem/plants.csv" \
      -o "$scratch" --threads "$THREADS" "$@" >"$log" 2>&1 || { echo "sylva-dataset failed: $log" >&2; exit 1; }
    end=$(date +%s.%N)
    inside+=("$(grep -o 'in [0-9.]* s:' "$log" | awk '{print $2}')")
    wall+=("$(awk -v a="$start" -v b="$end" 'BEGIN {print b - a}')")
  done
  local i w
  i=$(printf '%s\n' "${inside[@]}" | median)
  w=$(printf '%s\n' "${wall[@]}" | median)
  printf '%-10s %8.3f %8.3f %10.0f %10.0f\n' "$label" "$i" "$w" "$(awk -v x="$i" -v n="$frames" 'BEGIN {print 1000 * x / n}')" \
    "$(awk -v x="$w" -v n="$frames" 'BEGIN {print 1000 * x / n}')"
  eval "last_inside=$i last_wall=$w"
}

echo "shot $SHOT: $frames frames, $(jq -r '.frames[0] | "\(.width)x\(.height)"' "$SHOT/cameras.json" 2>/dev/null || echo '?'), threads $THREADS ($(nproc) cores), $REPS runs each (median)"
printf '%-10s %8s %8s %10s %10s\n' formats "run s" "wall s" "run ms/f" "wall ms/f"
for f in colmap nerf masks coco flow; do run_writers "$f" --set "dataset.formats=[$f]" --set render.camera.mode=fixed; done
run_writers all --set render.camera.mode=fixed
[ "${SYLVA_BENCH_RENDER:-1}" != 0 ] || exit 0

# The render and the writers of the same frames, alternately, so that both meet the same load
# on a shared machine: the ratio of each pair, and of the fastest of each.
rshot=$OUT/render
quality=$(grep -A200 '^render:' "$DATA/recipe.lock.yaml" | grep -m1 '^  quality:' | awk '{print $2}' | tr -d '"')
render_all=() writers_all=() ratios=()
for _ in $(seq "$REPS"); do
  rm -rf "$rshot"
  (cd "$DATA" && "$BIN/sylva-render" --recipe recipe.lock.yaml --scene quadtree/scene.sylvascene \
    --materials materials/materials.json --frames "1-$frames" -o "$rshot" --threads "$THREADS" >"$OUT/render.log" 2>&1) ||
    { echo "sylva-render failed: $OUT/render.log" >&2; exit 1; }
  # steady frames: all but the first (which loads the scene)
  r=$(grep -o 'frame [0-9]*: [0-9]* ms' "$OUT/render.log" | awk '$2 != "1:" {print $3}' | median)
  REPS=1 run_writers pair --set render.camera.mode=fixed >/dev/null
  w=$(awk -v x="$last_wall" -v n="$frames" 'BEGIN {print 1000 * x / n}')
  render_all+=("$r") writers_all+=("$w") ratios+=("$(awk -v w="$w" -v r="$r" 'BEGIN {print 100 * w / r}')")
done
rmin=$(printf '%s\n' "${render_all[@]}" | sort -n | head -1)
wmin=$(printf '%s\n' "${writers_all[@]}" | sort -n | head -1)
echo "render ($quality) steady frame ms: ${render_all[*]}; writers (all formats, process wall) ms/frame: ${writers_all[*]}"
printf 'writers / render per frame: median of pairs %.1f %%, fastest of each %.1f %% (target <= 15 %%)\n' \
  "$(printf '%s\n' "${ratios[@]}" | median)" "$(awk -v w="$wmin" -v r="$rmin" 'BEGIN {print 100 * w / r}')"
