// The flowback study's report, docs/flowback.md, from the merged results of the sweep
// scripts/asgian1995/run_all.rhai (every case of Asgian et al. (1995) Table 3.1, several seeds),
// with the Canon et al. (2003) width sweep's summary when it has been merged
// (scripts/canon2003/sweep.rhai): our verdict beside the paper's, figures, run times.
// `ballast sweep merge scripts/asgian1995/run_all.rhai` runs it with
//   --set merged=SWEEP_OUT/merged.json --set sweep_out=SWEEP_OUT (and the definition's --set)
//       [--set docs=FILE]   where the report goes (default docs/flowback.md; with quick=true
//                           SWEEP_OUT/flowback.md)
// or alone, from the runs kept beside the report (docs/flowback/runs/):
//   ballast run --allow-files scripts/asgian1995/report.rhai
// from the template scripts/asgian1995/flowback.md.in; its pictures go to FOLDER/flowback/.
import "flowback" as fb;

let NL = "\n";

fn join(a, sep) { let t = ""; for i in 0..a.len() { if i > 0 { t += sep; } t += `${a[i]}`; } t }

let all_cases = ["1", "2", "3", "3a", "3b", "3c", "4", "5"];
let quick = is_def_var("quick") && quick;
// The study's own options, for the commands the report shows.
let sets = `${if is_def_var("seeds") { " --set seeds=" + seeds } else { "" }}${if is_def_var("cases") { " --set cases=" + cases } else { "" }}`;
let seeds = if is_def_var("seeds") { seeds } else if quick { 1 } else { 3 };
let extra = if is_def_var("params") { params } else { "" };
let top = fb::repo_root();
let root = if is_def_var("sweep_out") { sweep_out } else if quick { top + "out/quick/asgian1995" } else { top + "out/asgian1995" };
let canon_root = if quick { top + "out/quick/canon2003" } else { top + "out/canon2003" };
let merged_file = if is_def_var("merged") { merged } else { `${root}/merged.json` };
// Without merged results (the check of every shipped script runs this with quick=true before any
// sweep; or a rerun of the report alone) the kept runs below are the report's whole input.
let m = if file_exists(merged_file) { fb::load(merged_file) } else {
    print(`asgian1995 report: nothing merged at ${merged_file}; the report is made from the kept runs`);
    #{ tasks: [], missing: [], failed: [] }
};
let docs = if is_def_var("docs") { docs } else if quick { `${root}/flowback.md` } else { `${top}docs/flowback.md` };
// The report's figures live beside it, in FOLDER/flowback/ (linked relatively).
let figdir = docs.sub_string(0, docs.len() - 3);
sets += `${if extra != "" { " --set params=\"" + extra + "\"" } else { "" }}${if quick { " --set quick=true" } else { "" }}`;
let cmd = `ballast sweep run scripts/asgian1995/run_all.rhai${sets}${NL}    ballast sweep merge scripts/asgian1995/run_all.rhai${sets}`;

