// packing: Gaussian packs at a target porosity in a box or in a slot between two walls
// (PFC's generate + radius-expansion workflow, docs/physics.md section 7.1).
//
//   import "packing" as pk;
//   // A slot between two walls `bottom` (z = 0) and `top` (z = width), periodic along x and
//   // y: the fracture of Asgian et al. (1995).
//   let r = pk::slot(#{ length: 0.0146, depth: 0.0035, width: 0.0032,
//                       mean: 0.292e-3, cv: 0.1, porosity: 0.38, seed: 1 });
//   // A box of the model (the caller sets the domain and the walls around it):
//   let r = pk::gauss_box(#{ box: [0, l, 0, l, 0, l], mean: 0.292e-3, cv: 0.1, porosity: 0.38 });
//   print(r);   // #{balls, porosity, mean_radius, std_radius, factor, converged}
//
// Radii: a normal law of mean `mean` (m) and standard deviation cv * mean, redrawn when outside
// `cutoff` * mean (default [0.75, 1.25], as Canon et al. 2003). Method: the number of balls N
// follows from the target porosity; N balls are generated at radii scaled down to a loose
// solid fraction `loose` (default 0.25), then expanded (`expand`) until the porosity measured in
// the box is the target within `tolerance` (default 0.005). The contact law in force relaxes
// the expansion: set it first (a frictionless genesis, `ks 0 friction 0`, packs densest).
// Options: seed (model seed, first), group, cutoff, loose, tolerance, tries (default
// 1000 per ball); an error when fewer balls than the porosity needs could be placed.

private fn num(m, key, dflt) {
    if key in m { let v = m[key]; if type_of(v) == "i64" { v.to_float() } else { v } } else { dflt }
}

private fn need(m, key, what) {
    if !(key in m) { throw `${what}: option '${key}' is required`; }
    num(m, key, 0.0)
}

private fn mean_std(a) {
    let n = a.len();
    if n == 0 { return [0.0, 0.0]; }
    let s = 0.0;
    for x in a { s += x; }
    let m = s / n.to_float();
    let v = 0.0;
    for x in a { v += (x - m) * (x - m); }
    [m, if n > 1 { (v / (n - 1).to_float()).sqrt() } else { 0.0 }]
}

// Checks every option and works out the generation; nothing in the model changes, so a bad
// option fails before any command runs. Returns #{n, radius, cutoff, loose}.
private fn plan(opts, b, what) {
    let mean = need(opts, "mean", what);
    let cv = num(opts, "cv", 0.1);
    let p = need(opts, "porosity", what);
    let loose = num(opts, "loose", 0.25);
    if !(p > 0.0 && p < 1.0) { throw `${what}: porosity must be in (0, 1), got ${p}`; }
    if !(mean > 0.0) || !(cv >= 0.0) { throw `${what}: mean must be > 0 and cv >= 0, got ${mean} and ${cv}`; }
    if !(loose > 0.0) { throw `${what}: loose must be > 0, got ${loose}`; }
    if loose >= 1.0 - p { loose = 0.5 * (1.0 - p); }
    let cutoff = if "cutoff" in opts { opts.cutoff } else { [0.75, 1.25] };
    if type_of(b) != "array" || b.len() != 6 { throw `${what}: box must be [xl, xu, yl, yu, zl, zu]`; }
    for k in 0..3 {
        let len = b[2 * k + 1] - b[2 * k];
        if !(len > 0.0) { throw `${what}: the box is empty along axis ${k}`; }
    }
    // The largest final radius must fit across the box (on a periodic axis too: a ball wider
    // than the period overlaps its own image).
    let r_max = mean * cutoff[1];
    for k in 0..3 {
        if b[2 * k + 1] - b[2 * k] < 2.0 * r_max {
            throw `${what}: the box is ${b[2 * k + 1] - b[2 * k]} m wide along axis ${k}, smaller than a ball of radius ${r_max} m`;
        }
    }
    let vol = (b[1] - b[0]) * (b[3] - b[2]) * (b[5] - b[4]);
    let v1 = 4.0 / 3.0 * PI() * mean * mean * mean * (1.0 + 3.0 * cv * cv);
    let n = ((1.0 - p) * vol / v1).round().to_int();
    if n < 1 { throw `${what}: the box holds no ball of mean radius ${mean}`; }
    let s = (loose / (1.0 - p)) ** (1.0 / 3.0);
    let m0 = mean * s;
    #{ n: n, radius: [m0 * (1.0 - cv), m0 * (1.0 + cv)], cutoff: cutoff, loose: loose, porosity: p }
}

/// Gaussian pack in the box `box` of the model at porosity `porosity`.
fn gauss_box(opts) {
    let what = "packing::gauss_box";
    if !("box" in opts) { throw `${what}: option 'box' is required`; }
    let b = opts.box;
    let pl = plan(opts, b, what);
    let n = pl.n;
    let g = #{ number: n, radius: pl.radius, gauss: true, cutoff: pl.cutoff, box: b };
    if "seed" in opts { g.seed = opts.seed; }
    if "group" in opts { g.group = opts.group; }
    // Every ball must be placed, or the expansion would make up for the missing ones with
    // larger radii than asked: a loose fraction well below the random-sequential jamming limit
    // (0.38) with walls, and tries to spare (only the attempts used cost).
    g.tries = if "tries" in opts { opts.tries } else { 1000 * n + 20000 };
    let placed = generate(g).placed;
    if placed < n { throw `${what}: placed only ${placed} of ${n} balls; lower 'loose' (now ${pl.loose}) or raise 'tries'`; }
    let e = expand(#{ porosity: pl.porosity, box: b, tolerance: num(opts, "tolerance", 0.005) });
    let all = radii();
    let mine = all.extract(all.len() - placed);
    let ms = mean_std(mine);
    #{ balls: placed, porosity: porosity(#{ box: b }), mean_radius: ms[0], std_radius: ms[1],
       factor: e.factor, converged: e.converged }
}

/// A slot of `width` (z) between walls `bottom` and `top` (names: options bottom, top),
/// `length` (x) by `depth` (y), periodic along x and y, filled at porosity `porosity`.
fn slot(opts) {
    let what = "packing::slot";
    let l = need(opts, "length", what);
    let d = need(opts, "depth", what);
    let w = need(opts, "width", what);
    let mean = need(opts, "mean", what);
    if !(l > 0.0 && d > 0.0 && w > 0.0) { throw `${what}: length, depth and width must be > 0`; }
    let o = opts;
    o.box = [0.0, l, 0.0, d, 0.0, w];
    plan(o, o.box, what);
    let bottom = if "bottom" in opts { opts.bottom } else { "bottom" };
    let top = if "top" in opts { opts.top } else { "top" };
    let m = 2.0 * mean;
    command(`model domain extent 0 ${l} 0 ${d} ${-m} ${w + m} condition periodic periodic stop`);
    command(`wall create name ${bottom} position (0,0,0) normal (0,0,1)`);
    command(`wall create name ${top} position (0,0,${w}) normal (0,0,-1)`);
    gauss_box(o)
}
