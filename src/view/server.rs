//! The live view: an HTTP server on 127.0.0.1 serving the page of [`super::page`], with the
//! model's state as it cycles.
//!
//! The stepping thread never waits for the server: between steps it offers a snapshot (the
//! frame, the unbalanced ratio, the histories) at most every `every` steps and `interval`
//! seconds, putting it in a slot behind a mutex with `try_lock` (when the server holds the
//! lock, the snapshot is dropped and the next one is offered later). The server thread takes
//! the slot's content and encodes it itself, so a slow or absent browser costs the
//! simulation nothing but the copy.
//!
//! What the view costs is counted where it is paid ([`ViewStats`]): the time of the view's code
//! on the stepping thread (the check whether a snapshot is due, the copy, the hand-over) against
//! that thread's time in cycles, and the server thread's CPU time per snapshot.
//!
//! Routes: `GET /` (the page), `GET /status` (step, time, ratio, histories, frame version),
//! `GET /frame` (the latest frame), `GET /stats` (the costs, JSON), `POST /stop` (sets the
//! interrupt flag: the cycle stops at the next step boundary, as on Ctrl-C).

use super::{Frame, HtmlSpec, RawFrame};
use crate::core::World;
use crate::io::history::Histories;
use crate::io::IoResult;
use std::fmt::Write as _;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How a live view is set up.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// TCP port on 127.0.0.1 (0: any free port).
    pub port: u16,
    /// Least steps between snapshots.
    pub every: u64,
    /// Least time between snapshots, s.
    pub interval: f64,
    /// What the frames show (the file is unused).
    pub spec: HtmlSpec,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            port: 8080,
            every: 1,
            interval: 1.0,
            spec: HtmlSpec::new(""),
        }
    }
}

/// Points per history sent to the page (the latest ones, thinned evenly).
const HISTORY_POINTS: usize = 400;

/// A state of the model offered to the server.
#[derive(Clone, Debug)]
pub struct Snapshot {
    /// The balls as copied (the server colours them).
    pub frame: RawFrame,
    /// Unbalanced force ratio.
    pub ratio: f64,
    /// A cycle is running.
    pub running: bool,
    /// Histories: name, unit, times (s), values (the latest, thinned to [`HISTORY_POINTS`]).
    pub histories: Vec<(String, String, Vec<f64>, Vec<f64>)>,
}

impl Snapshot {
    /// The state of `world` as `spec` shows it, with the histories: what the page needs,
    /// copied; the server thread computes the colours and encodes.
    pub fn capture(
        world: &World,
        histories: &Histories,
        reference: Option<&[(u32, [f64; 3])]>,
        spec: &HtmlSpec,
        running: bool,
    ) -> IoResult<Snapshot> {
        let frame = Frame::copy(world, spec, reference)?;
        let histories = histories
            .list
            .iter()
            .map(|h| {
                let n = h.values.len();
                let stride = n.div_ceil(HISTORY_POINTS).max(1);
                // Keep the last sample: thin from the end.
                let keep: Vec<usize> = (0..n)
                    .rev()
                    .step_by(stride)
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev()
                    .collect();
                (
                    h.name.clone(),
                    h.unit().to_string(),
                    keep.iter().map(|&i| h.times[i]).collect(),
                    keep.iter().map(|&i| h.values[i]).collect(),
                )
            })
            .collect();
        Ok(Snapshot {
            frame,
            ratio: world.unbalanced_ratio(),
            running,
            histories,
        })
    }
}

