// Asgian, Cundall & Brady (1995), Table 3.1, case 1 (docs/physics.md section 9.1).
//   w_f / d_p = 7.5, d_p = 0.023 in, E_f / E_p = 0.6, closure 940 psi, gradient none;
//   paper: 2647 grains (917-948 of them in the fracture), UNSTABLE.
// The slot, the stages and the verdict criterion: stdlib/flowback.rhai (`help stdlib`).
//
//   ballast run --allow-files scripts/asgian1995/case_1.rhai --threads 1 [--set seed=2] [--set out=DIR]
//                                                [--set quick=true] [--set max_windows=N]
//                                                [--set params="name=value,..."]
// Results: OUT/results.json, OUT/history.csv, OUT/*.png (OUT = out/asgian1995/1/seedN at the
// repository root; with quick=true under the system's temporary folder).
import "units" as u;
import "flowback" as fb;

let p = fb::defaults();
p.label = "1";
p.dp = u::inch(0.023);
p.w_ratio = 7.5;
p.ef_ratio = 0.6;
p.closure = u::psi(940.0);
p.gradient = 0.0;                        // closure alone
p.paper = #{ grains: 2647, verdict: "unstable" };

// Options from the command line (--set NAME=VALUE).
let quick = is_def_var("quick") && quick;   // the reduced slot (CI; see flowback::apply)
let opts = #{ seed: 1, quick: quick };
if is_def_var("seed") { opts.seed = seed; }
opts.out = fb::out_dir("asgian1995", `1/seed${opts.seed}`, quick);
if is_def_var("out") { opts.out = out; }
if is_def_var("max_windows") { opts.max_windows = max_windows; }
if is_def_var("pictures") { opts.pictures = pictures; }
if is_def_var("params") { opts = fb::parse_opts(params, opts); }   // any parameter: --set params="damp_flow=0.3,window=10000"

let r = fb::run(fb::apply(p, opts));
print(`case 1, seed ${r.seed}: ${r.verdict} (paper: unstable); ${r.produced} grains produced, closure ${fb::fmt(r.closure_dp, 3)} d_p, ${fb::fmt(r.seconds, 3)} s`);
