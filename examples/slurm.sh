#!/bin/bash
# A parmps case on several nodes under Slurm, resubmitting itself until the run is complete.
#
#   sbatch examples/slurm.sh cases/wedge30.toml          (from the checkout, after `make setup`)
#
# Slurm sends SIGTERM to the ranks 5 minutes before the time limit (--signal); parmps finishes
# the step, writes <output>.ckpt.h5 on every rank together and exits with code 130.  The script
# then queues the next segment, which continues with --restart and appends to the same HDF5
# file (serial restarts reproduce the uninterrupted force history bit for bit; on many ranks
# within the KSP tolerance).  Set [output] checkpoint_interval in the case as well, so that a
# node failure loses at most that much simulated time.  Exit codes: 0 done, 2 bad input (no
# resubmission), 3 blow-up or solver failure, 4 output not writable, 130 checkpointed.
#
#SBATCH --job-name=parmps
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=04:00:00
#SBATCH --signal=TERM@300
#SBATCH --output=parmps-%j.log
#SBATCH --open-mode=append

set -u
CASE=${1:?usage: sbatch examples/slurm.sh CASE.toml [OUTPUT.h5]}
NAME=$(basename "$CASE" .toml)
OUT=${2:-results/$NAME.h5}
CKPT=${OUT%.h5}.ckpt.h5
PY=${PARMPS_PYTHON:-.venv/bin/python}
export OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1

ARGS=("$CASE" --output "$OUT")
if [ -f "$CKPT" ]; then
    ARGS+=(--restart "$CKPT")
fi
# Open MPI picks up the Slurm allocation itself (hosts, slots); with a PMIx-enabled Slurm,
# `srun --mpi=pmix "$PY" -m parmps ...` works as well.  The TERM reaches mpirun, which
# forwards it to the ranks.
mpirun "$PY" -m parmps "${ARGS[@]}" &
wait $!          # returns early when the TERM arrives: wait again for parmps to checkpoint
rc=$?
while kill -0 $! 2>/dev/null; do wait $!; rc=$?; done

if [ "$rc" -eq 130 ] && [ -f "$CKPT" ]; then
    echo "parmps: checkpointed at the time limit; queueing the next segment"
    sbatch "$0" "$CASE" "$OUT"
fi
exit "$rc"
