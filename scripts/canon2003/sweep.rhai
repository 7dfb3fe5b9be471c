// Canon et al. (2003), seed Figures 3.2 and 3.3, as a sweep definition: scripts/canon2003/width.rhai
// once per relative width W_r = w_f / d_p and seed (eight seeds by default: the maximum force is
// one extreme value per pack and needs them). `ballast sweep merge` then runs report.rhai, which
// writes out/canon2003/summary.json, summary.csv and canon_forces.png.
//
// On this machine (N processes at a time, default: the cores; a rerun resumes):
//   ballast sweep run scripts/canon2003/sweep.rhai [--workers N] [--set seeds=8] [--set quick=true]
//   ballast sweep merge scripts/canon2003/sweep.rhai
// On a Slurm cluster (one array element per run; see docs/sweeps.md):
//   ballast sweep slurm scripts/canon2003/sweep.rhai --time 1:00:00 --submit
//   ballast sweep status scripts/canon2003/sweep.rhai
//   ballast sweep merge scripts/canon2003/sweep.rhai
// (quick: slots 8 x 4 d_p, one seed, no pictures, under out/quick/canon2003)
if !is_def_var("sweep_definition") {
    print("This file is a sweep definition: ballast sweep run scripts/canon2003/sweep.rhai, then ballast sweep merge scripts/canon2003/sweep.rhai (docs/sweeps.md).");
}
let quick = is_def_var("quick") && quick;
let seeds = if is_def_var("seeds") { seeds } else if quick { 1 } else { 8 };
#{
    name: "canon2003",
    script: "width.rhai",
    out: if quick { "../../out/quick/canon2003" } else { "../../out/canon2003" },
    params: #{ w_ratio: "nominal relative width w_f / d_p, -", seed: "the pack's random seed", quick: "reduced slot" },
    grid: #{ w_ratio: [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 14.0, 20.0] },
    seeds: seeds,
    set: if quick { #{ quick: true } } else { #{} },
    folder: "W{w_ratio}/seed{seed}",
    fields: ["w_ratio", "mean", "max", "grains", "porosity", "seconds"],
    report: "report.rhai",
}
