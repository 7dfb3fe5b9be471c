// Canon et al. (2003): one relative width W_r = w_f / d_p of the sweep (scripts/canon2003/sweep.rhai).
// A slot periodic along the fracture (x) and across it (y), walls at z = 0 and z = w_f, packed and
// consolidated at 2000 psi; 20/40 proppant (mean diameter 0.025 in = 0.635 mm), diameters
// 0.75-1.25 of the mean (a normal law of standard deviation 0.6 x mean, cut off there, as
// Canon et al. describe it). Result: contact forces normalized by closure x d_mean^2.
//
//   ballast run --allow-files scripts/canon2003/width.rhai --threads 1 --set w_ratio=7 [--set seed=2] [--set out=DIR]
import "units" as u;
import "flowback" as fb;

let p = fb::defaults();
p.dp = u::inch(0.025);
p.closure = u::psi(2000.0);
p.radius_std = 0.6;
p.cutoff = [0.75, 1.25];
p.l_ratio = 20.0;
p.y_ratio = 6.0;
p.ef_ratio = 0.6;

let opts = #{ w_ratio: 7.0, seed: 1 };
if is_def_var("w_ratio") { opts.w_ratio = w_ratio; }
if is_def_var("seed") { opts.seed = seed; }
opts.label = `W${opts.w_ratio}`;
let quick = is_def_var("quick") && quick;
opts.out = fb::out_dir("canon2003", `W${opts.w_ratio}/seed${opts.seed}`, quick);
if is_def_var("out") { opts.out = out; }
if quick { opts = fb::parse_opts("l_ratio=8.0,y_ratio=4.0,pictures=false", opts); }
if is_def_var("params") { opts = fb::parse_opts(params, opts); }
let r = fb::canon(fb::apply(p, opts));
