// The whole flowback study as a sweep definition: every case of Asgian et al. (1995) Table 3.1
// with several seeds (Monte-Carlo realizations, one process per run). `ballast sweep merge` then
// runs report.rhai, which writes docs/flowback.md (our verdict beside the paper's, figures, run
// times) from the merged results, with the Canon et al. (2003) width sweep
// (scripts/canon2003/sweep.rhai) when that one has been merged.
//
// On this machine (N processes at a time, default: the cores; a rerun resumes):
//   ballast sweep run scripts/asgian1995/run_all.rhai [--workers N]
//   ballast sweep merge scripts/asgian1995/run_all.rhai
// On a Slurm cluster (one array element per run; see docs/sweeps.md):
//   ballast sweep slurm scripts/asgian1995/run_all.rhai --time 2:00:00 --submit
//   ballast sweep status scripts/asgian1995/run_all.rhai
//   ballast sweep merge scripts/asgian1995/run_all.rhai
// Give every command the same options:
//       [--set seeds=3]            seeds per case
//       [--set cases="3c,3,1"]     a subset of the cases (default: all eight)
//       [--set params="k=v,..."]   any flowback parameter for every case (see stdlib/flowback.rhai)
//       [--set quick=true]         reduced slots, one seed (CI-sized; results under
//                                  out/quick/asgian1995, the report in out/quick/asgian1995/flowback.md)
//
// Outputs: out/asgian1995/CASE/seedN/ (results.json, history.csv, pictures, run.log), the merged
// tables in out/asgian1995/, docs/flowback.md and its pictures in docs/flowback/ (from the
// template scripts/asgian1995/flowback.md.in).

if !is_def_var("sweep_definition") {
    print("This file is a sweep definition: ballast sweep run scripts/asgian1995/run_all.rhai, then ballast sweep merge scripts/asgian1995/run_all.rhai (docs/sweeps.md).");
}
let all_cases = ["1", "2", "3", "3a", "3b", "3c", "4", "5"];
let cases = if is_def_var("cases") { `${cases}`.split(",") } else { all_cases };
for c in cases { if !all_cases.contains(c) { throw `run_all: unknown case '${c}' (the cases are ${all_cases})`; } }
let quick = is_def_var("quick") && quick;
let seeds = if is_def_var("seeds") { seeds } else if quick { 1 } else { 3 };
let set = #{};
if quick { set.quick = true; }
if is_def_var("params") { set.params = params; }
// Longest cases first, so the workers stay busy (cases 1, 4, 5 have the most grains).
let order = ["1", "4", "5", "2", "3", "3a", "3b", "3c"];
#{
    name: "asgian1995",
    script: "case_{case_id}.rhai",
    out: if quick { "../../out/quick/asgian1995" } else { "../../out/asgian1995" },
    params: #{ case_id: "the case of Table 3.1 (picks the script)", seed: "the pack's random seed",
               quick: "reduced slot", params: "flowback parameters, name=value,..." },
    grid: #{ case_id: order.filter(|c| cases.contains(c)) },
    seeds: seeds,
    set: set,
    folder: "{case_id}/seed{seed}",
    fields: ["verdict", "produced", "closure_dp", "grains", "w_ratio", "mean_force", "seconds"],
    report: "report.rhai",
}
