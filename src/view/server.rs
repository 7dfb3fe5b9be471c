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
//! Routes: `GET /` (the page), `GET /status` (step, time, ratio, histories, frame version),
//! `GET /frame` (the latest frame), `POST /stop` (sets the interrupt flag: the cycle stops at
//! the next step boundary, as on Ctrl-C).

use super::{Frame, HtmlSpec, RawFrame};
use crate::core::World;
use crate::io::history::Histories;
use crate::io::IoResult;
use std::fmt::Write as _;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Instant;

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

struct Shared {
    /// The latest snapshot offered and not yet taken by the server.
    slot: Mutex<Option<Snapshot>>,
    /// The session's stop flag, set by `POST /stop`.
    interrupt: Arc<AtomicBool>,
    /// Set with `interrupt` by `POST /stop`, so the message of the stopped cycle can say
    /// where the stop came from; cleared with the session's stop flag.
    stop_requested: AtomicBool,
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

    /// Hand a snapshot to the server without waiting: dropped when the server holds the slot.
    pub fn offer(&self, snap: Snapshot) {
        let step = snap.frame.step();
        if let Ok(mut slot) = self.shared.slot.try_lock() {
            *slot = Some(snap);
            self.last_step.store(step, Ordering::Relaxed);
            if let Ok(mut t) = self.last_time.try_lock() {
                *t = Some(Instant::now());
            }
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
        let path = rq.url().split('?').next().unwrap_or("").to_string();
        let post = *rq.method() == tiny_http::Method::Post;
        let (code, ctype, body): (u16, &str, Vec<u8>) = match (post, path.as_str()) {
            (false, "/") | (false, "/index.html") => {
                (200, "text/html; charset=utf-8", page.as_bytes().to_vec())
            }
            (false, "/status") => (200, "application/json", enc.status.as_bytes().to_vec()),
            (false, "/frame") => (200, "application/json", enc.frame.as_bytes().to_vec()),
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