/// The live view's costs since it started, each counted on the thread that pays it. Atomic
/// counters: the stepping thread adds its own, the server thread its own, and either may read.
#[derive(Debug, Default)]
pub struct ViewStats {
    /// Calls from the stepping thread (after each batch of steps, and when a cycle ends).
    checks: AtomicU64,
    /// Snapshots copied and handed to the server.
    copies: AtomicU64,
    /// Time of the view's code on the stepping thread, ns: every check, copy and hand-over.
    view_ns: AtomicU64,
    /// The part of `view_ns` spent copying snapshots, ns.
    copy_ns: AtomicU64,
    /// Time the stepping thread spent in cycles while the view ran (`view_ns` included), ns.
    cycle_ns: AtomicU64,
    /// Snapshots the server coloured and encoded.
    encoded: AtomicU64,
    /// The server thread's CPU time colouring and encoding them, ns.
    encode_cpu_ns: AtomicU64,
    /// Frames (`GET /frame`) sent.
    sent: AtomicU64,
    /// The server thread's CPU time sending them, ns.
    send_cpu_ns: AtomicU64,
}

/// A reading of [`ViewStats`] (times in seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StatsReport {
    /// Calls from the stepping thread.
    pub checks: u64,
    /// Snapshots copied.
    pub copies: u64,
    /// Time of the view's code on the stepping thread, s.
    pub view_s: f64,
    /// The part of `view_s` spent copying, s.
    pub copy_s: f64,
    /// The stepping thread's time in cycles while the view ran, s.
    pub cycle_s: f64,
    /// Snapshots encoded by the server.
    pub encoded: u64,
    /// Server thread CPU time encoding, s.
    pub encode_cpu_s: f64,
    /// Frames sent.
    pub sent: u64,
    /// Server thread CPU time sending frames, s.
    pub send_cpu_s: f64,
}

fn add_ns(c: &AtomicU64, d: Duration) {
    c.fetch_add(d.as_nanos() as u64, Ordering::Relaxed);
}

fn secs(c: &AtomicU64) -> f64 {
    c.load(Ordering::Relaxed) as f64 * 1e-9
}

impl ViewStats {
    /// The counters now.
    pub fn report(&self) -> StatsReport {
        let n = |c: &AtomicU64| c.load(Ordering::Relaxed);
        StatsReport {
            checks: n(&self.checks),
            copies: n(&self.copies),
            view_s: secs(&self.view_ns),
            copy_s: secs(&self.copy_ns),
            cycle_s: secs(&self.cycle_ns),
            encoded: n(&self.encoded),
            encode_cpu_s: secs(&self.encode_cpu_ns),
            sent: n(&self.sent),
            send_cpu_s: secs(&self.send_cpu_ns),
        }
    }
}

impl StatsReport {
    /// The view's share of the stepping thread's time in cycles (0 before any cycle).
    pub fn share(&self) -> f64 {
        if self.cycle_s > 0.0 {
            self.view_s / self.cycle_s
        } else {
            0.0
        }
    }

    /// The same as JSON (the `/stats` route).
    pub fn json(&self) -> String {
        format!(
            "{{\"checks\":{},\"copies\":{},\"view_s\":{:e},\"copy_s\":{:e},\"cycle_s\":{:e},\"share\":{:e},\"encoded\":{},\"encode_cpu_s\":{:e},\"sent\":{},\"send_cpu_s\":{:e}}}",
            self.checks,
            self.copies,
            self.view_s,
            self.copy_s,
            self.cycle_s,
            self.share(),
            self.encoded,
            self.encode_cpu_s,
            self.sent,
            self.send_cpu_s
        )
    }
}

impl std::fmt::Display for StatsReport {
    /// One line: the stepping thread's share, then the server thread's cost per snapshot.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let per = |t: f64, n: u64| if n > 0 { t / n as f64 * 1e3 } else { 0.0 };
        write!(
            f,
            "stepping thread: {:.3} s on the view in {:.3} s of cycles ({:.2} %), {} checks, {} snapshots copied \
             ({:.2} ms a copy); server thread CPU: {:.2} ms a snapshot encoded ({}), {:.2} ms a frame sent ({})",
            self.view_s,
            self.cycle_s,
            100.0 * self.share(),
            self.checks,
            self.copies,
            per(self.copy_s, self.copies),
            per(self.encode_cpu_s, self.encoded),
            self.encoded,
            per(self.send_cpu_s, self.sent),
            self.sent
        )
    }
}

