#!/usr/bin/env bash
# usage: bench/lammps/run.sh DATAFILE STEPS THREADS [extra lmp args, e.g. -var out X.data]
#
# Runs settled.in on DATAFILE for STEPS steps with THREADS MPI ranks (the
# Debian lammps build has no OPENMP package, so parallelism is MPI ranks via
# mpirun; THREADS=1 runs lmp directly).  Prints exactly two lines on stdout:
#   lammps particle_steps_per_s=<v> loop_s=<v> n=<N> steps=<S> threads=<T>
#   lammps stages pair=<%> neigh=<%> comm=<%> other=<%>
# (percentages of loop time from LAMMPS's "MPI task timing breakdown", avg
# over ranks; other = Output + Modify + Other, i.e. walls, integration,
# gravity, thermo output).  The LAMMPS log goes to $LAMMPS_LOG (default
# /tmp/ballast-lammps-<pid>.log).  Environment: LMP (binary, default lmp),
# MPIRUN (default mpirun).
set -euo pipefail

if [ $# -lt 3 ]; then
    echo "usage: $0 DATAFILE STEPS THREADS [extra lmp args]" >&2
    exit 2
fi
DATA=$1 STEPS=$2 THREADS=$3
shift 3

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
LMP=${LMP:-$(command -v lmp || command -v lmp_serial || command -v lmp_stable || true)}
MPIRUN=${MPIRUN:-mpirun}
LOG=${LAMMPS_LOG:-/tmp/ballast-lammps-$$.log}

if [ -z "$LMP" ]; then
    echo "run.sh: no LAMMPS binary found (apt-get install -y lammps)" >&2
    exit 1
fi
if [ ! -r "$DATA" ]; then
    echo "run.sh: cannot read data file $DATA" >&2
    exit 1
fi

export OMP_NUM_THREADS=1
LMP_ARGS=(-in "$HERE/settled.in" -var data "$DATA" -var steps "$STEPS"
          -log "$LOG" -screen none -nocite "$@")

if [ "$THREADS" -eq 1 ]; then
    CMD=("$LMP" "${LMP_ARGS[@]}")
else
    # OpenMPI refuses to run as root without these; harmless otherwise.
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    MPI_OPTS=(-np "$THREADS")
    if [ "$THREADS" -gt "$(nproc)" ]; then MPI_OPTS+=(--oversubscribe); fi
    CMD=("$MPIRUN" "${MPI_OPTS[@]}" "$LMP" "${LMP_ARGS[@]}")
fi

if ! "${CMD[@]}" > "$LOG.stdout" 2>&1; then
    echo "run.sh: LAMMPS failed; see $LOG and $LOG.stdout" >&2
    tail -n 20 "$LOG" >&2 || true
    tail -n 20 "$LOG.stdout" >&2 || true
    exit 1
fi

awk -v T="$THREADS" '
/^Loop time of [0-9.eE+-]+ on [0-9]+ procs for [0-9]+ steps with [0-9]+ atoms/ {
    loop = $4; procs = $6; steps = $9; n = $12; found = 1
}
found && /^(Pair|Neigh|Comm|Output|Modify|Other) *\|/ {
    pct[$1] = $NF
}
END {
    if (!found) { print "run.sh: no Loop time line in log" > "/dev/stderr"; exit 1 }
    if (procs != T) printf "run.sh: warning: LAMMPS ran on %d procs, asked for %d\n", procs, T > "/dev/stderr"
    rate = (loop > 0) ? n * steps / loop : 0
    printf "lammps particle_steps_per_s=%.6g loop_s=%s n=%d steps=%d threads=%d\n", rate, loop, n, steps, procs
    printf "lammps stages pair=%.2f neigh=%.2f comm=%.2f other=%.2f\n", pct["Pair"], pct["Neigh"], pct["Comm"], pct["Output"] + pct["Modify"] + pct["Other"]
}' "$LOG"
