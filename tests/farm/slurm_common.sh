# Sourced by the real-Slurm tests (slurm_e2e.sh, slurm_parts_e2e.sh) after SRC and BIN are set:
# a scratch folder $W, a single-node Slurm started in $W/slurm (scripts/slurm-local.sh,
# stopped on exit; exit 77 = ctest SKIP when it cannot be installed here), fail, wait_job.
W=$(mktemp -d "${TMPDIR:-/tmp}/sylva_slurm.XXXXXX")
chmod 755 "$W"  # munged requires search permission for all on its socket's folders
cleanup() { "$SRC/scripts/slurm-local.sh" stop "$W/slurm" >/dev/null 2>&1 || true; }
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
