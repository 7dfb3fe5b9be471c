// flowback: the fracture-slot test of Asgian, Cundall & Brady (1995) as one subroutine
// (docs/physics.md section 9; docs/flowback.md has the study it drives).
//
//   import "units" as u;
//   import "flowback" as fb;
//   let p = fb::defaults();                 // every parameter, SI units (list below)
//   p.w_ratio = 5.5;                        // fracture width w_f / d_p
//   p.closure = u::psi(940.0);              // Pa
//   p.gradient = u::psi_per_ft(75.0);       // Pa/m (0: closure alone)
//   p.out = "out/3c";                       // results, CSV and pictures go here
//   let r = fb::run(p);                     // the whole test; r.verdict is "stable"/"unstable"
//
// The slot (x along the fracture, y across it in the fracture plane, z across the width):
//   two fracture walls z = 0 (`bottom`, fixed) and z = w_f (`top`, servo-controlled to the
//   closure stress), rectangles over 0 <= x <= L = l_ratio d_p; periodic in y over
//   y_ratio d_p; the wellbore face x = 0 is open after packing: the domain ends at
//   x = -face_gap d_p with a `destroy` condition, so a grain whose centre passes it is deleted
//   and counted as produced (`produced_faces()["x-low"]`); the tip x = L is a wall.
// Grains: Gaussian radii, mean d_p/2, standard deviation radius_std x mean, redrawn outside
//   cutoff x mean (Canon et al. 2003: 0.75-1.25); E_p, nu, phi (friction tan phi), no cohesion,
//   simplified Hertz-Mindlin; walls E_f = ef_ratio E_p, same nu and phi.
// Stages (each a function below, `run` does them in order):
//   1. setup:  domain, contact law, the four walls (face closed);
//   2. pack:   N grains (from `number`, or from the slot volume and `porosity`) generated in a
//              loose box (solid fraction 1 - gen_porosity) and compacted by the top wall's
//              servo with friction `pack_friction` and local damping `damp_pack`; then the
//              friction is set to tan phi and the pack is consolidated at the closure stress
//              (servo within 1 %, unbalanced ratio 1e-4);
//   3. open:   the face wall is deleted, damping set to `damp_flow`, the servo speed cap to
//              `vmax_flow`, and with `gradient` > 0 the drag -grad p / (1 - n) V_i toward the
//              face (`fluid gradient`, porosity `drag_porosity`: a number or "local"; or with
//              fluid_mode "grid" the coarse-grid fluid of eq. 3.32, pressure gradient x L across
//              the slot, which adds the beta (v - u) resistance to grain motion);
//   4. flow:   cycles in windows of `window` steps, sampling every `sample` steps, until the
//              verdict is decided (below) or `max_windows` windows;
//   5. report: results map, CSV, pictures, results.json.
//
// VERDICT (checked at the end of each window once `min_windows` windows have run; closure is
// the top wall's displacement since the face opened, in d_p; KE is the kinetic energy of the
// grains still in the slot, x > 0, averaged over the window's samples):
//   unstable ("collapse")   when the closure exceeds `collapse_dp` (default 0.5 d_p);
//   unstable ("closing")    when the closure of each of the last 3 windows is above
//                           `rate_dp` x `steady_factor` (0.002 x 5 = 0.01 d_p per window) and
//                           none is below 0.8 x the one two windows before (not decaying);
//   stable                  when the last window produced no grain (`quiet_grains` = 0), the
//                           wall closed less than `rate_dp` (0.002 d_p) in it, and KE fell
//                           below `ke_ratio` (0.05) x its largest window value;
//   after `max_windows` without a decision: unstable ("still producing" or "still closing")
//   if the last window produced grains or closed more than `rate_dp`, else stable
//   ("settled").
// The numbers are parameters (defaults above); r.windows holds per-window production,
// closure and KE so a user can judge the call, and r.series the sampled curves.
//
// GRAIN FACES (faces = "grains"): each fracture face is one hexagonal layer of fixed-size grains
//   of diameter face_d (default d_p), centres on the nominal face (z = 0 and z = w_f), modulus
//   E_f = ef_ratio E_p, friction tan phi: rows along y at spacing face_d (so the periodic depth
//   y_ratio d_p must be a whole number of face_d), rows face_d sqrt(3)/2 apart along x, every
//   other row shifted face_d/2, from x = face_d/2 to L - face_d/2 (clear of the face and tip
//   walls). The bottom layer is fixed (`ball fix velocity spin`); the top layer is a rigid group
//   (`ball servo name top`) servo-controlled to the closure stress over the slot area L x depth.
//   w_f is measured between the layers' centre planes; the grain count is sized on the clear
//   width w_f - face_d. `use_grain_faces(p)` sets the model the paper's counts point to
//   (docs/flowback.md): grain faces and a depth of 8 d_p.
//
// Run-length tricks (all options, effects in docs/flowback.md):
//   density_scale  multiplies the grain density: the critical timestep grows as sqrt(s), and so
//                  does every time scale of the motion (all forces are contact forces or the drag,
//                  both independent of mass), so the number of steps to a verdict does not change;
//                  only the time axis stretches. The drag acceleration falls as 1/s.
//   safety         the timestep safety factor (default 0.8; lower is more conservative).
//   window, min_windows, max_windows: run length.

import "measure" as ms;