// ---------------------------------------------------------------------------------------------
// Collect. Every run's results are kept under FOLDER/flowback/runs/VARIANT/CASE/seedN.json
// (index.json: each variant's parameters), so the report is regenerated from the kept runs of
// every variant, whichever sweep invocation ran them; a run merged now replaces its kept file.
let default_variant = "planes";   // run_all.rhai's first variant: stdlib flowback's default model
let runs_dir = `${figdir}/runs`;
let index_file = `${runs_dir}/index.json`;
let index = if file_exists(index_file) { fb::load(index_file) } else { #{} };
for t in m.tasks {
    let v = if "variant" in t.params { t.params.variant } else { default_variant };
    index[v] = if "params" in t.params { t.params.params } else { "" };
    make_dir(`${runs_dir}/${v}/${t.params.case_id}`);
    write_text(`${runs_dir}/${v}/${t.params.case_id}/seed${t.params.seed}.json`, t.results.to_json());
}
for i in m.missing + m.failed { print(`asgian1995 report: task ${i} has no results (ballast sweep status scripts/asgian1995/run_all.rhai)`); }
if index.len() > 0 { make_dir(runs_dir); write_text(index_file, index.to_json()); }
// variant -> case -> [results], seeds in order.
let by_variant = #{};
for v in index.keys() {
    let cs = #{};
    for c in all_cases {
        let rs = [];
        for s in 1..=50 {
            let f = `${runs_dir}/${v}/${c}/seed${s}.json`;
            if file_exists(f) { rs.push(fb::load(f)); }
        }
        if rs.len() > 0 { cs[c] = rs; }
    }
    by_variant[v] = cs;
}
let by_case = if default_variant in by_variant { by_variant[default_variant] } else { #{} };
let runs = 0;
let run_seconds = 0.0;
for c in by_case.keys() { for r in by_case[c] { runs += 1; run_seconds += r.seconds; } }
let lbf = 4.4482216152605;

fn mean_of(a) { if a.len() == 0 { return 0.0; } let s = 0.0; for x in a { s += x; } s / a.len().to_float() }
fn ok(b) { if b { "yes" } else { "**no**" } }

/// One case's verdict over its seeds: the majority (a tie is "split"), and the means the trends use.
fn verdict_of(rs) {
    let n = rs.len();
    let stable = rs.filter(|r| r.verdict == "stable").len();
    let ours = if 2 * stable > n { "stable" } else if 2 * stable == n { "split" } else { "unstable" };
    let prod = mean_of(rs.map(|r| r.produced.to_float()));
    let w = mean_of(rs.map(|r| r.w_ratio));
    #{ stable: stable, runs: n, frac: stable.to_float() / n.to_float(), ours: ours, paper: rs[0].params.paper.verdict,
       produced: prod, closure: mean_of(rs.map(|r| r.closure_dp)), w: w,
       produced_per_area: prod / (w * rs[0].params.y_ratio) }
}

let table = "| case | w_f/d_p (ours) | d_p (in) | E_f/E_p | closure (psi) | grad p (psi/ft) | grains paper / ours | paper | ours: stable seeds | ours (majority) | match | produced | closure (d_p) | reasons |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
let runtimes = "| case | seeds | steps per run (pack + flow) | wall time per run (s) | of which flow (s) |\n|---|---|---|---|---|\n";
let summary = #{};
for c in all_cases {
    if !(c in by_case) { continue; }
    let rs = by_case[c];
    let v = verdict_of(rs);
    let reasons = [];
    for r in rs { reasons.push(`${r.seed}: ${r.reason}`); }
    let gr = mean_of(rs.map(|r| r.grains.to_float()));
    let p0 = rs[0].params;
    table += `| ${c} | ${fb::fmt(v.w, 3)} (${p0.w_ratio}) | ${fb::fmt(p0.dp / 0.0254, 3)} | ${p0.ef_ratio} | ${fb::fmt(rs[0].closure_psi, 4)} | ${if rs[0].gradient_psi_ft > 0.0 { fb::fmt(rs[0].gradient_psi_ft, 3) } else { "-" }} | ${p0.paper.grains} / ${fb::fmt(gr, 4)} | ${v.paper} | ${v.stable} of ${v.runs} | ${v.ours} | ${ok(v.ours == v.paper)} | ${fb::fmt(v.produced, 3)} | ${fb::fmt(v.closure, 3)} | ${join(reasons, "; ")} |${NL}`;
    let st = mean_of(rs.map(|r| (r.steps_pack + r.steps_flow).to_float()));
    let sp = mean_of(rs.map(|r| r.steps_pack.to_float()));
    runtimes += `| ${c} | ${v.runs} | ${fb::fmt(st, 3)} (${fb::fmt(sp, 3)} + ${fb::fmt(st - sp, 3)}) | ${fb::fmt(mean_of(rs.map(|r| r.seconds)), 3)} | ${fb::fmt(mean_of(rs.map(|r| r.seconds_flow)), 3)} |${NL}`;
    summary[c] = v;
}

// Trends that must hold whatever the verdicts: wider is less stable at the same
// stress (cases 3, 2, 1 at 940 psi), and at 5.5 d_p a larger gradient is less stable (3, 3c, 3b, 3a).
// "Less stable": a smaller fraction of stable seeds, or at equal fractions more closure.
/// #{holds: true/false/() (() = fewer than two cases run), text}
fn chain(summary, ids) {
    let present = ids.filter(|i| i in summary);
    if present.len() < 2 { return #{ holds: (), text: "not enough cases run" }; }
    let okall = true;
    let parts = [];
    for i in 0..present.len() {
        let s = summary[present[i]];
        parts.push(`${present[i]}: ${s.stable}/${s.runs} stable, closure ${fb::fmt(s.closure, 3)} d_p, ${fb::fmt(s.produced, 3)} grains (${fb::fmt(s.produced_per_area, 3)} per d_p^2 of face)`);
        if i > 0 {
            let a = summary[present[i - 1]];
            if !(s.frac <= a.frac && (s.frac < a.frac || s.closure >= a.closure || s.produced_per_area >= a.produced_per_area)) { okall = false; }
        }
    }
    #{ holds: okall, text: join(parts, " -> ") }
}
let width_ids = ["3", "2", "1"];
let gradient_ids = ["3", "3c", "3b", "3a"];
fn trend_line(t, label) {
    if t.holds == () { return `- ${label}: ${t.text}.` + "\n"; }
    `- ${label}: ${if t.holds { "holds" } else { "**does not hold**" }} (${t.text}).` + "\n"
}
let trends = trend_line(chain(summary, width_ids), "wider slots are less stable at 940 psi (5.5 -> 6.5 -> 7.5 d_p)");
trends += trend_line(chain(summary, gradient_ids), "at 5.5 d_p a larger gradient is less stable (0 -> 75 -> 100 -> 150 psi/ft)");

// The variant table: every variant with kept runs, case by case (stable seeds of N, majority,
// match), the matches and both trends by the same rule.
fn trend_cell(t) { if t.holds == () { "-" } else if t.holds { "holds" } else { "**no**" } }
let variants_table = "| variant | parameters |";
for c in all_cases { variants_table += ` ${c} |`; }
variants_table += " matches | width trend | gradient trend |\n|---|---|";
for c in all_cases { variants_table += "---|"; }
variants_table += "---|---|---|\n";
let vnames = by_variant.keys();
vnames.sort();
if vnames.contains(default_variant) { vnames.retain(|x| x != default_variant); vnames.insert(0, default_variant); }
for vn in vnames {
    let cs = by_variant[vn];
    let sm = #{};
    let row = `| ${vn}${if vn == default_variant { " (default)" } else { "" }} | ``${index[vn]}`` |`;
    let matched = 0;
    let judged = 0;
    for c in all_cases {
        if !(c in cs) { row += " - |"; continue; }
        let v = verdict_of(cs[c]);
        sm[c] = v;
        judged += 1;
        if v.ours == v.paper { matched += 1; }
        row += ` ${v.stable}/${v.runs} ${if v.ours == v.paper { v.ours } else { "**" + v.ours + "**" }} |`;
    }
    row += ` ${matched} of ${judged} | ${trend_cell(chain(sm, width_ids))} | ${trend_cell(chain(sm, gradient_ids))} |${NL}`;
    variants_table += row;
}
if vnames.len() == 0 { variants_table = "No runs kept yet.\n"; }

// Case 3c forces beside the paper's.
let forces = "";
if "3c" in by_case {
    let rs = by_case["3c"];
    let mf = mean_of(rs.map(|r| r.mean_force));
    let mp = mean_of(rs.map(|r| r.mean_force_packed));
    let mx = mean_of(rs.map(|r| r.max_force));
    let dr = rs[0].drag_force;
    forces = `| quantity | paper (Asgian et al.) | ballast (mean of ${rs.len()} seeds) |${NL}|---|---|---|${NL}`;
    forces += `| mean grain-grain contact force, packed, face closed | - | ${fb::fmt(mp / lbf, 3)} lbf (${fb::fmt(mp, 3)} N) |${NL}`;
    forces += `| mean grain-grain contact force, after flowback | 0.478 lbf (2.13 N) | ${fb::fmt(mf / lbf, 3)} lbf (${fb::fmt(mf, 3)} N) |${NL}`;
    forces += `| largest contact force, after flowback | - | ${fb::fmt(mx / lbf, 3)} lbf (${fb::fmt(mx, 3)} N) |${NL}`;
    forces += `| drag force on a grain of d_p (n = ${rs[0].params.drag_porosity}) | 7.9e-5 lbf | ${fb::fmt(dr / lbf, 3)} lbf (${fb::fmt(dr, 3)} N) |${NL}`;
    forces += `| drag / mean contact force | 0.016 % | ${fb::fmt(100.0 * dr / mf, 3)} % |${NL}`;
}

// Figures: seed 1 of each case, copied next to the report, and the production curves.
let figures = "";
let curves = [];
let ccurves = [];
for c in all_cases {
    if !(c in by_case) { continue; }
    let r = by_case[c][0];
    // A run kept from an earlier merge may have no pictures on this machine: its copies stay.
    if "stress" in r.files && file_exists(r.files.stress) {
        copy_file(r.files.stress, `${figdir}/case_${c}_stress.png`);
        copy_file(r.files.velocity, `${figdir}/case_${c}_velocity.png`);
    }
    if file_exists(`${figdir}/case_${c}_stress.png`) {
        figures += `### Case ${c} (seed ${r.seed}): ${r.verdict}, paper: ${r.params.paper.verdict}${NL}${NL}`;
        figures += `![case ${c} velocities](flowback/case_${c}_velocity.png)${NL}${NL}![case ${c} stress and force chains](flowback/case_${c}_stress.png)${NL}${NL}`;
    }
    let t = r.series.time.map(|x| x * 1e3);
    curves.push(#{ name: `case ${c}`, x: t, y: r.series.produced });
    ccurves.push(#{ name: `case ${c}`, x: t, y: r.series.closure });
}
if "3c" in by_case {
    let r = by_case["3c"][0];
    let packed = `${r.params.out}/packed.png`;
    if file_exists(packed) { copy_file(packed, `${figdir}/case_3c_packed.png`); }
}
if curves.len() > 0 {
    plot_xy(`${figdir}/production.png`, #{ title: "Grains produced since the face opened (seed 1 of each case)",
        xlabel: "time since opening", xunit: "ms", ylabel: "grains produced", yunit: "-", series: curves });
    plot_xy(`${figdir}/closure.png`, #{ title: "Closure of the top wall since the face opened (seed 1 of each case)",
        xlabel: "time since opening", xunit: "ms", ylabel: "closure / d_p", yunit: "-", series: ccurves });
}

// Canon et al. (2003).
let canon_text = "The Canon sweep has not been merged yet (`ballast sweep run scripts/canon2003/sweep.rhai`, then `ballast sweep merge scripts/canon2003/sweep.rhai`).\n";
// A summary of no runs (a quick report before any sweep) counts as not merged.
let canon_summary = if file_exists(`${canon_root}/summary.json`) { fb::load(`${canon_root}/summary.json`) } else { #{runs: 0} };
if canon_summary.runs > 0 {
    let s = canon_summary;
    copy_file(`${canon_root}/canon_forces.png`, `${figdir}/canon_forces.png`);
    if file_exists(`${canon_root}/canon_mean.png`) { copy_file(`${canon_root}/canon_mean.png`, `${figdir}/canon_mean.png`); }
    for w in [3.0, 7.0, 20.0] {
        let pic = `${canon_root}/W${w}/seed1/stress.png`;
        if file_exists(pic) { copy_file(pic, `${figdir}/canon_W${w}.png`); }
    }
    canon_text = "From `ballast sweep run scripts/canon2003/sweep.rhai --set seeds=" + `${s.seeds}${if quick { " --set quick=true" } else { "" }}` + "` and `ballast sweep merge scripts/canon2003/sweep.rhai`: " + `${s.runs} runs, ${fb::fmt(s.seconds, 3)} s of run time in all.${NL}${NL}`;
    canon_text += `| W_r (achieved, mean of ${s.seeds} seeds) | mean F / (sigma_c d^2) | max F / (sigma_c d^2) |${NL}|---|---|---|${NL}`;
    let i3 = 0; let i7 = 0;
    let lo = 1e30; let hi = -1e30; let mlo = 1e30; let mhi = -1e30;
    for i in 0..s.widths.len() {
        canon_text += `| ${fb::fmt(s.widths[i], 3)} | ${fb::fmt(s.mean[i], 3)} (${fb::fmt(s.mean_lo[i], 3)} - ${fb::fmt(s.mean_hi[i], 3)}) | ${fb::fmt(s.max[i], 3)} (${fb::fmt(s.max_lo[i], 3)} - ${fb::fmt(s.max_hi[i], 3)}) |${NL}`;
        if (s.widths[i] - 3.0).abs() < (s.widths[i3] - 3.0).abs() { i3 = i; }
        if (s.widths[i] - 7.0).abs() < (s.widths[i7] - 7.0).abs() { i7 = i; }
        if s.widths[i] > 6.5 {
            if s.mean[i] < lo { lo = s.mean[i]; } if s.mean[i] > hi { hi = s.mean[i]; }
            if s.max[i] < mlo { mlo = s.max[i]; } if s.max[i] > mhi { mhi = s.max[i]; }
        }
    }
    let r_mean = s.mean[i3] / s.mean[i7];
    let r_max = s.max[i3] / s.max[i7];
    let lev = (hi - lo) / lo;
    let mlev = (mhi - mlo) / mlo;
    canon_text += `${NL}Reading (computed by the driver): at W_r = ${fb::fmt(s.widths[i3], 3)} the mean normalized force is ${fb::fmt(r_mean, 3)} times the value at W_r = ${fb::fmt(s.widths[i7], 3)} and the maximum ${fb::fmt(r_max, 3)} times (Canon: larger at 3 than at 7 — ${ok(r_mean > 1.0)} for the mean, ${ok(r_max > 1.0)} for the max); from W_r = 7 to 20 the mean varies by ${fb::fmt(100.0 * lev, 3)} % and the max by ${fb::fmt(100.0 * mlev, 3)} % (level within 20 %: ${ok(lev <= 0.2)} for the mean, ${ok(mlev <= 0.2)} for the max).${NL}`;
}

let template = read_text(fb::locate("scripts/asgian1995/flowback.md.in"));
let text = template;
text.replace("{{TABLE}}", table);
text.replace("{{TRENDS}}", trends);
text.replace("{{VARIANTS}}", variants_table);
text.replace("{{FORCES}}", forces);
text.replace("{{RUNTIMES}}", runtimes);
text.replace("{{CANON}}", canon_text);
text.replace("{{FIGURES}}", figures);
text.replace("{{COMMAND}}", cmd);
text.replace("{{RUNS}}", `${runs}`);
text.replace("{{RUNTIME}}", fb::fmt(run_seconds, 3));
write_text(docs, text);
write_text(`${root}/summary.json`, summary.to_json());
print(`asgian1995: wrote ${docs} (${runs} runs, ${fb::fmt(run_seconds, 3)} s of run time in all)`);
for c in all_cases { if c in summary { let s = summary[c]; print(`  case ${c}: ${s.ours} (${s.stable}/${s.runs} stable), paper ${s.paper}`); } }
