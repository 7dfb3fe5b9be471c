#!/usr/bin/env bash
# Side-by-side settle-N throughput: ballast and LAMMPS step the same settled bed, in one go,
# alternating, so machine noise hits both alike.
# usage: bench/compare.sh N [STEPS] [SETTLE]   (needs: apt-get install -y lammps)
set -euo pipefail
N=${1:-10000} STEPS=${2:-3000} SETTLE=${3:-100000}
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${BALLAST:-$HERE/../target/release/ballast}
BED=${BED:-/tmp/ballast-bed-$N.data}
if [ ! -s "$BED" ]; then
  "$BIN" bench settle --n "$N" --settle "$SETTLE" --steps 1 --lammps-data "$BED" >&2
fi
for round in 1 2; do
  for t in 1 2; do
    "$BIN" bench settle --bed "$BED" --steps "$STEPS" --threads "$t" | grep '^ballast'
    "$HERE/lammps/run.sh" "$BED" "$STEPS" "$t" -var gamman_wall 36581.52692401456 | grep particle_steps
  done
done
