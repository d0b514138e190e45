# Sourced by the real-Slurm tests (slurm_e2e.sh, slurm_parts_e2e.sh) after SRC and BIN are set:
# a scratch folder $W, a single-node Slurm started in $W/slurm (scripts/slurm-local.sh,
# stopped on exit; exit 77 = ctest SKIP when it cannot be installed here), fail, wait_job.
# On exit $W is removed when the test passed or was skipped; after a failure it is kept (the
# dataset, the job logs, the daemons' logs) and its path printed. SYLVA_KEEP_TEST_DIRS=1
# keeps it always.
W=$(mktemp -d "${TMPDIR:-/tmp}/sylva_slurm.XXXXXX")
chmod 755 "$W"  # munged requires search permission for all on its socket's folders
cleanup() {
  local rc=$? pids="" p q alive=""
  # A test that failed or was interrupted can leave jobs queued or running, and their tasks
  # write into $W/ds: stopping slurmd does not stop the tasks, so they are cancelled first and
  # waited for while the controller still answers. Only once our own Slurm is the one
  # configured (every job there is this test's): an inherited SLURM_CONF is someone's cluster.
  if [ "${SLURM_CONF:-}" = "$(cd "$W/slurm" 2>/dev/null && pwd)/slurm.conf" ]; then
    scancel --user="$(id -un)" >/dev/null 2>&1 || true
    for _ in $(seq 300); do
      q=$(squeue -h -o %i 2>/dev/null) || break  # no controller: nothing can be waited for
      [ -z "$q" ] && break
      sleep 0.2
    done
  fi
  for p in "$W"/slurm/*.pid; do [ -f "$p" ] && pids="$pids $(cat "$p" 2>/dev/null)"; done
  "$SRC/scripts/slurm-local.sh" stop "$W/slurm" >/dev/null 2>&1 || true
  # munged writes its seed file into $W as it exits, and stop gives up waiting after 5 s.
  for _ in $(seq 100); do
    alive=""
    for p in $pids; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ -z "$alive" ] && break
    sleep 0.1
  done
  if { [ "$rc" -eq 0 ] || [ "$rc" -eq 77 ]; } && [ "${SYLVA_KEEP_TEST_DIRS:-0}" = 0 ] && [ -z "$alive" ]; then
    rm -rf "$W"
  else
    echo "slurm test: scratch folder kept: $W (exit $rc)" >&2
  fi
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

set +e
env_out=$("$SRC/scripts/slurm-local.sh" start "$W/slurm")
rc=$?
set -e
if [ $rc -eq 3 ]; then
  echo "SKIP: Slurm is not installable here (scripts/slurm-local.sh start exited 3)"
  exit 77
fi
[ $rc -eq 0 ] || fail "scripts/slurm-local.sh start exited $rc"
eval "$env_out"

# Waits until job $1 has no task left in the queue (timeout $2 s).
wait_job() {
  local t=0
  while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
    sleep 1; t=$((t + 1))
    [ $t -lt "$2" ] || fail "job $1 still queued after $2 s: $(squeue -h -j "$1" -o '%i %T')"
  done
}
