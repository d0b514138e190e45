#!/usr/bin/env bash
# Runs every fuzz target of a fuzz build for a few seconds each (CI: "run briefly").
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang \
#         -DSYLVA_BUILD_FUZZ=ON && cmake --build build-fuzz --target fuzz_lsystem_grammar \
#         fuzz_lsystem_rule fuzz_module_string
#   tests/fuzz/run_fuzzers.sh build-fuzz 30
# Exit status is non-zero if any target finds a crash (its reproducer is left in BUILD_DIR).
set -euo pipefail
build=${1:?usage: run_fuzzers.sh BUILD_DIR [SECONDS]}
build=$(cd "$build" && pwd)   # the targets run from inside it, so the path must be absolute
seconds=${2:-10}
here=$(cd "$(dirname "$0")" && pwd)
status=0
for name in fuzz_lsystem_grammar fuzz_lsystem_rule fuzz_module_string; do
  exe=$(find "$build" -type f -name "$name" -perm -u+x | head -n 1)
  if [ -z "$exe" ]; then echo "run_fuzzers: $name not built in $build" >&2; status=1; continue; fi
  work="$build/fuzz-corpus/$name"
  mkdir -p "$work"
  echo "== $name (${seconds}s)"
  (cd "$build" && "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      "$work" "$here/corpus/$name") || status=1
done
exit $status
