#!/usr/bin/env bash
# farm.slurm_parts_e2e: farm-parallel generation against a real single-node Slurm
# (scripts/slurm-local.sh). Submits recipes/ci.yaml with the cover regenerated on demand and
# 4 page rows in 4 parts (the arrays farm/terrain.sbatch and farm/scene.sbatch, 1 CPU per
# task): checks that at least 2 scene part tasks ran at the same time, cancels one, resumes
# (`sylva farm resume` generates the missing part again, then the assembly, the frames and
# the writers), and checks that the terrain, the scene (index and pages), the frames and
# the writers' files are byte-identical to a local `sylva run`, that the farm dataset is up
# to date for a local run and that no temporary is left. Exit 77 (ctest SKIP) when Slurm
# cannot start.
#
#   slurm_parts_e2e.sh SOURCE_DIR BIN_DIR
set -euo pipefail
SRC=$1
BIN=$2
# shellcheck source=slurm_common.sh
source "$(dirname "$0")/slurm_common.sh"

SETS=(--set render.frames=1-4 --set terrain.ground_cover.store_instances=false --set quadtree.page_width=5)
ds=$W/ds
out=$("$BIN/sylva" farm submit "$SRC/recipes/ci.yaml" --scheduler slurm --chunk 2 --cpus-per-task 1 \
        --parts 4 "${SETS[@]}" -o "$ds")
echo "$out"
terrain_job=$(sed -n 's/^terrain parts array job \([0-9]*\) (4 parts)$/\1/p' <<<"$out")
scene_job=$(sed -n 's/^scene parts array job \([0-9]*\) (4 parts)$/\1/p' <<<"$out")
assemble_job=$(sed -n 's/^assemble job \([0-9]*\)$/\1/p' <<<"$out")
render_job=$(sed -n 's/^render array job \([0-9]*\)$/\1/p' <<<"$out")
[ -n "$terrain_job" ] && [ -n "$scene_job" ] && [ -n "$assemble_job" ] && [ -n "$render_job" ] ||
  fail "no job ids in: $out"

# Watch the parts' array: the most tasks running at once, and cancel the first one seen
# running once two run together (or, if they never overlap, fail).
most=0
cancelled=""
for _ in $(seq 3000); do
  running=$(squeue -h -r -j "$scene_job" -t RUNNING -o %i 2>/dev/null || true)
  n=$(grep -c . <<<"$running" || true)
  [ "$n" -gt "$most" ] && most=$n
  if [ "$n" -ge 2 ] && [ -z "$cancelled" ]; then
    cancelled=$(head -n1 <<<"$running")
    scancel "$cancelled"
  fi
  [ -n "$(squeue -h -j "$scene_job" -o %i 2>/dev/null)" ] || break
  sleep 0.05
done
[ "$most" -ge 2 ] || fail "no two scene part tasks ran at once (most: $most; logs: $(tail -n 5 "$ds"/farm/logs/scene-*.log 2>/dev/null))"
[ -n "$cancelled" ] || fail "no scene part task was cancelled"
echo "scene part tasks at once: $most; cancelled $cancelled"
wait_job "$assemble_job" 300
wait_job "$render_job" 300
[ ! -f "$ds/quadtree/scene.sylvascene" ] || fail "the scene was assembled without the cancelled part"

res=$("$BIN/sylva" farm resume "$SRC/recipes/ci.yaml" "${SETS[@]}" -o "$ds")
echo "$res"
grep -q '^generation again: generate job' <<<"$res" || fail "resume did not generate again: $res"
again=$(sed -n 's/^render array job \([0-9]*\)$/\1/p' <<<"$res")
writers=$(sed -n 's/^dataset writers job \([0-9]*\)$/\1/p' <<<"$res")
[ -n "$again" ] && [ -n "$writers" ] || fail "resume queued no frames or writers: $res"
wait_job "$again" 600
wait_job "$writers" 300

"$BIN/sylva" run "$SRC/recipes/ci.yaml" "${SETS[@]}" -o "$W/other" -q
[ -f "$ds/quadtree/scene.sylvascene" ] || fail "no scene after resume (logs: $(tail -n 20 "$ds"/farm/logs/*.log))"
(cd "$W/other" && find terrain quadtree -type f ! -name _stage.json | sort) > "$W/local.list"
(cd "$ds" && find terrain quadtree -type f ! -name _stage.json | sort) > "$W/farm.list"
for k in 0 1 2 3; do
  [ -f "$ds/farm/terrain-parts/part-$k-of-4/part.sylvatiles" ] || fail "terrain part $k has no record"
done
cmp -s "$W/local.list" "$W/farm.list" || fail "scene files differ: $(diff "$W/local.list" "$W/farm.list")"
while read -r f; do cmp -s "$ds/$f" "$W/other/$f" || fail "$f differs from the local run's"; done < "$W/local.list"
for f in 1 2 3 4; do
  name=$(printf 'frame.%04d.exr' $f)
  cmp -s "$ds/render/ci/$name" "$W/other/render/ci/$name" || fail "frame $f differs from the local run"
done
for f in coco.json transforms.json colmap/sparse/0/points3D.bin masks/instance.0002.png; do
  cmp -s "$ds/render/ci/$f" "$W/other/render/ci/$f" || fail "$f differs from the local run's"
done
# The farm-built dataset is up to date for a plain local run (same fingerprints).
"$BIN/sylva" run "$SRC/recipes/ci.yaml" "${SETS[@]}" -o "$ds" --render-chunk 2 --progress plain 2>&1 | tee "$W/rerun.log" >/dev/null
grep -Eq '^total +0 ' "$W/rerun.log" || fail "a local rerun of the farm dataset ran nodes: $(grep -A12 '^stage' "$W/rerun.log")"
left=$(find "$ds" -name '*.tmp-*')
[ -z "$left" ] || fail "temporaries left: $left"
for s in "$ds"/farm/*.sbatch; do bash -n "$s" || fail "bash -n $s"; done
rm -rf "$W/ds" "$W/other"
echo "PASS: 4 terrain and 4 scene parts via Slurm ($most at once, $cancelled cancelled and regenerated), identical to a local run"
