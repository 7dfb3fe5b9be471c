#!/usr/bin/env python3
"""Frame times of an `export html` page in headless Chromium (software GL), for bench/view.sh.

    bench/view_frames.py PAGE.html [STILL_FRAMES] [MOVING_FRAMES]

Drives the browser over the DevTools protocol (a pipe, no network) and calls the page's
`ballastBench` (opened with `#bench`): exact frames, then frames of a moving view, each drawn
on an animation frame while the view turns a little, as a drag turns it. Prints one line of JSON:
per frame, the wall time from frame to frame (ms) and the CPU time of all of Chromium's
processes (ms: the renderer, the GPU process that runs SwiftShader, the browser), so that a
machine busy with other work shows in the wall time but not in the CPU time; the balls drawn,
the time spent finding the hidden ones, the moving picture's scale and the page's start.
"""
import fcntl, json, os, shutil, subprocess, sys, tempfile, time

CHROME = os.environ.get("CHROMIUM", "/usr/bin/chromium")
TICK = os.sysconf("SC_CLK_TCK")


def tree_cpu(root):
    # CPU seconds (user + system) of `root` and its descendants, all threads.
    kids, cpu = {}, {}
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            s = open(f"/proc/{p}/stat").read()
        except OSError:
            continue
        f = s[s.rindex(")") + 2:].split()
        kids.setdefault(int(f[1]), []).append(int(p))
        cpu[int(p)] = (int(f[11]) + int(f[12])) / TICK
    tot, todo = 0.0, [root]
    while todo:
        p = todo.pop()
        tot += cpu.get(p, 0.0)
        todo += kids.get(p, [])
    return tot


class Browser:
    def __init__(self, w=1280, h=800, extra=()):
        hi = lambda fd: (fcntl.fcntl(fd, fcntl.F_DUPFD, 10), os.close(fd))[0]
        r1, w1 = map(hi, os.pipe())  # to chromium (its fd 3)
        r2, w2 = map(hi, os.pipe())  # from chromium (its fd 4)
        self.prof = tempfile.mkdtemp(prefix="ballast-view-bench-")

        def pre():
            os.dup2(r1, 3, inheritable=True)
            os.dup2(w2, 4, inheritable=True)

        args = [CHROME, "--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run",
                "--hide-scrollbars", f"--window-size={w},{h}", f"--user-data-dir={self.prof}",
                "--remote-debugging-pipe", *extra, "about:blank"]
        self.p = subprocess.Popen(args, preexec_fn=pre, 
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  close_fds=False)
        os.close(r1)
        os.close(w2)
        self.out = os.fdopen(w1, "wb", buffering=0)
        self.inp = os.fdopen(r2, "rb", buffering=0)
        self.buf = b""
        self.size = (w, h)
        self.n = 0
        self.session = None

    def send(self, method, params=None, session=True):
        self.n += 1
        msg = {"id": self.n, "method": method, "params": params or {}}
        if session and self.session:
            msg["sessionId"] = self.session
        self.out.write(json.dumps(msg).encode() + b"\0")
        while True:
            while b"\0" not in self.buf:
                chunk = self.inp.read(1 << 16)
                if not chunk:
                    raise RuntimeError("chromium closed the pipe")
                self.buf += chunk
            m, self.buf = self.buf.split(b"\0", 1)
            r = json.loads(m)
            if r.get("method") == "Runtime.exceptionThrown":
                print("page error:", json.dumps(r["params"]["exceptionDetails"])[:1500], file=sys.stderr)
            if r.get("id") == self.n:
                if "error" in r:
                    raise RuntimeError(f"{method}: {r['error']}")
                return r["result"]

    def open(self, url):
        t = self.send("Target.createTarget", {"url": "about:blank"}, session=False)["targetId"]
        self.session = self.send("Target.attachToTarget", {"targetId": t, "flatten": True},
                                 session=False)["sessionId"]
        self.send("Emulation.setDeviceMetricsOverride", {"width": self.size[0], "height": self.size[1],
                                                         "deviceScaleFactor": 1, "mobile": False})
        self.send("Page.enable")
        self.send("Runtime.enable")
        self.send("Page.navigate", {"url": url})
        for _ in range(600):
            if self.eval("document.readyState === 'complete' && !!window.ballastBench"):
                return
            time.sleep(0.1)
        raise RuntimeError("the page did not start")

    def eval(self, expr):
        r = self.send("Runtime.evaluate", {"expression": expr, "awaitPromise": True,
                                            "returnByValue": True})
        if "exceptionDetails" in r:
            raise RuntimeError(json.dumps(r["exceptionDetails"])[:2000])
        return r["result"].get("value")

    def close(self):
        try:
            self.send("Browser.close", session=False)
        except Exception:
            pass
        self.p.wait(timeout=30)
        shutil.rmtree(self.prof, ignore_errors=True)




def timed(b, expr, frames):
    c0, t0 = tree_cpu(b.p.pid), time.time()
    v = b.eval(expr)
    c1, t1 = tree_cpu(b.p.pid), time.time()
    v["cpu_ms"] = round((c1 - c0) * 1e3 / frames, 1)
    v["wall_ms"] = round((t1 - t0) * 1e3 / frames, 1)
    v["ms"] = round(v["ms"], 1)
    v["cullMs"] = round(v["cullMs"], 1)
    return v


if __name__ == "__main__":
    page = os.path.abspath(sys.argv[1])
    still = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    move = int(sys.argv[3]) if len(sys.argv) > 3 else 40
    b = Browser()
    try:
        b.open("file://" + page + "#bench")
        res = {"load_ms": round(b.eval("ballastBench.load")), "still": timed(b, f"ballastBench.frames(false, {still})", still)}
        # The moving picture adapts its size over the first frames: those are not counted.
        b.eval(f"ballastBench.frames(true, {move})")
        res["moving"] = timed(b, f"ballastBench.frames(true, {move})", move)
        print(json.dumps(res))
    finally:
        b.close()
