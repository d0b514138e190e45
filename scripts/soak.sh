#!/usr/bin/env bash
# Soak test: every fuzz target for a long time under ASan + UBSan, then a kill/resume loop
# on the driver. Reports every finding and exits non-zero on any crash, hang, out-of-memory
# or dataset mismatch.
#
#   scripts/soak.sh [SECONDS_PER_TARGET] [KILL_ITERATIONS]
#   scripts/soak.sh 600        # 10 min per fuzz target, then 20 kill/resume iterations
#   scripts/soak.sh 600 0      # fuzzing only
#   scripts/soak.sh 0 50       # kill/resume only, 50 iterations
#
# Fuzzing (tests/fuzz/, tests/fuzz/README.md): each target of `run_fuzzers.sh --list` runs
# alone, under `nice -n 10`, for SECONDS with -timeout=10 (a hang), -rss_limit_mb=2048 and
# -malloc_limit_mb=512 (an out-of-memory, or one allocation sized from the file unchecked),
# on a corpus kept in SOAK_OUT/corpus/<target>/ (seeded from tests/fuzz/corpus/ and
# tests/fuzz/regressions/, so a second soak continues where the first stopped).
# The libFuzzer build (clang, ASan + UBSan, instrumented libraries) is FUZZ_BUILD; it is
# configured and built when it has no build.ninja. Reproducers of findings are left in
# SOAK_OUT/artifacts/<target>/; commit them under tests/fuzz/regressions/<target>/.
#
# Kill/resume: a clean reference run `sylva run RECIPE -o DIR`, then KILL_ITERATIONS times:
# start the same run in a fresh folder, SIGKILL its whole process group (driver and stage
# processes, as a node crash or a scheduler kill would) at a random time within the
# reference run's duration, 1 to 3 times in a row, then rerun it to completion. The resumed
# dataset must match the reference byte for byte (every file, and no extra or missing
# file: a leftover temporary counts), except logs/ and reports/, which carry timings, and the
# timing keys of the stage manifests (_stage.json: finished, run, seconds, mtime_ns). Every
# run happens in the same folder path, so path-dependent bytes cannot hide a mismatch. A
# rerun must finish within max(120 s, 10 x the reference); otherwise it is a hang.
#
# Environment:
#   FUZZ_BUILD=build-fuzz       libFuzzer build folder
#   SYLVA_BIN=build/bin         folder holding sylva and the stage executables (a copy is
#                               used, so that a rebuild during the soak cannot change them)
#   SOAK_OUT=soak-out           work folder; the report is SOAK_OUT/report.md
#   SOAK_TARGETS="a b"          fuzz only these targets
#   SOAK_FUZZ_FLAGS="..."       more libFuzzer flags (after the defaults, so they win)
#   SOAK_RECIPE=recipes/ci.yaml recipe of the kill/resume loop
#   SOAK_SEED=1                 seed of the kill times (bash $RANDOM)
#   SOAK_KILL=group             group: SIGKILL the driver and its stage processes; driver:
#                               only the driver (its stage processes run on, orphaned, while
#                               the rerun starts)
set -euo pipefail
# Bash reads a script as it runs it: run from a private copy, so that editing or checking
# out this file during a soak (hours) cannot change what the running soak does.
if [ -z "${SOAK_RUNNING_COPY:-}" ]; then
  root=$(cd "$(dirname "$0")/.." && pwd)
  copy=$(mktemp "${TMPDIR:-/tmp}/sylva-soak-XXXXXX")
  cp "$0" "$copy"
  SOAK_RUNNING_COPY=$copy SOAK_ROOT=$root exec bash "$copy" "$@"
fi
rm -f "$SOAK_RUNNING_COPY"
cd "$SOAK_ROOT"
ROOT=$(pwd)
SECONDS_PER_TARGET=${1:-600}
KILLS=${2:-20}
FUZZ_BUILD=${FUZZ_BUILD:-build-fuzz}
SYLVA_BIN=${SYLVA_BIN:-build/bin}
SOAK_OUT=${SOAK_OUT:-soak-out}
SOAK_RECIPE=${SOAK_RECIPE:-recipes/ci.yaml}
SOAK_KILL=${SOAK_KILL:-group}
RANDOM=${SOAK_SEED:-1}
mkdir -p "$SOAK_OUT"
SOAK_OUT=$(cd "$SOAK_OUT" && pwd)
REPORT=$SOAK_OUT/report.md
findings=0
log() { echo "$*" | tee -a "$REPORT"; }
finding() { findings=$((findings + 1)); log "FINDING: $*"; }

