//! Benchmark workloads behind `ballast bench` (speed and memory are measured here, never in
//! tests): `settle` (the settle-N bed, side by side with LAMMPS), `flowback` (the flowback
//! study's case 3c as the demo runs it), `pack`, `fluid` and `script` (the Rhai bridge). Each
//! reads its `--name value` options through [`Args`]; [`memory`] is the counting allocator the
//! binary installs for the memory figures.

pub mod flowback;
pub mod fluid;
pub mod memory;
pub mod pack;
pub mod script;
pub mod settle;

use std::fmt::Display;
use std::str::FromStr;

/// The `--name value` options of one workload: every name known, given at most once, with a
/// value; [`Args::set`] parses a value into its option.
pub struct Args<'a> {
    pairs: Vec<(&'a str, &'a str)>,
}

impl<'a> Args<'a> {
    /// Read `args` as `--name value` pairs; `known` lists the workload's option names.
    pub fn parse(args: &'a [String], known: &[&str]) -> Result<Self, String> {
        let mut pairs: Vec<(&str, &str)> = Vec::new();
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if !known.contains(&a.as_str()) {
                return Err(format!(
                    "unknown option '{a}' (expected {})",
                    known.join(", ")
                ));
            }
            let v = it.next().ok_or_else(|| format!("{a} needs a value"))?;
            if pairs.iter().any(|(n, _)| n == a) {
                return Err(format!("{a} is given twice"));
            }
            pairs.push((a.as_str(), v.as_str()));
        }
        Ok(Args { pairs })
    }

    /// The value of option `name` as given, if it is.
    pub fn raw(&self, name: &str) -> Option<&'a str> {
        self.pairs.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
    }

    /// Parse option `name` into `slot` where it is given; returns whether it was.
    pub fn set<T: FromStr>(&self, name: &str, slot: &mut T) -> Result<bool, String>
    where
        T::Err: Display,
    {
        match self.raw(name) {
            None => Ok(false),
            Some(v) => {
                *slot = v.parse().map_err(|e| format!("{name} '{v}': {e}"))?;
                Ok(true)
            }
        }
    }

    /// Option `name` parsed, where it is given.
    pub fn get<T: FromStr>(&self, name: &str) -> Result<Option<T>, String>
    where
        T::Err: Display,
    {
        self.raw(name)
            .map(|v| v.parse().map_err(|e| format!("{name} '{v}': {e}")))
            .transpose()
    }

    /// A `--threads` list such as `1,2` into `slot`, where it is given: thread counts, each
    /// at least 1.
    pub fn threads(&self, slot: &mut Vec<usize>) -> Result<bool, String> {
        match self.raw("--threads") {
            None => Ok(false),
            Some(s) => {
                *slot = parse_thread_list(s)?;
                Ok(true)
            }
        }
    }
}

/// A `--threads` list such as `1,2`: thread counts, each at least 1.
pub fn parse_thread_list(s: &str) -> Result<Vec<usize>, String> {
    let threads: Vec<usize> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<usize>()
                .map_err(|e| format!("--threads '{s}': {e}"))
        })
        .collect::<Result<_, _>>()?;
    if threads.contains(&0) {
        return Err("--threads: give counts >= 1, e.g. 1,2".into());
    }
    Ok(threads)
}

const USAGE: &str = "usage: ballast bench settle [--n N] [--settle S] [--steps S] [--threads T[,T..]] [--seed S] [--lammps-data FILE] [--bed FILE [--tile K]] [--skin S] [--rolling-friction MU_R] [--law linear|hertz]
       ballast bench flowback [--windows W] [--threads T[,T..]] [--repeats R] [--seed S]
       ballast bench script [--balls N] [--steps S] [--repeats R]
       ballast bench pack [--n N] [--porosity P] [--stress S] [--threads T] [--seed S] [--servo-cycles N]
       ballast bench fluid [--n N] [--steps S] [--threads T[,T..]] [--cells C] [--interval I] [--warmup S] [--bed FILE [--tile K]]";

/// `ballast bench WORKLOAD [OPTIONS]`: the exit code (2: bad options, 1: the run failed).
/// `peak` reads the allocator's peak for the memory figures.
pub fn main(args: &[String], peak: &dyn Fn() -> usize) -> i32 {
    let rest = args.get(1..).unwrap_or(&[]);
    let run = match args.first().map(String::as_str) {
        Some("settle") => settle::parse_settle_args(rest).map(|o| settle::run_settle(&o, peak)),
        Some("flowback") => flowback::parse_args(rest).map(|o| flowback::run(&o)),
        Some("script") => script::parse_args(rest).map(|o| script::run(&o)),
        Some("pack") => pack::parse_pack_args(rest).map(|o| pack::run_pack(&o).map(|_| ())),
        Some("fluid") => fluid::parse_fluid_args(rest).map(|o| fluid::run_fluid(&o)),
        _ => {
            eprintln!("{USAGE}");
            return 2;
        }
    };
    match run {
        Err(e) => {
            eprintln!("error: {e}\n{USAGE}");
            2
        }
        Ok(Err(e)) => {
            eprintln!("error: {e}");
            1
        }
        Ok(Ok(())) => 0,
    }
}
