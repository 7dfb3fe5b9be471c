#!/usr/bin/env bash
# The web view's figures: the size of an `export html` page and its frame times in headless
# Chromium (software GL, SwiftShader) at 1e4 and 1e5 balls (the exact still picture, and a
# frame while the view turns; wall and CPU time, see bench/view_frames.py), and the live
# view's cost to the cycle at 1e5 balls.
#
#   bench/view.sh [BALLAST] [CHROMIUM]     (defaults: target/release/ballast, /usr/bin/chromium)
#   PART=pages or PART=live bench/view.sh  (one half only)
#
# The live view's cost is measured per snapshot (PAIRS alternated pairs, default 7, of STEPS
# steps, default 3000, from one saved pack): the same cycle with a snapshot after every
# 25 steps (`view start interval 0 every 25`, a poller asking as the page does) and without
# the view, alternated; the difference per snapshot, over one second, is the overhead of the
# default of one snapshot a second or less.
set -euo pipefail
cd "$(dirname "$0")/.."
BALLAST=${1:-target/release/ballast}
CHROMIUM=${2:-/usr/bin/chromium}
BALLAST=$(realpath "$BALLAST")
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

pack() { # N: balls falling in a box of solid fraction about 0.25, settled a little
    local n=$1 side
    side=$(python3 -c "print((($n) * 4.19e-9 / 0.25) ** (1/3))")
    cat <<EOF
model new
model seed 7
model domain extent 0 $side 0 $side 0 $side
contact model linear kn 1e4 friction 0.5 damp-normal 0.2
wall create plane name floor position (0,0,0) normal (0,0,1)
ball generate number $n radius 0.0009 0.0011 box 0 $side 0 $side 0 $side
ball attribute density 2650
model gravity 0 0 -9.81
model timestep fix 1e-5
EOF
}

PART=${PART:-all}
for n in 10000 100000; do
    [ "$PART" = live ] && break
    { pack $n; echo "model cycle 200"; echo "export html $T/view_$n.html color-by stress forces walls"; } > "$T/page_$n.dem"
    (cd "$T" && "$BALLAST" run "page_$n.dem" >/dev/null)
    size=$(stat -c %s "$T/view_$n.html")
    # Per frame: wall time and the CPU time of all of Chromium's processes (a loaded machine
    # inflates the first, not the second), exact frames and frames while the view turns.
    res=$(CHROMIUM="$CHROMIUM" python3 bench/view_frames.py "$T/view_$n.html" 5 40)
    python3 - "$n" "$size" "$res" <<'PY'
import json, sys
n, size, r = int(sys.argv[1]), int(sys.argv[2]), json.loads(sys.argv[3])
s, m = r["still"], r["moving"]
print(f"page: {n} balls, {size / 1048576:.2f} MB, start {r['load_ms']} ms; still frame {s['wall_ms']:.0f} ms "
      f"(CPU {s['cpu_ms']:.0f} ms, {s['drawn']} balls drawn, {s['cullMs']:.0f} ms finding them); moving frame "
      f"{m['wall_ms']:.0f} ms (CPU {m['cpu_ms']:.0f} ms, at {m['scale'] * 100:.0f} %, {m['drawn']} balls drawn, "
      f"{m['cullMs']:.0f} ms finding them) (1280x800, SwiftShader)")
PY
done

[ "$PART" = pages ] && exit 0
n=100000
steps=${STEPS:-3000}
pairs=${PAIRS:-7}
every=25
# The pack is made once and saved; every run restores it, so the runs time the cycle only.
{ pack $n; echo "model cycle 100"; echo "model save $T/base.sav"; } > "$T/make.dem"
(cd "$T" && "$BALLAST" run make.dem >/dev/null)
echo "model restore $T/base.sav" > "$T/base.dem"
port=$(python3 -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
cycle() { # extra command before the cycle -> "wall CPU": seconds of the cycle alone, and the
    # CPU seconds (user + system) of the whole run, its threads included: what the view costs
    # in CPU, which other work on the machine does not inflate as it does the wall time.
    cat "$T/base.dem" > "$T/cyc.dem"
    printf '%s\n' "$1" 'define' '  let t0 = timestamp();' 'end' "model cycle $steps" 'define' \
        '  print("cycle " + t0.elapsed);' 'end' >> "$T/cyc.dem"
    (cd "$T" && TIMEFORMAT="cpu %U %S" && { time "$BALLAST" run cyc.dem --threads 1 2>/dev/null; } 2>&1 |
        python3 -c "import re, sys; t = sys.stdin.read(); w = re.findall(r'cycle ([0-9.e-]+)', t)[-1]; u, s = re.findall(r'cpu ([0-9.]+) ([0-9.]+)', t)[-1]; print(w, float(u) + float(s))")
}
# A browser's polling: /status four times a second, as the page asks (the server takes a
# snapshot when asked; the last version seen is the number of snapshots).
poll() {
    python3 - "$port" "$T/version" >/dev/null 2>&1 <<'PY' &
import json, sys, time, urllib.request
port, out = sys.argv[1], sys.argv[2]
while True:
    try:
        v = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=1))["version"]
        open(out, "w").write(str(v))
    except Exception:
        pass
    time.sleep(0.25)
PY
    echo $!
}
# On and off alternated, so that a load changing meanwhile hits both alike; each pair's ratio.
rows=()
for k in $(seq "$pairs"); do
    plain=$(cycle "")
    echo 0 > "$T/version"
    pid=$(poll)
    live=$(cycle "view start port $port interval 0 every $every")
    kill "$pid" || true
    rows+=("$plain $live $(cat "$T/version")")
done
python3 - "$steps" "${rows[@]}" <<'PY'
import statistics, sys
steps = int(sys.argv[1])
wall, cpu, steps_cpu = [], [], []
for row in sys.argv[2:]:
    pw, pc, lw, lc, snaps = row.split()
    pw, pc, lw, lc, snaps = float(pw), float(pc), float(lw), float(lc), max(int(snaps), 1)
    wall.append((lw - pw) / snaps)
    cpu.append((lc - pc) / snaps)
    print(f"pair: off {pw:.2f} s ({pc:.2f} s CPU), on {lw:.2f} s ({lc:.2f} s CPU), {snaps} snapshots: "
          f"wall ratio {lw / pw:.3f}, CPU ratio {lc / pc:.3f}; a snapshot {wall[-1] * 1e3:.1f} ms wall, "
          f"{cpu[-1] * 1e3:.1f} ms CPU")
w, c = statistics.median(wall), statistics.median(cpu)
print(f"live view, 100000 balls, 1 thread: a snapshot costs {w * 1e3:.1f} ms of wall time and {c * 1e3:.1f} ms "
      f"of CPU (medians of the pairs): {w * 100:.2f} % and {c * 100:.2f} % of the run at one snapshot a second")
PY
