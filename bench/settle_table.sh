#!/usr/bin/env bash
# The README's settle-N table, in one go on one machine: ballast and LAMMPS alternately on the
# same settled beds, 1 and 2 threads, plus ballast's cost per particle-step from 1e3 to 1e6.
# Beds: settled once by ballast (1e5 steps); 1e5 = the settled 25,000 bed tiled 2 x 2, 1e6 = the
# settled 10,000 bed tiled 10 x 10 (the workload's box side scales as sqrt(N), so tiles fit).
# Each pair is run REPS times (default 3), alternating, so a noisy machine hits both alike;
# report the medians.
# usage: bench/settle_table.sh [STEPS] [REPS]      (needs: apt-get install -y lammps)
set -euo pipefail
STEPS=${1:-2000}
REPS=${2:-3}
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${BALLAST:-$HERE/../target/release/ballast}
DIR=${BEDS:-/tmp/ballast-beds}
mkdir -p "$DIR"
bed() { # N SETTLE
  [ -s "$DIR/bed$1.data" ] || "$BIN" bench settle --n "$1" --settle "$2" --steps 1 --lammps-data "$DIR/bed$1.data" >&2
}
bed 1000 100000; bed 10000 100000; bed 25000 100000
[ -s "$DIR/bed100000.data" ] || "$BIN" bench settle --bed "$DIR/bed25000.data" --tile 2 --steps 1 --lammps-data "$DIR/bed100000.data" >&2
LMP_WALL="-var gamman_wall 36581.52692401456"
for n in 10000 100000; do
  s=$STEPS; [ $n -ge 100000 ] && s=$((STEPS / 4))
  for t in 1 2; do
    for r in $(seq "$REPS"); do
      "$BIN" bench settle --bed "$DIR/bed$n.data" --steps $s --threads $t | grep -E '^(ballast|memory)'
      "$HERE/lammps/run.sh" "$DIR/bed$n.data" $s $t $LMP_WALL | grep particle_steps
    done
  done
done
echo "# cost per particle-step, 1 thread"
"$BIN" bench settle --bed "$DIR/bed1000.data" --steps $((STEPS * 5)) --threads 1 | grep '^ballast'
"$BIN" bench settle --bed "$DIR/bed10000.data" --steps $STEPS --threads 1 | grep '^ballast'
"$BIN" bench settle --bed "$DIR/bed100000.data" --steps $((STEPS / 4)) --threads 1 | grep -E '^(ballast|memory)'
"$BIN" bench settle --bed "$DIR/bed10000.data" --tile 10 --steps $((STEPS / 20)) --threads 1 | grep -E '^(ballast|memory)'