/// Every parameter with its default, SI units (m, Pa, Pa/m, kg/m^3, s).
fn defaults() {
    let psi = 6894.757293168361;
    let inch = 0.0254;
    #{
        label: "custom",
        seed: 1,
        // geometry (ratios to d_p)
        dp: 0.023 * inch,            // mean grain diameter, m
        w_ratio: 5.5,                // fracture width w_f / d_p
        l_ratio: 50.0,               // length L / d_p
        y_ratio: 6.0,                // periodic depth / d_p
        face_gap: 2.0,               // destroy boundary this many d_p beyond the face
        // grains
        number: (),                  // grains; () = from the slot volume and `porosity`
        porosity: (),                // pack porosity used to size N; () = 0.377 + 0.185 / w_ratio
        radius_std: 0.25,            // standard deviation of the radius / mean radius
        cutoff: [0.75, 1.25],        // radius cut-off / mean radius
        e_p: 3.5e6 * psi,            // Young's modulus of the grains, Pa
        nu: 0.2,                     // Poisson's ratio
        phi: 35.0,                   // friction angle, degrees (friction = tan phi)
        rolling_friction: 0.0,       // rolling friction mu_r of grains and faces (docs/contact.md); 0: the paper's spheres
        density: 2650.0,             // grain density, kg/m^3
        ef_ratio: 0.6,               // E_f / E_p of the fracture walls
        faces: "planes",             // fracture faces: "planes" (two rigid smooth walls) or "grains"
                                     // (a hexagonal layer of grains each; see GRAIN FACES below)
        face_d: (),                  // diameter of the face grains, m; () = d_p
        consolidate_open: false,     // true: the wellbore face is opened before the consolidation at
                                     // the closure stress, so the arch forms under it (the paper's
                                     // Fig. 3.4 shows it at t = 0); false: opened after it (the
                                     // study's tables are measured so)
        segments: 1,                 // the top wall as this many plates along x, each servo-
                                     // controlled on its own (1 = one rigid wall, as in the paper)
        // loads
        closure: 940.0 * psi,        // closure stress, Pa
        gradient: 0.0,               // pressure gradient toward the face, Pa/m (0 = none)
        drag_porosity: 0.5,          // porosity n in the drag law (Asgian et al.), or "local"
        fluid_mode: "gradient",      // "gradient": eq. 3.26 (the paper's); "grid": the coarse-grid
                                     // fluid (eq. 3.32, drag with the beta (v - u) resistance),
                                     // pressure gradient x L across the slot, cells ~2.5 d_p
        viscosity: 1.0e-3,           // fluid viscosity for "grid", Pa s
        // packing
        gen_porosity: 0.72,          // porosity of the loose box the grains are generated in
        pack_friction: 0.1,          // friction while compacting (dense packs)
        damp_pack: 0.7,              // local damping while packing and consolidating (PFC)
        vmax_pack: 1.0,              // servo speed cap while compacting, m/s
        gain: 0.5,                   // servo gain alpha
        pack_cycles: 200000,         // most steps of each packing solve
        // flow
        damp_flow: 0.7,              // local damping once the face is open (PFC's default; 0.3 lets
                                     // the elastic energy released at the opening drive a dynamic
                                     // extrusion: closure ~5x faster, docs/flowback.md)
        vmax_flow: 1.0,              // servo speed cap once the face is open, m/s
        window: 20000,               // steps per verdict window
        sample: 1000,                // steps between samples
        min_windows: 5,              // windows before any verdict
        max_windows: 10,             // most windows
        // verdict thresholds (see VERDICT above)
        collapse_dp: 0.5,
        rate_dp: 0.002,
        steady_factor: 5.0,
        ke_ratio: 0.05,
        quiet_grains: 0,
        // tricks
        density_scale: 1.0,
        safety: 0.8,
        fix_spin: false,             // true: no grain rotation once the face is open (a stand-in
                                     // for the rolling resistance of angular grains; not the paper's model)
        threads: (),                 // () = leave as set (--threads)
        // outputs
        out: "out/flowback",
        pictures: true,
        quiet: false,
        paper: #{},                  // the paper's numbers for this case, copied into the results
    }
}

private fn f(x) { if type_of(x) == "i64" { x.to_float() } else { x } }

private fn get(p, k) {
    if !(k in p) { throw `flowback: parameter '${k}' is missing (start from flowback::defaults())`; }
    p[k]
}

private fn say(p, s) { if !get(p, "quiet") { print(`flowback[${get(p, "label")}]: ${s}`); } }

/// x rounded to n significant digits (a number).
fn sig(x, n) {
    let x = f(x);
    if type_of(x) != "f64" || x == 0.0 { return x; }
    let e = x.abs().log().floor().to_int() - n + 1;
    let s = 10.0 ** e.to_float();
    (x / s).round() * s
}

/// x as text with n significant digits, without float noise (1.23e-6 style outside 1e-3..1e6).
fn fmt(x, n) {
    let x = f(x);
    if type_of(x) != "f64" { return `${x}`; }
    if x == 0.0 { return "0"; }
    if x.is_nan() || x.is_infinite() { return `${x}`; }
    let neg = x < 0.0;
    let a = x.abs();
    let e = a.log().floor().to_int();
    let d = n - 1 - e;
    let m = (a * 10.0 ** d.to_float()).round().to_int();
    if m >= 10 ** n { m = m / 10; d -= 1; e += 1; }
    let s = `${m}`;
    let t = "";
    if e < -3 || e > 5 {
        t = s.sub_string(0, 1);
        if s.len() > 1 { t += "." + s.sub_string(1, s.len() - 1); }
        t += `e${e}`;
    } else if d > 0 {
        while s.len() <= d { s = "0" + s; }
        t = s.sub_string(0, s.len() - d) + "." + s.sub_string(s.len() - d, d);
    } else {
        t = s;
        for i in 0..(-d) { t += "0"; }
    }
    if neg { "-" + t } else { t }
}