{
  echo "# Soak $(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo
  echo "machine: $(nproc) CPU(s), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'),"\
       "$(awk '/MemTotal/ {printf "%.1f GiB", $2 / 1048576}' /proc/meminfo); commit $(git rev-parse --short HEAD 2>/dev/null || echo '?')"
  echo
} >"$REPORT"

# ---- fuzzing ------------------------------------------------------------------------------
if [ "$SECONDS_PER_TARGET" != 0 ]; then
  targets=${SOAK_TARGETS:-$(tests/fuzz/run_fuzzers.sh --list)}
  if [ ! -f "$FUZZ_BUILD/build.ninja" ]; then
    CC=clang CXX=clang++ cmake -S . -B "$FUZZ_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DSYLVA_BUILD_FUZZ=ON -DSYLVA_ONLY="lsystem;materials;fuzz" \
      -DSYLVA_BUILD_BENCH=OFF >/dev/null
  fi
  # shellcheck disable=SC2086
  cmake --build "$FUZZ_BUILD" --target $targets -j "$(nproc)"
  FUZZ_BUILD=$(cd "$FUZZ_BUILD" && pwd)
  log "## Fuzzing: ${SECONDS_PER_TARGET} s per target, ASan + UBSan, -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512"
  log ""
  log "| target | seconds | executions | exec/s | corpus files (seeds) | coverage (cov/ft) | peak RSS MB | findings |"
  log "|---|---|---|---|---|---|---|---|"
  for t in $targets; do
    exe=$FUZZ_BUILD/bin/$t
    if [ ! -x "$exe" ]; then finding "$t is not built in $FUZZ_BUILD"; continue; fi
    corpus=$SOAK_OUT/corpus/$t
    artifacts=$SOAK_OUT/artifacts/$t/
    mkdir -p "$corpus" "$artifacts"
    seeds=("$ROOT/tests/fuzz/corpus/$t")
    [ -d "$ROOT/tests/fuzz/regressions/$t" ] && seeds+=("$ROOT/tests/fuzz/regressions/$t")
    nseeds=$(find "${seeds[@]}" -type f | wc -l)
    tlog=$SOAK_OUT/$t.log
    before=$(find "$artifacts" -type f | wc -l)
    start=$(date +%s)
    # A crash ends libFuzzer's run: restart it until the time is used up (every crash is
    # recorded), up to 5 reproducers per target.
    while :; do
      left=$((SECONDS_PER_TARGET - ($(date +%s) - start)))
      [ "$left" -gt 0 ] || break
      rc=0
      (cd "$SOAK_OUT" && nice -n 10 "$exe" -max_total_time="$left" -timeout=10 \
         -rss_limit_mb=2048 -malloc_limit_mb=512 -print_final_stats=1 -artifact_prefix="$artifacts" \
         ${SOAK_FUZZ_FLAGS:-} "$corpus" "${seeds[@]}" >>"$tlog" 2>&1) || rc=$?
      [ "$rc" = 0 ] && break
      if [ "$(find "$artifacts" -type f | wc -l)" -eq "$before" ]; then
        finding "$t exited with status $rc and left no reproducer (see $tlog)"
        break
      fi
      before=$(find "$artifacts" -type f | wc -l)
      [ "$before" -lt 5 ] || break   # enough reproducers of this target to report
    done
    secs=$(($(date +%s) - start))
    execs=$(grep -E '^stat::number_of_executed_units' "$tlog" | awk '{s += $2} END {print s + 0}')
    rss=$(grep -E '^stat::peak_rss_mb' "$tlog" | awk '{if ($2 > m) m = $2} END {print m + 0}')
    cov=$(grep -E '^#[0-9]+.*cov: ' "$tlog" | tail -n 1 | sed -E 's/.*cov: ([0-9]+) ft: ([0-9]+).*/\1\/\2/')
    nfound=$(find "$artifacts" -type f | wc -l)
    kinds=$(find "$artifacts" -type f -printf '%f\n' | sed -E 's/-.*//' | sort | uniq -c | awk '{printf "%s %s ", $1, $2}')
    log "| $t | $secs | $execs | $((execs / (secs > 0 ? secs : 1))) | $(find "$corpus" -type f | wc -l) ($nseeds) | ${cov:-?} | $rss | ${nfound}${kinds:+ ($kinds)} |"
    if [ "$nfound" -gt 0 ]; then
      finding "$t: $nfound reproducer(s) in $artifacts: $kinds"
      for f in $(find "$artifacts" -type f | head -n 5); do
        echo "   $(basename "$f"): $(grep -m1 -E 'ERROR: |FUZZ FINDING|terminate called|SUMMARY' "$tlog" || true)" >>"$REPORT"
      done
    fi
  done
  log ""
fi

