#!/usr/bin/env bash
# Runs every fuzz target of a fuzz build for a few seconds each (CI: "run briefly"), after
# replaying the reproducers of past findings (tests/fuzz/regressions/<target>/).
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
#     -DSYLVA_BUILD_FUZZ=ON -DSYLVA_ONLY="lsystem;materials;fuzz" -DSYLVA_BUILD_BENCH=OFF
#   cmake --build build-fuzz --target $(tests/fuzz/run_fuzzers.sh --list)
#   tests/fuzz/run_fuzzers.sh build-fuzz 30        # 30 s per target
#   tests/fuzz/run_fuzzers.sh build-fuzz 30 fuzz_scene fuzz_recipe   # some targets
#   tests/fuzz/run_fuzzers.sh --list               # the targets, one per line
# Exit status is non-zero if any target finds a crash, a hang (> 10 s on one input), an
# out-of-memory (> 2 GB, or one allocation > 512 MB) or fails to run; the reproducer is left in
# BUILD_DIR/fuzz-artifacts/<target>/ (commit it under tests/fuzz/regressions/<target>/).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# Every fuzz target (tests/fuzz/CMakeLists.txt; README.md says what each checks).
TARGETS="fuzz_lsystem_grammar fuzz_lsystem_rule fuzz_module_string fuzz_instance_list
fuzz_mesh_glb fuzz_sizes_table fuzz_plants_csv fuzz_scene fuzz_heightmap_exr fuzz_materials
fuzz_recipe fuzz_camera_path fuzz_parts"
if [ "${1:-}" = "--list" ]; then
  for t in $TARGETS; do echo "$t"; done
  exit 0
fi
build=${1:?usage: run_fuzzers.sh BUILD_DIR [SECONDS] [TARGET...] | --list}
build=$(cd "$build" && pwd)   # the targets run from inside it, so the path must be absolute
seconds=${2:-10}
shift $(( $# >= 2 ? 2 : 1 ))
[ $# -gt 0 ] && TARGETS="$*"
status=0
for name in $TARGETS; do
  exe="$build/bin/$name"
  [ -x "$exe" ] || exe=$(find "$build" -type f -name "$name" -perm -u+x | head -n 1)
  if [ -z "$exe" ]; then echo "run_fuzzers: $name not built in $build" >&2; status=1; continue; fi
  work="$build/fuzz-corpus/$name"
  artifacts="$build/fuzz-artifacts/$name/"
  mkdir -p "$work" "$artifacts"
  corpora=("$work" "$here/corpus/$name")
  [ -d "$here/regressions/$name" ] && corpora+=("$here/regressions/$name")
  echo "== $name (${seconds}s)"
  # The last line of libFuzzer's report (executions, corpus) is what the soak records.
  if ! (cd "$build" && "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
          -malloc_limit_mb=512 -artifact_prefix="$artifacts" -print_final_stats=1 "${corpora[@]}" \
          >"$build/fuzz-artifacts/$name.log" 2>&1); then
    status=1
    tail -n 40 "$build/fuzz-artifacts/$name.log" >&2
    echo "run_fuzzers: $name FAILED; reproducer in $artifacts" >&2
  fi
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "$build/fuzz-artifacts/$name.log" \
    | tr '\n' ' ' || true
  echo
done
exit $status
