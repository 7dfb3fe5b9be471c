//! Progress of long commands (`cycle`, `solve`, `generate`, `expand`): a bar with rate and
//! ETA (indicatif) when standard error is a terminal, otherwise one plain line every few
//! seconds. Nothing is shown for a command that ends within [`Progress::DELAY`].
//!
//! `BALLAST_PROGRESS=off|plain|bar` overrides the choice (`off` in scripts that parse stderr);
//! `BALLAST_PROGRESS_EVERY=S` sets the seconds between plain lines (and caps the initial delay
//! at S), for logs that want more or fewer lines.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The bars on screen (innermost last), so that output printed meanwhile can hide them.
static SHOWN: Mutex<Vec<(u64, ProgressBar)>> = Mutex::new(Vec::new());
static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Runs `f` (which prints) with the progress bar on screen hidden, then redraws it, so that
/// the printed lines do not leave copies of the bar in the scrollback.
pub fn suspend<R>(f: impl FnOnce() -> R) -> R {
    let bar = SHOWN
        .lock()
        .ok()
        .and_then(|v| v.last().map(|(_, b)| b.clone()));
    match bar {
        Some(b) => b.suspend(f),
        None => f(),
    }
}

/// A rate as the bar and the plain line show it: a whole number per second (`111054/s`).
pub fn rate_text(per_sec: f64) -> String {
    if per_sec.is_finite() {
        format!("{per_sec:.0}/s")
    } else {
        "-/s".to_string()
    }
}

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Not at all.
    Off,
    /// A line on stderr every [`Progress::PLAIN_EVERY`].
    Plain,
    /// An indicatif bar on stderr.
    Bar,
}

impl Mode {
    /// From `BALLAST_PROGRESS`, else a bar on a terminal and plain lines otherwise.
    pub fn detect() -> Mode {
        match std::env::var("BALLAST_PROGRESS")
            .ok()
            .as_deref()
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("off" | "0" | "none") => Mode::Off,
            Some("plain") => Mode::Plain,
            Some("bar") => Mode::Bar,
            _ => {
                if std::io::stderr().is_terminal() {
                    Mode::Bar
                } else {
                    Mode::Plain
                }
            }
        }
    }
}

/// Progress of one command. Call [`Progress::set`] as often as you like (it is cheap), then
/// [`Progress::finish`].
pub struct Progress {
    mode: Mode,
    label: String,
    unit: &'static str,
    total: Option<u64>,
    start: Instant,
    next_check: Instant,
    last_plain: Instant,
    delay: Duration,
    plain_every: Duration,
    done: u64,
    message: String,
    bar: Option<ProgressBar>,
    /// Tells this bar apart in the list of bars on screen.
    id: u64,
}

impl Progress {
    /// Nothing is shown before this much time has passed.
    pub const DELAY: Duration = Duration::from_millis(1500);
    /// Interval of plain lines.
    pub const PLAIN_EVERY: Duration = Duration::from_secs(5);

    /// Start tracking `label` (e.g. "cycle") of `total` units (`None`: open-ended, like a
    /// `solve` to a ratio), in the mode [`Mode::detect`] picks.
    pub fn new(label: &str, total: Option<u64>, unit: &'static str) -> Progress {
        Progress::with_mode(label, total, unit, Mode::detect())
    }