/// Counts the stepping thread's time in a cycle into [`ViewStats`] when dropped (see
/// [`Live::cycle_clock`]).
pub struct CycleClock {
    stats: Arc<ViewStats>,
    start: Instant,
}

impl Drop for CycleClock {
    fn drop(&mut self) {
        add_ns(&self.stats.cycle_ns, self.start.elapsed());
    }
}

/// CPU time of the calling thread (wall time where the system has no per-thread clock).
fn thread_cpu() -> Duration {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid timespec for the call to write.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return Duration::new(t.tv_sec as u64, t.tv_nsec as u32);
        }
    }
    thread_local!(static START: Instant = Instant::now());
    START.with(Instant::elapsed)
}

struct Shared {
    /// The latest snapshot offered and not yet taken by the server.
    slot: Mutex<Option<Snapshot>>,
    /// The session's stop flag, set by `POST /stop`.
    interrupt: Arc<AtomicBool>,
    /// Set with `interrupt` by `POST /stop`, so the message of the stopped cycle can say
    /// where the stop came from; cleared with the session's stop flag.
    stop_requested: AtomicBool,
    /// What the view has cost.
    stats: Arc<ViewStats>,
}

/// A running live view. Dropping it stops the server.
pub struct Live {
    shared: Arc<Shared>,
    server: Arc<tiny_http::Server>,
    thread: Option<JoinHandle<()>>,
    addr: SocketAddr,
    opts: LiveOptions,
    last_step: AtomicU64,
    last_time: Mutex<Option<Instant>>,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Live({})", self.addr)
    }
}

/// Why the live view did not start.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LiveError {
    /// The port could not be bound (taken, or not allowed).
    #[error("cannot listen on 127.0.0.1:{port}: {message} (choose another port)")]
    Listen {
        /// The TCP port asked for.
        port: u16,
        /// The operating system's reason.
        message: String,
    },
    /// The bound socket has no IP address.
    #[error("the server has no IP address")]
    NoAddress,
    /// The server thread could not be started.
    #[error("cannot start the view server: {0}")]
    Thread(String),
    /// `color-by displacement` without reference positions.
    #[error("color-by displacement needs reference positions: run `plot reference` first")]
    NoReference,
}

impl Live {
    /// Bind 127.0.0.1:`opts.port` and serve; `POST /stop` sets `interrupt`.
    pub fn start(opts: LiveOptions, interrupt: Arc<AtomicBool>) -> Result<Live, LiveError> {
        let server =
            tiny_http::Server::http(("127.0.0.1", opts.port)).map_err(|e| LiveError::Listen {
                port: opts.port,
                message: e.to_string(),
            })?;
        let addr = server.server_addr().to_ip().ok_or(LiveError::NoAddress)?;
        let server = Arc::new(server);
        let shared = Arc::new(Shared {
            slot: Mutex::new(None),
            interrupt,
            stop_requested: AtomicBool::new(false),
            stats: Arc::new(ViewStats::default()),
        });
        let (s2, sh2) = (server.clone(), shared.clone());
        let thread = std::thread::Builder::new()
            .name("ballast-view".into())
            .spawn(move || serve(&s2, &sh2))
            .map_err(|e| LiveError::Thread(e.to_string()))?;
        Ok(Live {
            shared,
            server,
            thread: Some(thread),
            addr,
            opts,
            last_step: AtomicU64::new(u64::MAX),
            last_time: Mutex::new(None),
        })
    }

    /// True once the page's stop button was pressed (since the last [`Live::clear_stop`]).
    pub fn stop_requested(&self) -> bool {
        self.shared.stop_requested.load(Ordering::Relaxed)
    }

    /// Forgets a press of the stop button (with the session's stop flag, before an input).
    pub fn clear_stop(&self) {
        self.shared.stop_requested.store(false, Ordering::SeqCst);
    }

