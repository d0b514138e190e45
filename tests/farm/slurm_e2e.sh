#!/usr/bin/env bash
# farm.slurm_e2e: `sylva farm` against a real single-node Slurm (scripts/slurm-local.sh).
# Submits recipes/ci.yaml with 6 stepped frames (1-11:2, so chunks of 2 are lists such as
# "1,3") in chunks of 2, cancels one running render task, resumes, and checks that every
# frame exists and is byte-identical to a local `sylva run`, that cameras.json (merged by
# tasks that finished in any order) is byte-identical too, that no temporary is left and
# that the job scripts parse, and that the dataset writers' job, queued after the whole
# array (and again by resume), writes the same COLMAP/COCO/nerfstudio/mask files as the local run.
# Exit 77 (ctest SKIP) when Slurm cannot be started here.
#
#   slurm_e2e.sh SOURCE_DIR BIN_DIR
set -euo pipefail
SRC=$1
BIN=$2
# shellcheck source=slurm_common.sh
source "$(dirname "$0")/slurm_common.sh"

ds=$W/ds
out=$("$BIN/sylva" farm submit "$SRC/recipes/ci.yaml" --scheduler slurm --chunk 2 \
        --cpus-per-task 1 --set render.frames=1-11:2 -o "$ds")
echo "$out"
render_job=$(sed -n 's/^render array job \([0-9]*\)$/\1/p' <<<"$out")
gen_job=$(sed -n 's/^generate job \([0-9]*\)$/\1/p' <<<"$out")
[ -n "$render_job" ] && [ -n "$gen_job" ] || fail "no job ids in: $out"

# Cancel the first render task seen running.
cancelled=""
for _ in $(seq 300); do
  running=$(squeue -h -r -j "$render_job" -t RUNNING -o %i 2>/dev/null | head -n1)
  if [ -n "$running" ]; then scancel "$running"; cancelled=$running; break; fi
  [ -n "$(squeue -h -j "$gen_job,$render_job" -o %i 2>/dev/null)" ] || break
  sleep 0.2
done
[ -n "$cancelled" ] || fail "no render task was seen running (logs: $(cat "$ds"/farm/logs/*.log 2>/dev/null | tail -20))"
echo "cancelled $cancelled"
wait_job "$render_job" 300
"$BIN/sylva" farm status "$SRC/recipes/ci.yaml" --set render.frames=1-11:2 -o "$ds"
res=$("$BIN/sylva" farm resume "$SRC/recipes/ci.yaml" --set render.frames=1-11:2 -o "$ds")
echo "$res"
again=$(sed -n 's/^render array job \([0-9]*\)$/\1/p' <<<"$res")
[ -n "$again" ] && wait_job "$again" 300
# The writers' job of the submission was cancelled with the failed array; resume queued
# another after the new array.
writers=$(sed -n 's/^dataset writers job \([0-9]*\)$/\1/p' <<<"$res")
[ -n "$writers" ] || fail "resume queued no dataset writers job: $res"
wait_job "$writers" 300

# A local run of the same frames: every farm frame byte-identical.
"$BIN/sylva" run "$SRC/recipes/ci.yaml" --set render.frames=1-11:2 -o "$W/other" -q
for f in 1 3 5 7 9 11; do
  name=$(printf 'frame.%04d.exr' $f)
  [ -f "$ds/render/ci/$name" ] || fail "frame $f missing (logs: $(tail -n 20 "$ds"/farm/logs/*.log))"
  cmp -s "$ds/render/ci/$name" "$W/other/render/ci/$name" || fail "frame $f differs from the local run"
done
cmp -s "$ds/render/ci/cameras.json" "$W/other/render/ci/cameras.json" ||
  fail "cameras.json differs from the local run's"
# The writers' files list every frame of the shot and equal the local run's byte for byte.
for f in coco.json transforms.json masks/instances.json masks/semantic.0011.png masks/instance.0001.png \
         depth/depth.0005.png colmap/sparse/0/cameras.bin colmap/sparse/0/images.bin \
         colmap/sparse/0/points3D.bin colmap/sparse/0/images.txt colmap/sparse/0/points3D.txt; do
  [ -f "$ds/render/ci/$f" ] || fail "$f missing (logs: $(tail -n 20 "$ds"/farm/logs/dataset-*.log 2>/dev/null))"
  cmp -s "$ds/render/ci/$f" "$W/other/render/ci/$f" || fail "$f differs from the local run's"
done
[ "$(grep -c '"file_path"' "$ds/render/ci/transforms.json")" -eq 6 ] || fail "transforms.json does not list 6 frames"
grep -q '^0 1,3$' "$ds/farm/chunks.txt" || fail "chunks.txt: $(cat "$ds/farm/chunks.txt")"
left=$(find "$ds" -name '*.tmp-*')
[ -z "$left" ] || fail "temporaries left: $left"
for s in "$ds"/farm/*.sbatch; do bash -n "$s" || fail "bash -n $s"; done
status=$("$BIN/sylva" farm status "$SRC/recipes/ci.yaml" --set render.frames=1-11:2 -o "$ds")
grep -q "done        6" <<<"$status" || fail "status after resume: $status"
rm -rf "$W/ds" "$W/other"
echo "PASS: 6 stepped frames via Slurm (task $cancelled cancelled and resumed), identical to a local run"
