#!/usr/bin/env bash
# Issue 17's export-compression targets: sylva-export's Draco and quantised meshopt files
# against the peers on the same scene, side by side in one run:
#   Draco   size <= 0.9 x `gltf-transform draco`, time <= 0.5 x its time
#   meshopt size <= 1.05 x `gltfpack -cc`,         time <= 0.5 x its time
#
#   tests/bench/export_peers_bench.sh [DATASET] [OUT]
#
# DATASET: a generated dataset (quadtree/scene.sylvascene, materials/, recipe.lock.yaml);
# default: `sylva run recipes/default.yaml -o OUT/dataset --skip render` (the driver reruns
# nothing when that dataset is current). The peers are installed from npm, pinned, into a
# cache folder (SYLVA_PEERS_DIR, default ~/.cache/sylva-export-peers) the first time.
# sylva-export writes OUT/sylva-{none,draco,meshopt}.glb from the dataset's scene; the peers
# compress OUT/sylva-none.glb (the same forest, float32 and uncompressed). Each command runs
# SYLVA_BENCH_REPS times (default 1; the median of wall and of CPU = user + sys is shown).
# The uncompressed file is sylva-export's default (no TANGENT, like its Draco and meshopt
# files: export.tangents false), so both sides compress the same vertices; with
# SYLVA_BENCH_TANGENTS=1 all three Sylva files keep TANGENT (and so do the peers').
# Times are the whole process (sylva-export includes reading the dataset's meshes;
# the peers include reading the 0.7 GB uncompressed file). SYLVA_THREADS (default 0 = all
# cores) is sylva-export's --threads; gltfpack and gltf-transform draco run on one core.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${SYLVA_BIN:-$ROOT/build/bin}
OUT=${2:-/tmp/sylva-export-peers-bench}
DATA=${1:-$OUT/dataset}
REPS=${SYLVA_BENCH_REPS:-1}
THREADS=${SYLVA_THREADS:-0}
PEERS=${SYLVA_PEERS_DIR:-$HOME/.cache/sylva-export-peers}
GLTFPACK_VERSION=1.3.0
GLTF_TRANSFORM_VERSION=4.5.1

die() { echo "export_peers_bench: $*" >&2; exit 2; }
for tool in node npm /usr/bin/time; do command -v "$tool" >/dev/null || die "$tool is required"; done
[ -x "$BIN/sylva-export" ] || die "no $BIN/sylva-export (set SYLVA_BIN to the build's bin/)"
mkdir -p "$OUT"

# ---- the peers, pinned, installed once
installed() {  # package, version
  local f="$PEERS/node_modules/$1/package.json"
  [ -f "$f" ] && node -e "process.exit(require('$f').version === '$2' ? 0 : 1)"
}
if ! installed gltfpack "$GLTFPACK_VERSION" || ! installed @gltf-transform/cli "$GLTF_TRANSFORM_VERSION"; then
  echo "installing gltfpack@$GLTFPACK_VERSION @gltf-transform/cli@$GLTF_TRANSFORM_VERSION into $PEERS"
  mkdir -p "$PEERS"
  npm install --prefix "$PEERS" --no-audit --no-fund --loglevel=error \
    "gltfpack@$GLTFPACK_VERSION" "@gltf-transform/cli@$GLTF_TRANSFORM_VERSION" >/dev/null
fi
GLTFPACK=$PEERS/node_modules/.bin/gltfpack
GLTF_TRANSFORM=$PEERS/node_modules/.bin/gltf-transform

# ---- the dataset
if [ ! -f "$DATA/quadtree/scene.sylvascene" ]; then
  [ "$#" -ge 1 ] && die "$DATA holds no quadtree/scene.sylvascene"
  [ -x "$BIN/sylva" ] || die "no $BIN/sylva to generate the default recipe"
  echo "generating the default recipe into $DATA"
  "$BIN/sylva" run "$ROOT/recipes/default.yaml" -o "$DATA" --skip render -q
fi
SCENE=$DATA/quadtree/scene.sylvascene
# sylva-export's current defaults, not the dataset's lock file: a dataset made before a
# change of the export defaults pins the old ones (its recipe hash only names the file)
EXTRA=()
[ "${SYLVA_BENCH_TANGENTS:-0}" = 1 ] && EXTRA+=(--set export.tangents=true)

