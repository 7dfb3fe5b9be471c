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

use crate::cli::CliError;
use std::fmt::Display;
use std::str::FromStr;

/// The `--name value` options of one workload: every name known, given at most once, with a
/// value; [`Args::set`] parses a value into its option.
pub struct Args<'a> {
    pairs: Vec<(&'a str, &'a str)>,
}

impl<'a> Args<'a> {
    /// Read `args` as `--name value` pairs; `known` lists the workload's option names.
    pub fn parse(args: &'a [String], known: &[&str]) -> Result<Self, CliError> {
        let mut pairs: Vec<(&str, &str)> = Vec::new();
        let mut it = args.iter();
        while let Some(a) = it.next() {
            if !known.contains(&a.as_str()) {
                return Err(CliError::Usage(format!(
                    "unknown option '{a}' (expected {})",
                    known.join(", ")
                )));
            }
            let v = it
                .next()
                .ok_or_else(|| CliError::Usage(format!("{a} needs a value")))?;
            if pairs.iter().any(|(n, _)| n == a) {
                return Err(CliError::Usage(format!("{a} is given twice")));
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
    pub fn set<T: FromStr>(&self, name: &str, slot: &mut T) -> Result<bool, CliError>
    where
        T::Err: Display,
    {
        match self.raw(name) {
            None => Ok(false),
            Some(v) => {
                *slot = v
                    .parse()
                    .map_err(|e| CliError::Usage(format!("{name} '{v}': {e}")))?;
                Ok(true)
            }
        }
    }

    /// Option `name` parsed, where it is given.
    pub fn get<T: FromStr>(&self, name: &str) -> Result<Option<T>, CliError>
    where
        T::Err: Display,
    {
        self.raw(name)
            .map(|v| {
                v.parse()
                    .map_err(|e| CliError::Usage(format!("{name} '{v}': {e}")))
            })
            .transpose()
    }

    /// A `--threads` list such as `1,2` into `slot`, where it is given: thread counts, each
    /// at least 1.
    pub fn threads(&self, slot: &mut Vec<usize>) -> Result<bool, CliError> {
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
pub fn parse_thread_list(s: &str) -> Result<Vec<usize>, CliError> {
    let threads: Vec<usize> = s
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<usize>()
                .map_err(|e| CliError::Usage(format!("--threads '{s}': {e}")))
        })
        .collect::<Result<_, _>>()?;
    if threads.contains(&0) {
        return Err(CliError::Usage(
            "--threads: give counts >= 1, e.g. 1,2".into(),
        ));
    }
    Ok(threads)
}

const USAGE: &str = "usage: ballast bench settle [--n N] [--settle S] [--steps S] [--threads T[,T..]] [--seed S] [--lammps-data FILE] [--bed FILE [--tile K]] [--skin S] [--rolling-friction MU_R] [--law linear|hertz] [--order bed|morton]
       ballast bench flowback [--windows W] [--threads T[,T..]] [--repeats R] [--seed S]
       ballast bench script [--balls N] [--steps S] [--repeats R]
       ballast bench pack [--n N] [--porosity P] [--stress S] [--threads T] [--seed S] [--servo-cycles N]
       ballast bench fluid [--n N] [--steps S] [--threads T[,T..]] [--cells C] [--interval I] [--warmup S] [--bed FILE [--tile K]]";

/// `ballast bench WORKLOAD [OPTIONS]`: the exit code ([`CliError::exit_code`]: 2 for bad
/// options, 1 for a run that failed). `peak` reads the allocator's peak for the memory figures.
pub fn main(args: &[String], peak: &dyn Fn() -> usize) -> i32 {
    if !matches!(
        args.first().map(String::as_str),
        Some("settle" | "flowback" | "script" | "pack" | "fluid")
    ) {
        eprintln!("{USAGE}");
        return 2;
    }
    match bench(args, peak) {
        Ok(()) => 0,
        Err(e @ CliError::Usage(_)) => {
            eprintln!("{}\n{USAGE}", e.report());
            e.exit_code()
        }
        Err(e) => {
            eprintln!("{}", e.report());
            e.exit_code()
        }
    }
}

/// Parses the options of workload `args[0]` and runs it.
fn bench(args: &[String], peak: &dyn Fn() -> usize) -> Result<(), CliError> {
    let rest = args.get(1..).unwrap_or(&[]);
    match args.first().map(String::as_str) {
        Some("settle") => settle::run_settle(&settle::parse_settle_args(rest)?, peak),
        Some("flowback") => flowback::run(&flowback::parse_args(rest)?),
        Some("script") => script::run(&script::parse_args(rest)?),
        Some("pack") => pack::run_pack(&pack::parse_pack_args(rest)?).map(|_| ()),
        Some("fluid") => fluid::run_fluid(&fluid::parse_fluid_args(rest)?),
        _ => Err(CliError::Usage("name a benchmark workload".into())),
    }
}
