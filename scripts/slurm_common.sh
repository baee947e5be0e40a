# Sourced by the Slurm job scripts (sh): the experiment and the muav-validate binary.
#
# EXPERIMENT     the campaign file (default experiments/campaigns/paper_case_roa.toml)
# MUAV_VALIDATE  the binary to run; else the repository's own target/release/muav-validate
#                (cargo build --release), else muav-validate on PATH.
EXPERIMENT=${EXPERIMENT:-experiments/campaigns/paper_case_roa.toml}
if [ -n "${MUAV_VALIDATE:-}" ]; then
  [ -x "$MUAV_VALIDATE" ] || { echo "MUAV_VALIDATE=$MUAV_VALIDATE is not an executable file" >&2; exit 2; }
  bin=$MUAV_VALIDATE
elif [ -x target/release/muav-validate ]; then
  bin=$PWD/target/release/muav-validate
elif command -v muav-validate >/dev/null 2>&1; then
  bin=$(command -v muav-validate)
else
  echo "muav-validate not found: build it (cargo build --release) in $PWD, put it on PATH or set MUAV_VALIDATE" >&2
  exit 2
fi
[ -f "$EXPERIMENT" ] || { echo "EXPERIMENT=$EXPERIMENT: no such file (relative paths are from $PWD)" >&2; exit 2; }