# ---- kill/resume --------------------------------------------------------------------------
if [ "$KILLS" != 0 ]; then
  [ -x "$SYLVA_BIN/sylva" ] || { finding "no $SYLVA_BIN/sylva (build the project first)"; exit 1; }
  bin=$SOAK_OUT/bin
  rm -rf "$bin" && cp -a "$SYLVA_BIN" "$bin"
  recipe=$ROOT/$SOAK_RECIPE
  ds=$SOAK_OUT/ds
  # Every file but logs/ and reports/, with its hash, sorted. The stage manifests
  # (_stage.json) also record when and how long a run took and the outputs' mtimes: those
  # keys (finished, run, seconds, mtime_ns) are removed before hashing, the rest must match.
  sums() {
    (cd "$1" && find . \( -path ./logs -o -path ./reports \) -prune -o \( -type f -o -type l \) \
       ! -name _stage.json -print0 | sort -z | xargs -0 -r sha256sum
     find . \( -path ./logs -o -path ./reports \) -prune -o -name _stage.json -print | sort \
       | while read -r m; do
           python3 -c 'import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in ("finished", "run", "seconds", "mtime_ns")}
    return [strip(x) for x in v] if isinstance(v, list) else v
print(json.dumps(strip(json.load(open(sys.argv[1]))), sort_keys=True))' "$m" | sha256sum | sed "s|-\$|$m (without timings)|"
         done)
  }
  log "## Kill/resume: $KILLS iterations of $SOAK_RECIPE (SIGKILL to the $([ "$SOAK_KILL" = driver ] && echo driver only || echo process group))"
  rm -rf "$ds" "$SOAK_OUT/ref"
  t0=$(date +%s%N)
  if ! "$bin/sylva" run "$recipe" -o "$ds" -q >"$SOAK_OUT/ref.log" 2>&1; then
    finding "the reference run failed (see $SOAK_OUT/ref.log)"
    exit 1
  fi
  ref_ms=$((($(date +%s%N) - t0) / 1000000))
  mv "$ds" "$SOAK_OUT/ref"
  sums "$SOAK_OUT/ref" >"$SOAK_OUT/ref.sums"
  log "reference: ${ref_ms} ms, $(wc -l <"$SOAK_OUT/ref.sums") files compared"
  limit=$((ref_ms * 10 / 1000)); [ "$limit" -ge 120 ] || limit=120
  kills_done=0 finished_early=0 mismatches=0
  for i in $(seq 1 "$KILLS"); do
    rm -rf "$ds"
    times=""
    for _ in $(seq 0 $((RANDOM % 3))); do
      at=$((RANDOM * 32768 + RANDOM)); at=$((at % (ref_ms + 1)))
      setsid "$bin/sylva" run "$recipe" -o "$ds" -q >>"$SOAK_OUT/kill.log" 2>&1 &
      pid=$!
      sleep "$(printf '%d.%03d' $((at / 1000)) $((at % 1000)))"
      if kill -0 "$pid" 2>/dev/null; then
        if [ "$SOAK_KILL" = driver ]; then kill -KILL "$pid" 2>/dev/null || true
        else kill -KILL -- "-$pid" 2>/dev/null || true; fi
        kills_done=$((kills_done + 1))
        times+="${at}ms "
      else
        finished_early=$((finished_early + 1))
        times+="(done before ${at}ms) "
      fi
      wait "$pid" 2>/dev/null || true
    done
    rc=0
    timeout "$limit" "$bin/sylva" run "$recipe" -o "$ds" -q >"$SOAK_OUT/resume-$i.log" 2>&1 || rc=$?
    if [ "$rc" = 124 ]; then
      finding "iteration $i (killed at $times): the rerun hung (> ${limit} s)"
      continue
    elif [ "$rc" != 0 ]; then
      finding "iteration $i (killed at $times): the rerun exited $rc (see $SOAK_OUT/resume-$i.log)"
      continue
    fi
    if ! sums "$ds" | diff "$SOAK_OUT/ref.sums" - >"$SOAK_OUT/diff-$i.txt"; then
      mismatches=$((mismatches + 1))
      finding "iteration $i (killed at $times): dataset differs from the reference: $(grep -c '^[<>]' "$SOAK_OUT/diff-$i.txt") line(s) in $SOAK_OUT/diff-$i.txt"
      cp -a "$ds" "$SOAK_OUT/mismatch-$i"
    else
      rm -f "$SOAK_OUT/diff-$i.txt" "$SOAK_OUT/resume-$i.log"
      echo "iteration $i: killed at $times-> identical" >>"$SOAK_OUT/kill-iterations.txt"
    fi
  done
  log "kills: $kills_done (runs that finished before their kill time: $finished_early), mismatches: $mismatches"
  log ""
fi

log "findings: $findings"
[ "$findings" = 0 ]
