#!/usr/bin/env bash
# The README's settle-N table, in one go on one machine: ballast and LAMMPS alternately on the
# same settled beds, 1 and 2 threads, plus ballast's cost per particle-step from 1e3 to 1e6.
# Beds: settled once by ballast (1e5 steps); 1e5 = the settled 25,000 bed tiled 2 x 2, 1e6 = the
# settled 10,000 bed tiled 10 x 10 (the workload's box side scales as sqrt(N), so tiles fit).
# Each pair is run REPS times (default 3), alternating, so a noisy machine hits both alike;
# the summary at the end gives both medians and the median of the paired ratios (each ballast
# run against the LAMMPS run right after it, which saw the same machine).
# usage: [LAW=hertz] bench/settle_table.sh [STEPS] [REPS]      (needs: apt-get install -y lammps)
# LAW=hertz runs the Hertz-Mindlin variant (ballast --law hertz, LAMMPS gran/hertz/history with
# the coefficients derived in lammps/settled.in) on the same beds; the default is linear.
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
LAW=${LAW:-linear}
case $LAW in
  linear) LMP_LAW="-var gamman_wall 36581.52692401456" ;;
  hertz) LMP_LAW="-var law hertz" ;;
  *) echo "settle_table.sh: LAW must be linear or hertz, not $LAW" >&2; exit 2 ;;
esac
RUNS=$(mktemp)
for n in 10000 100000; do
  s=$STEPS; [ $n -ge 100000 ] && s=$((STEPS / 4))
  for t in 1 2; do
    for r in $(seq "$REPS"); do
      "$BIN" bench settle --bed "$DIR/bed$n.data" --steps $s --threads $t --law "$LAW" | grep -E '^(ballast|memory)' | tee -a "$RUNS"
      "$HERE/lammps/run.sh" "$DIR/bed$n.data" $s $t $LMP_LAW | grep particle_steps | tee -a "$RUNS"
    done
  done
done
echo "# summary ($LAW law): particle-steps/s, medians over $REPS alternated runs"
echo "# N threads ballast LAMMPS ratio_of_medians median_paired_ratio"
awk '
function med(s,   a, i, j, t, m) {
  m = split(s, a, " ")
  for (i = 2; i <= m; i++) { t = a[i] + 0; for (j = i - 1; j >= 1 && a[j] + 0 > t; j--) a[j + 1] = a[j]; a[j + 1] = t }
  return (m % 2) ? a[(m + 1) / 2] : (a[m / 2] + a[m / 2 + 1]) / 2
}
/^(ballast|lammps) particle_steps_per_s=/ {
  for (i = 2; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = kv[2] }
  key = v["n"] " " v["threads"]
  if ($1 == "ballast") { b[key] = b[key] " " v["particle_steps_per_s"]; last = v["particle_steps_per_s"] }
  else { l[key] = l[key] " " v["particle_steps_per_s"]; r[key] = r[key] " " last / v["particle_steps_per_s"] }
  if (!(key in seen)) { seen[key] = 1; order[++nk] = key }
}
END { for (k = 1; k <= nk; k++) { key = order[k]; if (l[key] == "") continue; mb = med(b[key]); ml = med(l[key]);
  printf "%s %.3g %.3g %.2f %.2f\n", key, mb, ml, mb / ml, med(r[key]) } }' "$RUNS"
rm -f "$RUNS"
echo "# cost per particle-step, 1 thread"
"$BIN" bench settle --bed "$DIR/bed1000.data" --steps $((STEPS * 5)) --threads 1 | grep '^ballast'
"$BIN" bench settle --bed "$DIR/bed10000.data" --steps $STEPS --threads 1 | grep '^ballast'
"$BIN" bench settle --bed "$DIR/bed100000.data" --steps $((STEPS / 4)) --threads 1 | grep -E '^(ballast|memory)'
"$BIN" bench settle --bed "$DIR/bed10000.data" --tile 10 --steps $((STEPS / 20)) --threads 1 | grep -E '^(ballast|memory)'