/// Mean of (r / r_mean)^3 for the truncated normal law (radius_std s, cut-off [a, b]):
/// Simpson's rule on the density, so no erf is needed.
fn mean_cube(s, lo, hi) {
    let za = (lo - 1.0) / s;
    let zb = (hi - 1.0) / s;
    let n = 400;
    let h = (zb - za) / n.to_float();
    let num = 0.0;
    let den = 0.0;
    for i in 0..=n {
        let z = za + i.to_float() * h;
        let w = if i == 0 || i == n { 1.0 } else if i % 2 == 1 { 4.0 } else { 2.0 };
        let phi = (-0.5 * z * z).exp();
        let r = 1.0 + s * z;
        num += w * phi * r * r * r;
        den += w * phi;
    }
    num / den
}

/// Derived geometry and materials from the parameters.
fn geometry(p) {
    let dp = f(get(p, "dp"));
    let w = f(get(p, "w_ratio"));
    let len = f(get(p, "l_ratio")) * dp;
    let depth = f(get(p, "y_ratio")) * dp;
    let wf = w * dp;
    let c = get(p, "cutoff");
    let s = f(get(p, "radius_std"));
    let vmean = PI() / 6.0 * dp * dp * dp * mean_cube(s, f(c[0]), f(c[1]));
    let fd = face_diameter(p);
    // Grain faces intrude half a face grain each: the grains fill the clear width w_f - face_d.
    let clear = if grain_faces(p) { w - fd / dp } else { w };
    let por = if get(p, "porosity") == () { 0.377 + 0.185 / clear } else { f(p.porosity) };
    let n = if get(p, "number") == () { ((1.0 - por) * len * depth * clear * dp / vmean).round().to_int() } else { p.number };
    let h0 = n.to_float() * vmean / ((1.0 - f(get(p, "gen_porosity"))) * len * depth);
    if h0 < 1.2 * wf { h0 = 1.2 * wf; }
    let nu = f(get(p, "nu"));
    let g_p = f(get(p, "e_p")) / (2.0 * (1.0 + nu));
    #{
        dp: dp, len: len, depth: depth, wf: wf, number: n, vmean: vmean, porosity: por, h0: h0,
        g_p: g_p, g_f: f(get(p, "ef_ratio")) * g_p, nu: nu,
        mu: (f(get(p, "phi")) * PI() / 180.0).tan(),
        area: len * depth, xd: f(get(p, "face_gap")) * dp,
        rlo: 0.5 * dp * (1.0 - s), rhi: 0.5 * dp * (1.0 + s), face_d: fd,
    }
}

/// The names of the top wall's plates: "top", or "top1".."topN" with `segments` = N > 1.
fn tops(p) {
    let n = get(p, "segments");
    if n <= 1 { return ["top"]; }
    let a = [];
    for k in 0..n { a.push(`top${k + 1}`); }
    a
}

/// Mean height of the top wall's plates, m.
fn top_z(p) {
    if grain_faces(p) { return rigid_group("top").position.z; }
    let t = tops(p);
    let z = 0.0;
    for w in t { z += wall(w).pos.z; }
    z / t.len().to_float()
}

/// Mean servo stress on the top wall's plates, Pa.
fn top_stress(p) {
    if grain_faces(p) { return rigid_group("top").stress; }
    let t = tops(p);
    let s = 0.0;
    for w in t { s += wall(w).stress; }
    s / t.len().to_float()
}

/// Servo every plate of the top wall to the closure stress over its own area.
fn servo_tops(p, g, vmax) {
    if grain_faces(p) { return servo_face(p, g, vmax); }
    let t = tops(p);
    for w in t {
        command(`wall servo name ${w} stress ${f(get(p, "closure"))} gain ${f(get(p, "gain"))} velocity-max ${vmax} area ${g.area / t.len().to_float()}`);
    }
}

/// Stage 1: a new model with the domain, the contact law and the four walls (face closed).
fn setup(p, g) {
    command("model new");
    command(`model seed ${get(p, "seed")}`);
    if get(p, "threads") != () { command(`model threads ${p.threads}`); }
    command(`model timestep auto safety ${f(get(p, "safety"))}`);
    let ztop = g.h0 + 2.0 * g.dp;
    let periodic = "periodic_x" in p && p.periodic_x;
    if periodic {
        command(`model domain extent 0 ${g.len} 0 ${g.depth} ${-g.dp} ${ztop} condition periodic periodic stop`);
    } else {
        command(`model domain extent ${-g.xd} ${g.len + g.dp} 0 ${g.depth} ${-g.dp} ${ztop} condition destroy periodic stop`);
    }
    command(`contact model hertz shear ${g.g_p} poisson ${g.nu} friction ${f(get(p, "pack_friction"))} rolling-friction ${f(get(p, "rolling_friction"))}`);
    let ext = `extent 0 ${g.len} 0 ${g.depth} ${-g.dp} ${ztop}`;
    let wallmat = `shear ${g.g_f} poisson ${g.nu} friction ${g.mu}`;
    if grain_faces(p) {
        build_faces(p, g);
    } else {
        command(`wall create plane name bottom position (${0.5 * g.len},${0.5 * g.depth},0) normal (0,0,1) ${ext} ${wallmat}`);
        let t = tops(p);
        let seg = g.len / t.len().to_float();
        for k in 0..t.len() {
            let x0 = k.to_float() * seg;
            command(`wall create plane name ${t[k]} position (${x0 + 0.5 * seg},${0.5 * g.depth},${g.h0}) normal (0,0,-1) extent ${x0} ${x0 + seg} 0 ${g.depth} ${-g.dp} ${ztop} ${wallmat}`);
        }
    }
    if periodic { return; }
    let grainmat = `shear ${g.g_p} poisson ${g.nu} friction ${g.mu}`;
    command(`wall create plane name face position (0,0,0) normal (1,0,0) ${grainmat}`);
    command(`wall create plane name tip position (${g.len},0,0) normal (-1,0,0) ${grainmat}`);
}

