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
//       [--set variants="planes,grains"]   the model variants to run (default: all of VARIANTS)
//
// Model variants (VARIANTS below): each is a set of flowback parameters run over every case.
// The first is the default model of stdlib flowback; it runs DEFAULT_SEEDS seeds, the others
// OTHER_SEEDS (--set seeds=N gives every variant N). The verdict rule is the same for all.
//
// Outputs: out/asgian1995/VARIANT/CASE/seedN/ (results.json, history.csv, pictures, run.log),
// the merged tables in out/asgian1995/, docs/flowback.md and its pictures in docs/flowback/ (from
// the template scripts/asgian1995/flowback.md.in), and each run's results.json kept under
// docs/flowback/runs/VARIANT/CASE/seedN.json, from which the report is regenerated.

if !is_def_var("sweep_definition") {
    print("This file is a sweep definition: ballast sweep run scripts/asgian1995/run_all.rhai, then ballast sweep merge scripts/asgian1995/run_all.rhai (docs/sweeps.md).");
}
let all_cases = ["1", "2", "3", "3a", "3b", "3c", "4", "5"];
let cases = if is_def_var("cases") { `${cases}`.split(",") } else { all_cases };
for c in cases { if !all_cases.contains(c) { throw `run_all: unknown case '${c}' (the cases are ${all_cases})`; } }
let quick = is_def_var("quick") && quick;
// The variants (the report takes each run's variant and parameters from its results).
const VARIANTS = [
    #{ name: "planes", params: "faces=planes" },   // two smooth rigid planes, depth 6 d_p, face opened after the consolidation (stdlib default)
    #{ name: "planes_open", params: "faces=planes,consolidate_open=true" },   // as planes, the face opened before the consolidation
    #{ name: "grains", params: "faces=grains,y_ratio=8" },   // faces of fixed-size grains (d_p), depth 8 d_p from the paper's counts, face opened after the consolidation
    #{ name: "grains_open", params: "faces=grains,y_ratio=8,consolidate_open=true" },   // as grains, the face opened before the consolidation (Fig. 3.4: the arch formed by the closure stress)
    #{ name: "grains_rr01", params: "faces=grains,y_ratio=8,rolling_friction=0.1" },   // as grains, with rolling resistance mu_r = 0.1 (EPSD2)
    #{ name: "grains_rr03", params: "faces=grains,y_ratio=8,rolling_friction=0.3" },   // as grains, with rolling resistance mu_r = 0.3 (EPSD2)
];
const DEFAULT_SEEDS = 5;
const OTHER_SEEDS = 3;
let names = VARIANTS.map(|v| v.name);
let chosen = if is_def_var("variants") { `${variants}`.split(",") } else if quick { [names[0]] } else { names };
for v in chosen { if !names.contains(v) { throw `run_all: unknown variant '${v}' (the variants are ${names})`; } }
if is_def_var("seeds") && (type_of(seeds) != "i64" || seeds < 1) { throw `run_all: seeds must be a whole number >= 1, got ${seeds}`; }
let extra = if is_def_var("params") { "," + params } else { "" };
// One explicit case per variant and seed, crossed with the grid of Table 3.1's cases.
let runs = [];
for v in VARIANTS {
    if !chosen.contains(v.name) { continue; }
    let n = if is_def_var("seeds") { seeds } else if quick { 1 } else if v.name == names[0] { DEFAULT_SEEDS } else { OTHER_SEEDS };
    for s in 1..=n { runs.push(#{ variant: v.name, params: v.params + extra, seed: s }); }
}
let set = #{};
if quick { set.quick = true; }
// Longest cases first, so the workers stay busy (cases 1, 4, 5 have the most grains).
let order = ["1", "4", "5", "2", "3", "3a", "3b", "3c"];
#{
    name: "asgian1995",
    script: "case_{case_id}.rhai",
    out: if quick { "../../out/quick/asgian1995" } else { "../../out/asgian1995" },
    params: #{ case_id: "the case of Table 3.1 (picks the script)", seed: "the pack's random seed",
               quick: "reduced slot", params: "flowback parameters, name=value,...",
               variant: "the model variant's name (its parameters are in params)" },
    cases: runs,
    grid: #{ case_id: order.filter(|c| cases.contains(c)) },
    set: set,
    folder: "{variant}/{case_id}/seed{seed}",
    fields: ["verdict", "produced", "closure_dp", "grains", "w_ratio", "mean_force", "seconds"],
    replicate: ["seed"],
    report: "report.rhai",
}