median() { sort -n | awk '{a[NR]=$1} END {if (NR == 0) print "nan"; else if (NR % 2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }

# timed LABEL OUTPUT_FILE COMMAND...: runs REPS times; sets size_LABEL, wall_LABEL, cpu_LABEL
timed() {
  local label=$1 file=$2
  shift 2
  local walls=() cpus=() log=$OUT/$label.log tfile=$OUT/$label.time
  for _ in $(seq "$REPS"); do
    rm -f "$file"
    /usr/bin/time -f '%e %U %S' -o "$tfile" "$@" >"$log" 2>&1 || die "$label failed (see $log)"
    [ -s "$file" ] || die "$label wrote no $file (see $log)"
    walls+=("$(awk '{print $1}' "$tfile")")
    cpus+=("$(awk '{print $2 + $3}' "$tfile")")
  done
  printf -v "size_$label" '%s' "$(stat -c %s "$file")"
  printf -v "wall_$label" '%s' "$(printf '%s\n' "${walls[@]}" | median)"
  printf -v "cpu_$label" '%s' "$(printf '%s\n' "${cpus[@]}" | median)"
}

export_sylva() {  # compression
  timed "sylva_$1" "$OUT/sylva-$1.glb" "$BIN/sylva-export" --scene "$SCENE" "${EXTRA[@]}" \
    --compression "$1" --threads "$THREADS" -o "$OUT/sylva-$1.glb"
}
export_sylva none
export_sylva draco
export_sylva meshopt
timed gltf_transform_draco "$OUT/gltf-transform-draco.glb" \
  "$GLTF_TRANSFORM" draco "$OUT/sylva-none.glb" "$OUT/gltf-transform-draco.glb"
timed gltfpack_cc "$OUT/gltfpack-cc.glb" "$GLTFPACK" -cc -i "$OUT/sylva-none.glb" -o "$OUT/gltfpack-cc.glb"

# ---- the table
cores=$(nproc)
echo
echo "scene $SCENE (tangents: ${SYLVA_BENCH_TANGENTS:-0}); $(uname -m), $cores cores ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')); sylva-export --threads $THREADS; median of $REPS run(s)"
echo "versions: $("$BIN/sylva-export" --version 2>/dev/null | head -1), gltfpack $GLTFPACK_VERSION, @gltf-transform/cli $GLTF_TRANSFORM_VERSION"
printf '%-24s %10s %9s %9s\n' file MB "wall s" "CPU s"
row() { printf '%-24s %10.2f %9.2f %9.2f\n' "$1" "$(awk -v b="$2" 'BEGIN {print b / 1e6}')" "$3" "$4"; }
row "sylva none" "$size_sylva_none" "$wall_sylva_none" "$cpu_sylva_none"
row "sylva draco" "$size_sylva_draco" "$wall_sylva_draco" "$cpu_sylva_draco"
row "gltf-transform draco" "$size_gltf_transform_draco" "$wall_gltf_transform_draco" "$cpu_gltf_transform_draco"
row "sylva meshopt" "$size_sylva_meshopt" "$wall_sylva_meshopt" "$cpu_sylva_meshopt"
row "gltfpack -cc" "$size_gltfpack_cc" "$wall_gltfpack_cc" "$cpu_gltfpack_cc"
echo
ratio() { awk -v a="$1" -v b="$2" 'BEGIN {printf "%.3f", a / b}'; }
verdict() { awk -v r="$1" -v t="$2" 'BEGIN {print (r <= t) ? "ok" : "MISSED"}'; }
printf '%-30s %8s %8s %8s\n' "ratio (sylva / peer)" size wall CPU
for pair in "draco gltf_transform_draco 0.9" "meshopt gltfpack_cc 1.05"; do
  read -r ours peer size_target <<<"$pair"
  eval "s=\$size_sylva_$ours w=\$wall_sylva_$ours c=\$cpu_sylva_$ours ps=\$size_$peer pw=\$wall_$peer pc=\$cpu_$peer"
  rs=$(ratio "$s" "$ps") rw=$(ratio "$w" "$pw") rc=$(ratio "$c" "$pc")
  printf '%-30s %8s %8s %8s   size <= %s: %s, wall <= 0.5: %s\n' "$ours vs ${peer//_/ }" "$rs" "$rw" "$rc" \
    "$size_target" "$(verdict "$rs" "$size_target")" "$(verdict "$rw" 0.5)"
done