    /// As [`Progress::new`] with a given mode.
    pub fn with_mode(label: &str, total: Option<u64>, unit: &'static str, mode: Mode) -> Progress {
        let now = Instant::now();
        let every = std::env::var("BALLAST_PROGRESS_EVERY")
            .ok()
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s > 0.0)
            .map(Duration::from_secs_f64);
        let plain_every = every.unwrap_or(Self::PLAIN_EVERY);
        Progress {
            delay: Self::DELAY.min(plain_every),
            plain_every,
            mode,
            label: label.to_string(),
            unit,
            total,
            start: now,
            next_check: now + Duration::from_millis(50).min(plain_every),
            last_plain: now,
            done: 0,
            message: String::new(),
            bar: None,
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        }
    }

    /// Units done so far.
    pub fn set(&mut self, done: u64) {
        self.set_with(done, String::new);
    }

    /// Units done so far, and a status message computed only when it is shown (at most ten
    /// times a second): `progress.set_with(step, || format!("ratio {r:.2e}"))`.
    pub fn set_with(&mut self, done: u64, message: impl FnOnce() -> String) {
        self.done = done;
        if self.mode == Mode::Off {
            return;
        }
        let now = Instant::now();
        if now < self.next_check {
            return;
        }
        self.next_check = now + Duration::from_millis(100).min(self.plain_every);
        if now - self.start < self.delay {
            return;
        }
        let m = message();
        if !m.is_empty() {
            self.message = m;
        }
        match self.mode {
            Mode::Bar => {
                let bar = self.bar.get_or_insert_with(|| {
                    let b = make_bar(&self.label, self.total, self.unit);
                    if let Ok(mut v) = SHOWN.lock() {
                        v.push((self.id, b.clone()));
                    }
                    b
                });
                bar.set_position(done);
                if !self.message.is_empty() {
                    bar.set_message(self.message.clone());
                }
            }
            Mode::Plain => {
                if now - self.last_plain >= self.plain_every {
                    self.last_plain = now;
                    eprintln!("{}", self.line());
                }
            }
            Mode::Off => {}
        }
    }

    /// A short status shown beside the count (`ratio 3.2e-4`).
    pub fn set_message(&mut self, message: impl Into<String>) {
        self.message = message.into();
    }

    /// The plain progress line: `cycle: 12000/50000 steps (24%), 2400 steps/s, ETA 16 s`.
    pub fn line(&self) -> String {
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = self.done as f64 / secs;
        let mut s = match self.total {
            Some(t) if t > 0 => format!(
                "{}: {}/{} {} ({:.0}%), {:.0} {}/s",
                self.label,
                self.done,
                t,
                self.unit,
                100.0 * self.done as f64 / t as f64,
                rate,
                self.unit
            ),
            _ => format!(
                "{}: {} {}, {:.0} {}/s",
                self.label, self.done, self.unit, rate, self.unit
            ),
        };
        if let Some(t) = self.total {
            if rate > 0.0 && self.done < t {
                s.push_str(&format!(", ETA {}", human((t - self.done) as f64 / rate)));
            }
        }
        if !self.message.is_empty() {
            s.push_str(", ");
            s.push_str(&self.message);
        }
        s
    }

    /// Close the bar (or print nothing more in plain mode).
    pub fn finish(mut self) {
        self.close();
        let _ = std::io::stderr().flush();
    }

    fn close(&mut self) {
        if let Some(bar) = self.bar.take() {
            if let Ok(mut v) = SHOWN.lock() {
                v.retain(|(id, _)| *id != self.id);
            }
            bar.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.close();
    }
}

fn make_bar(label: &str, total: Option<u64>, unit: &str) -> ProgressBar {
    let bar = match total {
        Some(t) => ProgressBar::with_draw_target(Some(t), ProgressDrawTarget::stderr()),
        None => ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr()),
    };
    let template = match total {
        Some(_) => format!(
            "{label} [{{bar:30.cyan/blue}}] {{pos}}/{{len}} {unit} {{rate}} ETA {{eta}} {{msg}}"
        ),
        None => format!("{label} {{spinner}} {{pos}} {unit} {{rate}} {{elapsed}} {{msg}}"),
    };
    if let Ok(style) = ProgressStyle::with_template(&template) {
        // indicatif's own `{per_sec}` shows `111,054.2295/s`.
        let rate = |s: &ProgressState, w: &mut dyn std::fmt::Write| {
            let _ = w.write_str(&rate_text(s.per_sec()));
        };
        bar.set_style(style.with_key("rate", rate).progress_chars("=> "));
    }
    bar
}

fn human(secs: f64) -> String {
    if secs < 90.0 {
        format!("{secs:.0} s")
    } else if secs < 5400.0 {
        format!("{:.0} min", secs / 60.0)
    } else {
        format!("{:.1} h", secs / 3600.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_are_whole_numbers() {
        assert_eq!(rate_text(111_054.229_5), "111054/s");
        assert_eq!(rate_text(0.4), "0/s");
        assert_eq!(rate_text(f64::INFINITY), "-/s");
    }

    #[test]
    fn printing_suspends_the_bar_on_screen() {
        let mut p = Progress::with_mode("cycle", Some(10), "steps", Mode::Bar);
        p.start -= Progress::DELAY * 2;
        p.next_check = Instant::now() - Duration::from_millis(1);
        p.set(3);
        let on_screen = |id: u64| SHOWN.lock().unwrap().iter().any(|(i, _)| *i == id);
        assert!(on_screen(p.id), "the bar is registered once shown");
        assert_eq!(suspend(|| 7), 7);
        let id = p.id;
        p.finish();
        assert!(!on_screen(id), "a finished bar is forgotten");
    }
}
