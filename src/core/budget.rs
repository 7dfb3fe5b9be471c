//! Memory checks before the allocations that scale with a user's number (`ball generate
//! number N`, `clump generate`): the memory needed is estimated up front and an operation that
//! cannot fit is refused with the estimate, instead of the process aborting part-way when an
//! allocation fails. The big arrays are then reserved with `try_reserve`, so an allocation that
//! fails anyway is an error too.

use super::error::{CoreError, CoreResult};
use std::collections::TryReserveError;

/// Bytes one ball costs while the model steps: its arrays (about 180 B), its contact lists
/// and the force pass's scratch (the measured peak is 354 B per ball on one thread and 462 B on
/// two, at 100,000 balls), rounded up.
pub const BALL_BYTES: u64 = 500;

/// Bytes one ball costs while it is placed (radii, positions and the placement grid, freed
/// after): added to [`BALL_BYTES`] for a generate.
pub const PLACEMENT_BYTES: u64 = 64;

/// Memory this process can still allocate, bytes, and where the figure comes from: the least
/// of the system's available memory (`MemAvailable`), the cgroup's limit less its use, and the
/// address-space limit (`ulimit -v`) less the process's size. `None` where none is known.
pub fn available() -> Option<(u64, &'static str)> {
    let mut best: Option<(u64, &'static str)> = None;
    let mut consider = |bytes: Option<u64>, what: &'static str| {
        if let Some(b) = bytes {
            if best.is_none_or(|(x, _)| b < x) {
                best = Some((b, what));
            }
        }
    };
    let read = |p: &str| std::fs::read_to_string(p).ok();
    consider(
        read("/proc/meminfo").and_then(|t| field_kib(&t, "MemAvailable:")),
        "available system memory",
    );
    let cgroup = || -> Option<u64> {
        let max = read("/sys/fs/cgroup/memory.max")?
            .trim()
            .parse::<u64>()
            .ok()?;
        let cur = read("/sys/fs/cgroup/memory.current")?
            .trim()
            .parse::<u64>()
            .ok()?;
        Some(max.saturating_sub(cur))
    };
    consider(cgroup(), "the cgroup memory limit");
    let rlimit = || -> Option<u64> {
        let limit = address_space_limit(&read("/proc/self/limits")?)?;
        let size = field_kib(&read("/proc/self/status")?, "VmSize:")?;
        Some(limit.saturating_sub(size))
    };
    consider(rlimit(), "the address-space limit (ulimit -v)");
    best
}

/// A `NAME:  123 kB` field of a /proc file, in bytes.
fn field_kib(text: &str, name: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with(name))?;
    let kib: u64 = line[name.len()..].split_whitespace().next()?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// The soft "Max address space" limit of /proc/self/limits, bytes (`None`: unlimited).
fn address_space_limit(limits: &str) -> Option<u64> {
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    line["Max address space".len()..]
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// Bytes as "1.2 GB".
fn human(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= 1e9 {
        format!("{:.1} GB", b / 1e9)
    } else {
        format!("{:.0} MB", (b / 1e6).max(1.0))
    }
}

/// Refuse `what` (e.g. "generating 50,000,000 balls") when its estimate of `bytes` exceeds the
/// memory [`available`].
pub fn check(what: &str, bytes: u64) -> CoreResult<()> {
    match available() {
        Some((free, source)) if bytes > free => Err(CoreError::State(format!(
            "{what} needs about {} of memory, but only {} is available ({source}); ask for fewer",
            human(bytes),
            human(free)
        ))),
        _ => Ok(()),
    }
}

/// [`check`] for `balls` new balls placed by a generate.
pub fn check_balls(what: &str, balls: u64) -> CoreResult<()> {
    check(what, balls.saturating_mul(BALL_BYTES + PLACEMENT_BYTES))
}

/// A failed `try_reserve` as an error naming what was being made.
pub fn reserve_error(what: &str, e: TryReserveError) -> CoreError {
    CoreError::State(format!("{what}: out of memory ({e})"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proc_fields_parse() {
        let meminfo = "MemTotal:       16318400 kB\nMemAvailable:    8123456 kB\n";
        assert_eq!(field_kib(meminfo, "MemAvailable:"), Some(8_123_456 * 1024));
        let limits = "Limit                     Soft Limit           Hard Limit           Units\n\
                      Max address space         4294967296           unlimited            bytes\n";
        assert_eq!(address_space_limit(limits), Some(4_294_967_296));
        let unlimited =
            "Max address space         unlimited            unlimited            bytes\n";
        assert_eq!(address_space_limit(unlimited), None);
        assert_eq!(human(11_000_000_000), "11.0 GB");
        assert_eq!(human(340_000_000), "340 MB");
    }
}
