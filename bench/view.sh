#!/usr/bin/env bash
# The web view's figures: the size of an `export html` page and its frame times in headless
# Chromium (software GL, SwiftShader) at 1e4 and 1e5 balls (the exact still picture, and a
# frame while the view turns; wall and CPU time, see bench/view_frames.py), and the live
# view's cost to the cycle at 1e5 balls.
#
#   bench/view.sh [BALLAST] [CHROMIUM]     (defaults: target/release/ballast, /usr/bin/chromium)
#   PART=pages or PART=live bench/view.sh  (one half only)
#
# The live view's cost is counted where it is paid, by ballast itself (`view stop` prints it):
# the time of the view's work on the stepping thread (the check after each batch of steps
# whether a snapshot is due, the copy, the hand-over) against that thread's time in cycles,
# and the server thread's CPU time per snapshot (colouring and encoding) and per frame sent.
# One run of STEPS steps (default 3000) from a saved pack, at the default of one snapshot a
# second, with a poller asking for news four times a second and for the frame when there is a
# new one, as the page does; THREADS (default 1) threads step the model.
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
threads=${THREADS:-1}
# The pack is made once and saved; the run restores it, so it times the cycle only.
{ pack $n; echo "model cycle 100"; echo "model save $T/base.sav"; } > "$T/make.dem"
(cd "$T" && "$BALLAST" run make.dem >/dev/null)
port=$(python3 -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
printf '%s\n' "model restore $T/base.sav" "view start port $port" "model cycle $steps" "view stop" > "$T/live.dem"
# The page's polling: /status four times a second, /frame when the version is new.
python3 - "$port" >/dev/null 2>&1 <<'PY' &
import json, sys, time, urllib.request
port, seen = sys.argv[1], 0
while True:
    try:
        v = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=1))["version"]
        if v != seen:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/frame", timeout=5).read()
            seen = v
    except Exception:
        pass
    time.sleep(0.25)
PY
poller=$!
trap 'kill $poller 2>/dev/null; rm -rf "$T"' EXIT
line=$(cd "$T" && "$BALLAST" run live.dem --threads "$threads" 2>/dev/null | grep '^view cost:')
echo "live view, $n balls, $threads thread(s), $steps steps, one snapshot a second: ${line#view cost: }"
