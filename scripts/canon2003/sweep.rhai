// Canon et al. (2003), seed Figures 3.2 and 3.3: mean and maximum contact force normalized by
// closure stress x d_mean^2 against the relative width W_r = w_f / d_p, at 2000 psi.
// Runs scripts/canon2003/width.rhai once per width and seed (in parallel processes), then
// writes out/canon2003/summary.json, summary.csv and canon_forces.png.
//
//   ballast run scripts/canon2003/sweep.rhai [--set seeds=8] [--set parallel=2] [--set quick=true]
// (eight seeds by default: the maximum force is one extreme value per pack and needs them)
// (quick: slots 8 x 4 d_p, one seed, no pictures, written under the system's temporary folder)
import "flowback" as fb;

let widths = [3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 14.0, 20.0];
let quick = is_def_var("quick") && quick;
let seeds = if is_def_var("seeds") { seeds } else if quick { 1 } else { 8 };
let parallel = if is_def_var("parallel") { parallel } else { cpu_count() };
let root = if is_def_var("out") { out } else { let r = fb::out_dir("canon2003", "", quick); r.sub_string(0, r.len() - 1) };
let lib = if is_def_var("lib") { ["--lib", lib] } else { [] };

let jobs = [];
for w in widths {
    for s in 1..=seeds {
        let dir = `${root}/W${w}/seed${s}`;
        let args = ["run"] + lib + [fb::locate("scripts/canon2003/width.rhai"), "--threads", "1",
                    "--set", `w_ratio=${w}`, "--set", `seed=${s}`, "--set", `out=${dir}`];
        if quick { args += ["--set", "quick=true"]; }
        jobs.push(#{ args: args, log: `${dir}/run.log`, dir: dir, w: w, seed: s });
    }
}
print(`canon2003: ${jobs.len()} runs, ${parallel} at a time`);
let t0 = timestamp();
let done = run_jobs(jobs, parallel);
let rows = [];
let csv = "w_nominal,seed,w_ratio,grains,porosity,mean_norm,max_norm,mean_norm_all,max_norm_all,contacts,seconds\n";
for k in 0..jobs.len() {
    let j = jobs[k];
    if done[k].rc != 0 { print(`canon2003: W_r ${j.w} seed ${j.seed} failed (rc ${done[k].rc}), see ${j.log}`); continue; }
    let r = fb::load(`${j.dir}/results.json`);
    rows.push(r);
    csv += `${j.w},${j.seed},${r.w_ratio},${r.grains},${r.porosity},${r.mean},${r.max},${r.mean_all},${r.max_all},${r.count},${done[k].seconds}` + "\n";
}
write_text(`${root}/summary.csv`, csv);

// Per width: mean over seeds (and the range) of W_r, mean and max normalized force.
let xs = []; let mean = []; let mlo = []; let mhi = []; let mx = []; let xlo = []; let xhi = [];
for w in widths {
    let sel = rows.filter(|r| r.w_nominal == w);
    if sel.len() == 0 { continue; }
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
                 runs: rows.len(), seeds: seeds, seconds: t0.elapsed };
write_text(`${root}/summary.json`, summary.to_json());
for i in 0..xs.len() { print(`W_r ${fb::fmt(xs[i], 3)}: mean ${fb::fmt(mean[i], 3)}, max ${fb::fmt(mx[i], 3)}`); }
print(`canon2003: ${rows.len()} runs in ${fb::fmt(t0.elapsed, 3)} s; ${root}/canon_forces.png`);