    /// Where it listens.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's address.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Its options.
    pub fn options(&self) -> &LiveOptions {
        &self.opts
    }

    /// True when a snapshot is due after step `step`: at least `every` steps and `interval`
    /// seconds after the last one, and the server has taken the last one (or `force`). With
    /// no browser asking, the server takes none, and the run copies nothing more.
    pub fn due(&self, step: u64, force: bool) -> bool {
        if force {
            return true;
        }
        match self.shared.slot.try_lock() {
            Ok(s) if s.is_none() => {}
            _ => return false,
        }
        let last = self.last_step.load(Ordering::Relaxed);
        if last != u64::MAX && step < last.saturating_add(self.opts.every) {
            return false;
        }
        match self.last_time.try_lock() {
            Ok(t) => t.is_none_or(|t| t.elapsed().as_secs_f64() >= self.opts.interval),
            Err(_) => false,
        }
    }

    /// The stepping thread's call after a batch of steps (`force`: a snapshot now, as when a
    /// cycle ends; `running`: a cycle is under way): when one is due, copy a snapshot of
    /// `world` and hand it to the server, without waiting. Its whole time is counted in
    /// [`ViewStats`]. A snapshot that cannot be taken (a displacement reference gone with
    /// `model new`) is skipped: the page keeps the last one.
    pub fn tick(
        &self,
        world: &World,
        histories: &Histories,
        reference: Option<&[(u32, [f64; 3])]>,
        force: bool,
        running: bool,
    ) {
        let t0 = Instant::now();
        let st = &self.shared.stats;
        st.checks.fetch_add(1, Ordering::Relaxed);
        if self.due(world.step_count(), force) {
            let tc = Instant::now();
            let snap = Snapshot::capture(world, histories, reference, &self.opts.spec, running);
            add_ns(&st.copy_ns, tc.elapsed());
            if let Ok(s) = snap {
                if self.offer(s) {
                    st.copies.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        add_ns(&st.view_ns, t0.elapsed());
    }

    /// A clock that adds the time until it is dropped to the stepping thread's time in
    /// cycles (the denominator of [`StatsReport::share`]): held across a cycle.
    pub fn cycle_clock(&self) -> CycleClock {
        CycleClock {
            stats: self.shared.stats.clone(),
            start: Instant::now(),
        }
    }

    /// What the view has cost so far.
    pub fn stats(&self) -> StatsReport {
        self.shared.stats.report()
    }

    /// Hand a snapshot to the server without waiting: dropped (false) when the server holds
    /// the slot.
    pub fn offer(&self, snap: Snapshot) -> bool {
        let step = snap.frame.step();
        if let Ok(mut slot) = self.shared.slot.try_lock() {
            *slot = Some(snap);
            self.last_step.store(step, Ordering::Relaxed);
            if let Ok(mut t) = self.last_time.try_lock() {
                *t = Some(Instant::now());
            }
            true
        } else {
            false
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.server.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The server's encoded state.
#[derive(Default)]
struct Encoded {
    version: u64,
    status: String,
    frame: String,
}

impl Encoded {
    fn update(&mut self, shared: &Shared) {
        let snap = match shared.slot.lock() {
            Ok(mut s) => s.take(),
            Err(p) => p.into_inner().take(),
        };
        let Some(s) = snap else { return };
        let cpu0 = thread_cpu();
        self.version += 1;
        let frame = s.frame.finish();
        self.frame = frame.json();
        let mut o = String::new();
        let f = |v: f64| {
            if v.is_finite() {
                format!("{v:?}")
            } else {
                "null".into()
            }
        };
        let _ = write!(
            o,
            "{{\"version\":{},\"step\":{},\"time\":{},\"ratio\":{},\"running\":{},\"n\":{},\"histories\":[",
            self.version,
            frame.step,
            f(frame.time),
            f(s.ratio),
            s.running,
            frame.ids.len()
        );
        for (k, (name, unit, t, v)) in s.histories.iter().enumerate() {
            let t: Vec<String> = t.iter().map(|&x| f(x)).collect();
            let v: Vec<String> = v.iter().map(|&x| f(x)).collect();
            let _ = write!(
                o,
                "{}{{\"name\":{},\"unit\":{},\"t\":[{}],\"v\":[{}]}}",
                if k > 0 { "," } else { "" },
                super::json_str(name),
                super::json_str(unit),
                t.join(","),
                v.join(",")
            );
        }
        o.push_str("]}");
        self.status = o;
        add_ns(
            &shared.stats.encode_cpu_ns,
            thread_cpu().saturating_sub(cpu0),
        );
        shared.stats.encoded.fetch_add(1, Ordering::Relaxed);
    }
}

fn serve(server: &tiny_http::Server, shared: &Shared) {
    let mut enc = Encoded {
        status: "{\"version\":0}".into(),
        frame: "null".into(),
        ..Encoded::default()
    };
    let page = super::page("ballast: live view", &[], true);
    for rq in server.incoming_requests() {
        enc.update(shared);
        // A frame's sending: its copy into the response, and the writes.
        let cpu0 = thread_cpu();
        let path = rq.url().split('?').next().unwrap_or("").to_string();
        let post = *rq.method() == tiny_http::Method::Post;
        let (code, ctype, body): (u16, &str, Vec<u8>) = match (post, path.as_str()) {
            (false, "/") | (false, "/index.html") => {
                (200, "text/html; charset=utf-8", page.as_bytes().to_vec())
            }
            (false, "/status") => (200, "application/json", enc.status.as_bytes().to_vec()),
            (false, "/frame") => (200, "application/json", enc.frame.as_bytes().to_vec()),
            (false, "/stats") => (
                200,
                "application/json",
                shared.stats.report().json().into_bytes(),
            ),
            (true, "/stop") => {
                shared.stop_requested.store(true, Ordering::SeqCst);
                shared.interrupt.store(true, Ordering::SeqCst);
                (
                    200,
                    "text/plain",
                    b"stopping at the next step boundary\n".to_vec(),
                )
            }
            _ => (404, "text/plain", b"not found\n".to_vec()),
        };
        let mut resp = tiny_http::Response::from_data(body).with_status_code(code);
        for (h, v) in [("Content-Type", ctype), ("Cache-Control", "no-store")] {
            if let Ok(h) = tiny_http::Header::from_bytes(h, v) {
                resp = resp.with_header(h);
            }
        }
        // A browser that went away is not an error of the model.
        let _ = rq.respond(resp);
        if path == "/frame" {
            add_ns(&shared.stats.send_cpu_ns, thread_cpu().saturating_sub(cpu0));
            shared.stats.sent.fetch_add(1, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::{Read, Write};

    fn status(addr: SocketAddr) -> String {
        let mut s = std::net::TcpStream::connect(addr).unwrap();
        write!(s, "GET /status HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
        let mut r = String::new();
        s.read_to_string(&mut r).unwrap();
        r
    }

    #[test]
    fn no_copy_is_made_while_the_last_one_is_untaken() {
        let opts = LiveOptions {
            port: 0,
            interval: 0.0,
            ..LiveOptions::default()
        };
        let live = Live::start(opts, Arc::new(AtomicBool::new(false))).unwrap();
        let world = World::new();
        let snap =
            |w: &World| Snapshot::capture(w, &Histories::default(), None, &live.opts.spec, true);
        assert!(live.due(0, false), "the first snapshot is due");
        live.offer(snap(&world).unwrap());
        // Nobody asked: the next steps copy nothing.
        assert!(!live.due(1, false) && !live.due(50, false));
        assert!(live.due(50, true), "a forced snapshot is always taken");
        // A request takes the snapshot (version 1); the next one is due again.
        assert!(status(live.addr()).contains("\"version\":1"));
        assert!(live.due(51, false));
    }
}