/// Stage 2: generate, compact and consolidate the pack. Returns the packing report.
fn pack(p, g) {
    let t0 = timestamp();
    let tries = 4000 * g.number;
    command(`ball generate number ${g.number} radius ${g.rlo} ${g.rhi} gauss cutoff ${p.cutoff[0]} ${p.cutoff[1]} box 0 ${g.len} 0 ${g.depth} 0 ${g.h0} tries ${tries}`);
    let placed = ball_count() - face_count(p, g);
    if placed < g.number { say(p, `warning: placed ${placed} of ${g.number} grains`); }
    command(`ball attribute density ${f(get(p, "density")) * f(get(p, "density_scale"))} damp ${f(get(p, "damp_pack"))}`);
    let sigma = f(get(p, "closure"));
    servo_tops(p, g, f(get(p, "vmax_pack")));
    let r1 = solve(#{ servo: 0.02, ratio: 1e-3, cycles: get(p, "pack_cycles") });
    command(`contact property friction ${g.mu}`);
    if get(p, "consolidate_open") && !("periodic_x" in p && p.periodic_x) {
        command("wall delete name face");
    }
    let r2 = solve(#{ servo: 0.01, ratio: 1e-4, cycles: get(p, "pack_cycles") });
    let z0 = top_z(p);
    let por = porosity(#{ box: [0.0, g.len, 0.0, g.depth, 0.0, z0] });
    let cb = contact_force_stats(#{ balls_only: true });
    let ca = contact_force_stats();
    let rep = #{
        grains: placed, steps: r1.steps + r2.steps, converged: r2.converged,
        width: z0, w_ratio: z0 / g.dp, porosity: por,
        mean_force: cb.mean, max_force: ca.max, mean_force_all: ca.mean, contacts: ca.count,
        stress: top_stress(p), seconds: t0.elapsed, dt: timestep(),
        in_slot: ball_count() - face_count(p, g), face_grains: face_count(p, g),
    };
    say(p, `packed ${placed} grains in ${rep.steps} steps (${fmt(rep.seconds, 3)} s): w_f = ${fmt(rep.w_ratio, 4)} d_p, porosity ${fmt(por, 4)}, mean grain contact force ${fmt(cb.mean, 4)} N`);
    rep
}

/// Stage 3: open the wellbore face and (with a gradient) switch the drag on.
fn open_face(p, g, z0) {
    if !get(p, "consolidate_open") { command("wall delete name face"); }
    command(`ball attribute damp ${f(get(p, "damp_flow"))}`);
    if get(p, "fix_spin") { command("ball attribute spin (0,0,0)"); command("ball fix spin"); }
    servo_tops(p, g, f(get(p, "vmax_flow")));
    let grad = f(get(p, "gradient"));
    if grad > 0.0 {
        let n = get(p, "drag_porosity");
        if get(p, "fluid_mode") == "grid" {
            let c = 2.5 * g.dp;
            let nx = (g.len / c).floor().to_int();
            let ny = (g.depth / c).floor().to_int();
            let nz = (z0 / c).floor().to_int();
            if ny < 1 { ny = 1; }
            if nz < 1 { nz = 1; }
            command(`fluid grid cells ${nx} ${ny} ${nz} viscosity ${f(get(p, "viscosity"))} density 1000 inlet x-high ${grad * g.len} outlet x-low 0 interval 10 box 0 ${g.len} 0 ${g.depth} 0 ${z0}`);
        } else if type_of(n) == "string" {
            command(`fluid gradient (${grad},0,0) porosity local box 0 ${g.len} 0 ${g.depth} 0 ${z0}`);
        } else {
            command(`fluid gradient (${grad},0,0) porosity ${f(n)}`);
        }
    }
}

/// Kinetic energy (J) of the grains whose centre is inside the slot (x > 0).
fn pack_ke() {
    let x = positions();
    let v = velocities();
    let m = masses();
    let e = 0.0;
    for i in 0..x.len() {
        if x[i].x > 0.0 { let u = v[i]; e += 0.5 * m[i] * dot(u, u); }
    }
    e
}

/// The verdict after the windows `win` so far (see VERDICT in the module docs):
/// #{verdict: "stable" | "unstable" | "", reason}. "" = not decided yet.
fn judge(p, win, last) {
    let k = win.len();
    if k == 0 { return #{ verdict: "", reason: "" }; }
    let w = win[k - 1];
    let rate = f(get(p, "rate_dp"));
    if w.closure_total > f(get(p, "collapse_dp")) {
        return #{ verdict: "unstable", reason: `collapse: the wall closed ${fmt(w.closure_total, 3)} d_p (> ${p.collapse_dp})` };
    }
    if k < get(p, "min_windows") && !last { return #{ verdict: "", reason: "" }; }
    if k >= 3 {
        let a = win[k - 3].closure;
        let b = win[k - 2].closure;
        let c = w.closure;
        let floor = rate * f(get(p, "steady_factor"));
        if a > floor && b > floor && c > floor && c >= 0.8 * a {
            return #{ verdict: "unstable", reason: `closing: ${fmt(a, 2)}, ${fmt(b, 2)}, ${fmt(c, 2)} d_p in the last 3 windows, not decaying` };
        }
    }
    let ke_peak = 0.0;
    for x in win { if x.ke > ke_peak { ke_peak = x.ke; } }
    let quiet = w.produced <= get(p, "quiet_grains");
    let still = w.closure < rate;
    let calm = w.ke <= f(get(p, "ke_ratio")) * ke_peak;
    if quiet && still && calm {
        return #{ verdict: "stable", reason: `settled: no grain produced, closure ${fmt(w.closure, 2)} d_p (< ${rate}), KE ${fmt(w.ke / ke_peak, 2)} of its peak in the last window` };
    }
    if last {
        if !quiet { return #{ verdict: "unstable", reason: `still producing: ${w.produced} grains in the last window` }; }
        if !still { return #{ verdict: "unstable", reason: `still closing: ${fmt(w.closure, 2)} d_p in the last window` }; }
        return #{ verdict: "stable", reason: `settled: no grain produced, closure ${fmt(w.closure, 2)} d_p in the last window (KE ${fmt(w.ke / ke_peak, 2)} of its peak)` };
    }
    #{ verdict: "", reason: "" }
}

/// Stage 4: cycle in windows until the verdict is decided. Returns #{verdict, reason,
/// windows, series, steps, seconds}.
fn flow(p, g, z0) {
    let t0 = timestamp();
    let s0 = step();
    let time0 = time();
    let every = get(p, "sample");
    let per = get(p, "window") / every;
    if per < 1 { per = 1; }
    let series = #{ time: [0.0], produced: [0], closure: [0.0], ke: [pack_ke()], grains: [ball_count() - face_count(p, g)] };
    let windows = [];
    let base = produced_faces()["x-low"];
    let verdict = #{ verdict: "", reason: "" };
    let maxw = get(p, "max_windows");
    let prev_prod = 0;
    let prev_close = 0.0;
    while windows.len() < maxw {
        let kes = 0.0;
        for i in 0..per {
            cycle(every);
            let e = pack_ke();
            kes += e;
            series.time.push(time() - time0);
            series.produced.push(produced_faces()["x-low"] - base);
            series.closure.push((z0 - top_z(p)) / g.dp);
            series.ke.push(e);
            series.grains.push(ball_count() - face_count(p, g));
        }
        let pr = series.produced[series.produced.len() - 1];
        let cl = series.closure[series.closure.len() - 1];
        windows.push(#{ index: windows.len(), end_time: time() - time0, produced: pr - prev_prod,
                        produced_total: pr, closure: cl - prev_close, closure_total: cl,
                        ke: kes / per.to_float() });
        prev_prod = pr;
        prev_close = cl;
        let w = windows[windows.len() - 1];
        say(p, `window ${w.index + 1}: t = ${fmt(w.end_time * 1e3, 4)} ms, produced ${w.produced} (total ${pr}), closure ${fmt(w.closure, 3)} d_p (total ${fmt(cl, 3)}), KE ${fmt(w.ke, 3)} J`);
        verdict = judge(p, windows, windows.len() >= maxw);
        if verdict.verdict != "" { break; }
    }
    say(p, `verdict: ${verdict.verdict} (${verdict.reason})`);
    #{ verdict: verdict.verdict, reason: verdict.reason, windows: windows, series: series,
       steps: step() - s0, seconds: t0.elapsed }
}

/// Drag on a grain of the mean diameter (Asgian et al. eq. 3.26), N.
fn drag_force(p, g) {
    let grad = f(get(p, "gradient"));
    let n = get(p, "drag_porosity");
    let n = if type_of(n) == "string" { 0.5 } else { f(n) };
    grad / (1.0 - n) * PI() / 6.0 * g.dp * g.dp * g.dp
}

/// Writes the sampled curves as CSV (time in ms).
fn write_csv(file, s, g) {
    let t = "time_ms,produced,closure_dp,pack_ke_J,grains\n";
    for i in 0..s.time.len() {
        t += `${s.time[i] * 1e3},${s.produced[i]},${s.closure[i]},${s.ke[i]},${s.grains[i]}` + "\n";
    }
    write_text(file, t);
}

/// Stage 5: pictures (stress with force chains, velocities), a 3D page (view.html), CSV,
/// results.json.
fn report(p, g, pk, fl, seconds) {
    let out = get(p, "out");
    let mid = 0.5 * g.depth;
    let slice = `slice ${mid - g.dp} ${mid + g.dp}`;
    let end = contact_force_stats(#{ balls_only: true });
    let ends = contact_force_stats();
    let drag = drag_force(p, g);
    let files = #{ csv: `${out}/history.csv`, json: `${out}/results.json` };
    write_csv(files.csv, fl.series, g);
    if get(p, "pictures") {
        files.stress = `${out}/stress.png`;
        files.velocity = `${out}/velocity.png`;
        files.curves = `${out}/production.png`;
        files.view = `${out}/view.html`;
        // The final state in 3D for a browser (rotate, slice, click a grain), beside the pictures.
        export_html(files.view, #{ color_by: "stress", forces: true, walls: true });
        command(`plot balls color-by stress forces view xz ${slice} title "case ${p.label}: mean stress and contact forces after flowback" file ${files.stress}`);
        command(`plot balls color-by velocity velocity view xz ${slice} title "case ${p.label}: grain velocities after flowback" file ${files.velocity}`);
        let tms = [];
        for t in fl.series.time { tms.push(t * 1e3); }
        plot_xy(files.curves, #{ title: `case ${p.label}: grains produced and wall closure x 1000 since the face opened (${fl.verdict})`,
            xlabel: "time since opening", xunit: "ms", ylabel: "grains, closure", yunit: "-",
            series: [#{ name: "grains produced", x: tms, y: fl.series.produced },
                     #{ name: "closure x 1000 [d_p]", x: tms, y: fl.series.closure.map(|c| c * 1000.0) }] });
    }
    let r = #{
        label: get(p, "label"), seed: get(p, "seed"), verdict: fl.verdict, reason: fl.reason,
        grains: pk.grains, w_ratio: pk.w_ratio, porosity: pk.porosity,
        closure_psi: get(p, "closure") / 6894.757293168361,
        gradient_psi_ft: get(p, "gradient") * 0.3048 / 6894.757293168361,
        ef_ratio: get(p, "ef_ratio"), dp: g.dp, faces: faces_kind(p), face_grains: pk.face_grains,
        in_slot_at_open: pk.in_slot,
        produced: fl.windows[fl.windows.len() - 1].produced_total,
        closure_dp: fl.windows[fl.windows.len() - 1].closure_total,
        mean_force_packed: pk.mean_force, max_force_packed: pk.max_force,
        mean_force: end.mean, max_force: ends.max, drag_force: drag,
        drag_ratio: if end.mean > 0.0 { drag / end.mean } else { 0.0 },
        mean_force_over_drag: if drag > 0.0 { end.mean / drag } else { () },
        windows: fl.windows, series: fl.series,
        steps_pack: pk.steps, steps_flow: fl.steps, seconds_pack: pk.seconds,
        seconds_flow: fl.seconds, seconds: seconds, dt: pk.dt,
        params: p, files: files,
    };
    write_text(files.json, r.to_json());
    r
}

// ---- grain faces (faces = "grains"; GRAIN FACES in the module docs) ----------------------

/// "planes" or "grains" (a parameter map from an older defaults() has no `faces`: planes).
fn faces_kind(p) {
    if !("faces" in p) { return "planes"; }
    let k = p.faces;
    if k != "planes" && k != "grains" { throw `flowback: faces must be "planes" or "grains", got '${k}'`; }
    k
}

/// True when the fracture faces are layers of grains.
fn grain_faces(p) { faces_kind(p) == "grains" }

/// Diameter of the face grains, m (default d_p).
fn face_diameter(p) {
    if "face_d" in p && p.face_d != () { f(p.face_d) } else { f(get(p, "dp")) }
}

/// The parameters with the model the paper's counts point to (docs/flowback.md): fracture
/// faces made of grains, and a periodic depth of 8 d_p (the footnote's 917-948 face grains =
/// 2 L D / (0.866 d_p^2) give L D = 400 d_p^2, D = 8 d_p for L = 50 d_p).
fn use_grain_faces(p) {
    p.faces = "grains";
    p.y_ratio = 8.0;
    p
}

/// Row positions of one hexagonal face layer: #{ys: per row's y offsets, xs: row x, n}.
fn face_rows(g) {
    let fd = g.face_d;
    let per = g.depth / fd;
    let ny = per.round().to_int();
    if ny < 1 || (per - ny.to_float()).abs() > 1e-6 {
        throw `flowback: with grain faces the depth (y_ratio d_p = ${g.depth} m) must be a whole number of face_d (${fd} m), got ${fmt(per, 6)}`;
    }
    let dx = 0.5 * fd * 3.0.sqrt();
    let xs = [];
    let x = 0.5 * fd;
    while x <= g.len - 0.5 * fd + 1e-9 * fd { xs.push(x); x += dx; }
    #{ xs: xs, ny: ny, n: xs.len() * ny }
}

/// Number of face grains (both layers; 0 with planes).
fn face_count(p, g) {
    if grain_faces(p) { 2 * face_rows(g).n } else { 0 }
}

/// One hexagonal layer of face grains at height z in ball group `grp`.
fn face_layer(g, rows, z, grp) {
    let fd = g.face_d;
    for k in 0..rows.xs.len() {
        let shift = if k % 2 == 1 { 0.5 * fd } else { 0.0 };
        for j in 0..rows.ny {
            let y = (j.to_float() + 0.5) * fd + shift;
            if y >= g.depth { y -= g.depth; }
            command(`ball create position (${rows.xs[k]},${y},${z}) radius ${0.5 * fd} group ${grp}`);
        }
    }
}

/// Stage 1 with grain faces: the bottom layer at z = 0, fixed; the top layer above the loose
/// box (z = h0 + face_d/2), moved later by the servo; both with E_f and tan phi.
fn build_faces(p, g) {
    let rows = face_rows(g);
    face_layer(g, rows, 0.0, "face_bottom");
    face_layer(g, rows, g.h0 + 0.5 * g.face_d, "face_top");
    for grp in ["face_bottom", "face_top"] {
        command(`contact model hertz shear ${g.g_f} poisson ${g.nu} friction ${g.mu} range group ${grp}`);
    }
    command("ball fix velocity spin range group face_bottom");
}

/// The top layer's servo: the closure stress over the slot area L x depth, downward.
fn servo_face(p, g, vmax) {
    let sigma = f(get(p, "closure"));
    let common = `ball servo name top stress ${sigma} gain ${f(get(p, "gain"))} velocity-max ${vmax}`;
    if (try_rigid("top")) {
        command(common);
    } else {
        command(`${common} direction (0,0,-1) area ${g.area} range group face_top`);
    }
}

/// True when the rigid group `name` exists.
private fn try_rigid(name) {
    let ok = true;
    try { rigid_group(name); } catch { ok = false; }
    ok
}

/// The repository root as a prefix ("", "../" or "../../") when the working directory is the
/// root or a folder below it (scripts run from their own folder, as the CLI test does), so the
/// shipped scripts find each other and write out/ and docs/ at the root; "" elsewhere.
fn repo_root() {
    for pre in ["", "../", "../../"] {
        if file_exists(pre + "scripts/asgian1995/run_all.rhai") { return pre; }
    }
    ""
}

/// A shipped file (path from the repository root) as seen from the working directory.
fn locate(rel) {
    let path = repo_root() + rel;
    if !file_exists(path) { throw `flowback: cannot find '${rel}' (run from the repository or a folder below it)`; }
    path
}

/// Where a run writes: `ROOT/out/STUDY/NAME`, or with `quick` (a reduced run, e.g. the CLI
/// test of every shipped script) `TMP/ballast-quick/STUDY/NAME`, so it leaves nothing in the tree.
fn out_dir(study, name, quick) {
    if quick { `${temp_dir()}/ballast-quick/${study}/${name}` } else { `${repo_root()}out/${study}/${name}` }
}

/// Merges the run options a case script collected from `--set` (seed, out, threads, quick,
/// max_windows, pictures) into the parameters. `quick = true` is the reduced test of the CI:
/// a slot 16 d_p long and 4 d_p deep, windows of 4000 steps, 2 to 4 of them.
fn apply(p, opts) {
    // The reduced slot first, so that options given beside `quick` (max_windows, ...) win.
    if "quick" in opts {
        if type_of(opts.quick) != "bool" { throw `flowback::apply: quick must be true or false, got ${opts.quick}`; }
        if opts.quick {
            p.l_ratio = 16.0; p.y_ratio = 4.0; p.window = 4000; p.sample = 500;
            p.min_windows = 2; p.max_windows = 4;
        }
    }
    for k in opts.keys() {
        if k == "quick" {
        } else if k in p {
            p[k] = opts[k];
        } else {
            throw `flowback::apply: unknown option '${k}'`;
        }
    }
    p
}

/// `v` as an integer or a float if it reads as one, else the text itself.
private fn number_or_text(v) {
    let r = v;
    try {
        let x = parse_float(v);
        r = if v.contains(".") || v.contains("e") || v.contains("E") { x } else { parse_int(v) };
    } catch {
        r = v;
    }
    r
}

/// Parses "name=value,name=value" (numbers, true/false, or text) into `opts`: the
/// `--set params=...` of the case scripts, to change any parameter from the command line.
fn parse_opts(text, opts) {
    for item in `${text}`.split(",") {
        let kv = item.split("=");
        if kv.len() != 2 { throw `flowback: expected name=value in '${item}'`; }
        let k = kv[0]; k.trim();
        let v = kv[1]; v.trim();
        opts[k] = if v == "true" { true } else if v == "false" { false } else { number_or_text(v) };
    }
    opts
}

/// Refuses a parameter whose value is of the wrong kind or out of range, naming it: every
/// parameter keeps the kind of its default (true/false, a number, a text; one whose default is
/// () may be () or a number), the counts are whole numbers >= 1, and the physical quantities
/// are in range. `run` and `canon` call it first, so a bad `--set` stops before anything runs.
fn check(p) {
    let d = defaults();
    for k in d.keys() {
        if !(k in p) { continue; }
        let v = p[k];
        let want = d[k];
        let num = type_of(v) == "i64" || type_of(v) == "f64";
        let ok = if type_of(want) == "bool" { type_of(v) == "bool" }
            else if type_of(want) == "i64" || type_of(want) == "f64" { num || (k == "drag_porosity" && v == "local") }
            else if type_of(want) == "string" { type_of(v) == "string" }
            else if type_of(want) == "()" { v == () || num }
            else { type_of(v) == type_of(want) };
        if !ok {
            let kind = if type_of(want) == "bool" { "true or false" }
                else if type_of(want) == "string" { "a text" }
                else if type_of(want) == "()" { "a number or ()" }
                else if type_of(want) == "i64" || type_of(want) == "f64" { "a number" }
                else { `a ${type_of(want)}` };
            throw `flowback: parameter '${k}' must be ${kind}, got ${if type_of(v) == "string" { "\"" + v + "\"" } else { v }}`;
        }
        if num && !f(v).is_finite() { throw `flowback: parameter '${k}' must be finite, got ${v}`; }
    }
    for k in ["window", "sample", "min_windows", "max_windows", "pack_cycles", "segments"] {
        let v = p[k];
        if type_of(v) != "i64" || v < 1 { throw `flowback: parameter '${k}' must be a whole number >= 1, got ${v}`; }
    }
    for k in ["dp", "w_ratio", "l_ratio", "y_ratio", "e_p", "density", "ef_ratio", "closure", "gain",
              "vmax_pack", "vmax_flow", "density_scale", "safety", "viscosity"] {
        if f(p[k]) <= 0.0 { throw `flowback: parameter '${k}' must be > 0, got ${p[k]}`; }
    }
    for k in ["rolling_friction", "pack_friction", "phi", "face_gap", "radius_std"] {
        if f(p[k]) < 0.0 { throw `flowback: parameter '${k}' must be >= 0, got ${p[k]}`; }
    }
    for k in ["damp_pack", "damp_flow", "gen_porosity"] {
        let v = f(p[k]);
        if v < 0.0 || v >= 1.0 { throw `flowback: parameter '${k}' must be in [0, 1), got ${p[k]}`; }
    }
    if !(p.faces in ["planes", "grains"]) { throw `flowback: parameter 'faces' must be "planes" or "grains", got "${p.faces}"`; }
    if !(p.fluid_mode in ["gradient", "grid"]) { throw `flowback: parameter 'fluid_mode' must be "gradient" or "grid", got "${p.fluid_mode}"`; }
    if p.safety > 1.0 { throw `flowback: parameter 'safety' must be at most 1, got ${p.safety}`; }
}

/// The whole test (stages 1-5). Returns the results map (also written to OUT/results.json):
/// verdict, reason, grains, w_ratio (achieved w_f / d_p), porosity, produced, closure_dp,
/// mean_force/max_force (N, grain-grain mean, all-contact max, at the end), *_packed (before
/// the face opened), drag_force (N, per grain of diameter d_p), drag_ratio, windows,
/// series (time s, produced, closure d_p, pack KE J, grains), steps, seconds, files.
fn run(p) {
    check(p);
    let t0 = timestamp();
    let g = geometry(p);
    say(p, `slot ${get(p, "w_ratio")} d_p x ${p.l_ratio} d_p x ${p.y_ratio} d_p (${faces_kind(p)} faces), ${g.number} grains, closure ${fmt(p.closure / 6894.757293168361, 4)} psi, gradient ${fmt(p.gradient * 0.3048 / 6894.757293168361, 4)} psi/ft, seed ${p.seed}`);
    setup(p, g);
    let pk = pack(p, g);
    if get(p, "pictures") {
        let mid = 0.5 * g.depth;
        command(`plot balls color-by stress forces view xz slice ${mid - g.dp} ${mid + g.dp} title "case ${p.label}: packed at closure, face closed" file ${p.out}/packed.png`);
    }
    open_face(p, g, pk.width);
    let fl = flow(p, g, pk.width);
    let r = report(p, g, pk, fl, 0.0);
    r.seconds = t0.elapsed;
    write_text(r.files.json, r.to_json());
    say(p, `done in ${fmt(r.seconds, 3)} s: ${r.verdict}; ${r.produced} grains produced, closure ${fmt(r.closure_dp, 3)} d_p`);
    r
}

/// Canon et al. (2003): a slot periodic along x and y (no face, no tip) packed and consolidated
/// at the closure stress; contact forces normalized by closure x d_mean^2 (stdlib `measure`).
/// Returns #{w_ratio, w_nominal, grains, porosity, mean, max, mean_all, max_all, count, ...},
/// also written to OUT/results.json, with the picture OUT/stress.png (like Figure 3.1).
fn canon(p) {
    check(p);
    let t0 = timestamp();
    p.periodic_x = true;
    let g = geometry(p);
    say(p, `Canon slot W_r = ${get(p, "w_ratio")}: ${g.number} grains, ${fmt(p.l_ratio, 3)} x ${fmt(p.y_ratio, 3)} d_p, closure ${fmt(p.closure / 6894.757293168361, 4)} psi, seed ${p.seed}`);
    setup(p, g);
    let pk = pack(p, g);
    let nb = ms::normalized_forces(get(p, "closure"), #{ balls_only: true });
    let na = ms::normalized_forces(get(p, "closure"));
    let out = get(p, "out");
    if get(p, "pictures") {
        let mid = 0.5 * g.depth;
        command(`plot balls color-by stress forces view xz slice ${mid - g.dp} ${mid + g.dp} title "W_r = ${fmt(pk.w_ratio, 3)}: mean stress and contact forces at ${fmt(p.closure / 6894.757293168361, 4)} psi" file ${out}/stress.png`);
    }
    let r = #{ label: get(p, "label"), seed: get(p, "seed"), w_nominal: get(p, "w_ratio"), w_ratio: pk.w_ratio,
               grains: pk.grains, porosity: pk.porosity, d_mean: nb.d_mean,
               mean: nb.mean, max: nb.max, std: nb.std, count: nb.count,
               mean_all: na.mean, max_all: na.max, count_all: na.count,
               steps: pk.steps, seconds: t0.elapsed, params: p };
    write_text(`${out}/results.json`, r.to_json());
    say(p, `W_r = ${fmt(pk.w_ratio, 3)}: mean F/(sigma d^2) = ${fmt(nb.mean, 3)}, max ${fmt(nb.max, 3)} (${nb.count} grain contacts), ${fmt(r.seconds, 3)} s`);
    r
}

/// A results map read back from a results.json file.
fn load(file) { parse_json(read_text(file)) }
