// servo: a PFC-style stress servo written in Rhai on the wall API (an example to copy and
// change), and `consolidate`, which drives the built-in servo (`wall servo`) to a closure
// stress and reports the result.
//
//   import "servo" as sv;
//   // Built-in servo on both walls to 6.48 MPa (940 psi), within 1 %:
//   let r = sv::consolidate("top", "bottom", 6.48e6, 0.01);
//   // The Rhai servo, one control update per call, between steps:
//   fn my_servo() { sv::update("top", 6.48e6, #{ gain: 0.5, vmax: 0.5 }); }
//   callback(Fn("my_servo"), 1);
//   // ... or step and control until within tol (and the unbalanced ratio below `ratio`):
//   let r = sv::hold("top", 6.48e6, #{ gain: 0.5, vmax: 0.5, tol: 0.01, cycles: 50000 });
//
// Control law (the classic FISH servo, research/pfc-design.md section 3.2):
//   v = G (sigma_target - sigma_measured),   G = gain * A / (k_total * dt),
// along the wall normal, which points into the pack (v > 0 advances the wall), capped at vmax;
// sigma_measured = w.stress (normal contact force / loaded area w.area, compression positive),
// k_total = w.stiffness (summed normal stiffness of the wall's contacts); with no contact the
// wall approaches at vmax. Unlike the built-in servo, which acts inside the step right after
// the force pass, this one acts between steps, one step later.

private fn num(m, key, dflt) {
    if key in m { let v = m[key]; if type_of(v) == "i64" { v.to_float() } else { v } } else { dflt }
}

/// One servo update of wall `name` towards `target` (Pa); returns the normal speed set, m/s.
fn update(name, target, opts) {
    let gain = num(opts, "gain", 0.5);
    let vmax = num(opts, "vmax", 0.1);
    let w = wall(name);
    let sigma = w.stress;
    let k = w.stiffness;
    let v = 0.0;
    if k > 0.0 {
        v = gain * w.area / (k * timestep()) * (target - sigma);
    } else if target > sigma {
        v = vmax;
    } else if target < sigma {
        v = -vmax;
    }
    if v > vmax { v = vmax; }
    if v < -vmax { v = -vmax; }
    w.vel = w.normal * v;
    v
}

/// Step and servo wall `name` with [`update`] until |sigma - target| / target <= tol and the
/// unbalanced ratio is below `ratio` (default 1e-4), or `cycles` steps (default 100000).
/// Returns #{steps, stress, error, ratio, converged}.
fn hold(name, target, opts) {
    let tol = num(opts, "tol", 0.01);
    let ratio = num(opts, "ratio", 1e-4);
    let cycles = if "cycles" in opts { opts.cycles } else { 100000 };
    let steps = 0;
    let err = 1e30;
    update(name, target, opts);
    while steps < cycles {
        cycle(1);
        steps += 1;
        update(name, target, opts);
        err = (wall(name).stress - target).abs() / target;
        if err <= tol && unbalanced() < ratio { break; }
    }
    #{ steps: steps, stress: wall(name).stress, error: err, ratio: unbalanced(),
       converged: err <= tol && unbalanced() < ratio }
}

/// Drive the built-in servo of walls `top` and `bottom` (give "" to leave `bottom` fixed) to
/// `stress` (Pa) until both are within `tol` (relative) and the unbalanced ratio is below 1e-4.
/// Options (5-argument form): gain (0.5), vmax (0.5 m/s), ratio (1e-4), cycles (200000),
/// keep (true: the servos stay on afterwards).
fn consolidate(top, bottom, stress, tol, opts) {
    if !(stress > 0.0) { throw `servo::consolidate: the closure stress must be > 0, got ${stress}`; }
    let o = #{ gain: num(opts, "gain", 0.5), vmax: num(opts, "vmax", 0.5) };
    servo(top, stress, o);
    if bottom != "" { servo(bottom, stress, o); }
    let r = solve(#{ servo: tol, ratio: num(opts, "ratio", 1e-4),
                     cycles: if "cycles" in opts { opts.cycles } else { 200000 } });
    let st = wall(top).stress;
    let sb = if bottom != "" { wall(bottom).stress } else { st };
    let gap = if bottom != "" { dot(wall(top).pos - wall(bottom).pos, wall(bottom).normal) } else { 0.0 };
    let keep = if "keep" in opts { opts.keep } else { true };
    if !keep {
        command(`wall servo name ${top} off`);
        if bottom != "" { command(`wall servo name ${bottom} off`); }
    }
    let report = #{ steps: r.steps, converged: r.converged, top: st, bottom: sb,
                    error: ((st - stress).abs() / stress).max((sb - stress).abs() / stress),
                    gap: gap, ratio: r.ratio };
    print(`consolidate: ${r.steps} steps, top ${st} Pa, bottom ${sb} Pa (target ${stress}), gap ${gap} m, converged ${r.converged}`);
    report
}

fn consolidate(top, bottom, stress, tol) { consolidate(top, bottom, stress, tol, #{}) }
