// The Canon et al. (2003) width sweep's report, from the merged results of the sweep
// (scripts/canon2003/sweep.rhai): per width the mean over seeds (and the range) of the achieved
// W_r and of the mean and maximum contact force normalized by closure x d_mean^2.
// Writes SWEEP_OUT/summary.csv (one row per run), summary.json and canon_forces.png, canon_mean.png.
// `ballast sweep merge scripts/canon2003/sweep.rhai` runs it with
//   --set merged=SWEEP_OUT/merged.json --set sweep_out=SWEEP_OUT
import "flowback" as fb;

let quick = is_def_var("quick") && quick;
let root = if is_def_var("sweep_out") { sweep_out } else if quick { fb::repo_root() + "out/quick/canon2003" } else { fb::repo_root() + "out/canon2003" };
let merged_file = if is_def_var("merged") { merged } else { `${root}/merged.json` };
// The check of every shipped script runs this with quick=true before any sweep: an empty report.
if !file_exists(merged_file) && !quick {
    throw "canon2003 report: no merged results at " + merged_file + ": run `ballast sweep merge scripts/canon2003/sweep.rhai` first";
}
let m = if file_exists(merged_file) { fb::load(merged_file) } else {
    print(`canon2003 report: nothing merged yet at ${merged_file} (ballast sweep run / merge scripts/canon2003/sweep.rhai --set quick=true)`);
    #{ tasks: [], missing: [], failed: [] }
};
let rows = [];
let seeds = 0;
let seconds = 0.0;
let csv = "w_nominal,seed,w_ratio,grains,porosity,mean_norm,max_norm,mean_norm_all,max_norm_all,contacts,seconds\n";
let widths = [];
for t in m.tasks {
    let r = t.results;
    rows.push(r);
    if t.params.seed > seeds { seeds = t.params.seed; }
    if !widths.contains(t.params.w_ratio) { widths.push(t.params.w_ratio); }
    seconds += r.seconds;
    csv += `${t.params.w_ratio},${t.params.seed},${r.w_ratio},${r.grains},${r.porosity},${r.mean},${r.max},${r.mean_all},${r.max_all},${r.count},${r.seconds}` + "\n";
}
for i in m.missing + m.failed { print(`canon2003 report: task ${i} has no results (ballast sweep status scripts/canon2003/sweep.rhai)`); }
write_text(`${root}/summary.csv`, csv);

// Per width: mean over seeds (and the range) of W_r, mean and max normalized force.
let xs = []; let mean = []; let mlo = []; let mhi = []; let mx = []; let xlo = []; let xhi = [];
for w in widths {
    let sel = rows.filter(|r| r.w_nominal == w);
    let n = sel.len().to_float();
    let a = 0.0; let b = 0.0; let c = 0.0;
    let alo = 1e30; let ahi = -1e30; let blo = 1e30; let bhi = -1e30;
    for r in sel {
        a += r.w_ratio; b += r.mean; c += r.max;
        if r.mean < alo { alo = r.mean; } if r.mean > ahi { ahi = r.mean; }
        if r.max < blo { blo = r.max; } if r.max > bhi { bhi = r.max; }
    }
    xs.push(a / n); mean.push(b / n); mx.push(c / n);
    mlo.push(alo); mhi.push(ahi); xlo.push(blo); xhi.push(bhi);
}
plot_xy(`${root}/canon_forces.png`, #{
    title: "Contact forces normalized by closure x d^2 against W_r (2000 psi; mean of seeds, bars: range)",
    xlabel: "relative width W_r = w_f / d_p", xunit: "-", ylabel: "F / (sigma_c d^2)", yunit: "-", ymin: 0.0,
    series: [#{ name: "max (Fig. 3.3)", x: xs, y: mx, lo: xlo, hi: xhi },
             #{ name: "mean (Fig. 3.2)", x: xs, y: mean, lo: mlo, hi: mhi }] });
plot_xy(`${root}/canon_mean.png`, #{
    title: "Mean contact force normalized by closure x d^2 against W_r (2000 psi)",
    xlabel: "relative width W_r = w_f / d_p", xunit: "-", ylabel: "mean F / (sigma_c d^2)", yunit: "-", ymin: 0.0,
    series: [#{ name: "mean (Fig. 3.2)", x: xs, y: mean, lo: mlo, hi: mhi }] });
let summary = #{ widths: xs, mean: mean, max: mx, mean_lo: mlo, mean_hi: mhi, max_lo: xlo, max_hi: xhi,
                 runs: rows.len(), seeds: seeds, seconds: seconds };
write_text(`${root}/summary.json`, summary.to_json());
for i in 0..xs.len() { print(`W_r ${fb::fmt(xs[i], 3)}: mean ${fb::fmt(mean[i], 3)}, max ${fb::fmt(mx[i], 3)}`); }
print(`canon2003: ${rows.len()} runs, ${fb::fmt(seconds, 3)} s of run time in all; ${root}/canon_forces.png`);
