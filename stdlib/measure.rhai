// measure: contact forces normalized by closure stress x mean diameter^2 (as Canon et al. 2003
// plot them), the porosity profile across a slot, produced grains.
//
//   import "measure" as ms;
//   let f = ms::normalized_forces(6.48e6);          // #{mean, max, std, count, d_mean, scale, histogram, bin_width}
//   let f = ms::normalized_forces(6.48e6, #{ balls_only: true, bins: 20 });
//   let prof = ms::porosity_profile("z", 0.0, w, 10); // [#{lo, hi, centre, porosity}, ...]
//   let p = ms::produced_report();                   // #{total, "x-low": .., ..., "z-high": ..}
//
// normalized_forces: f / (sigma_c d^2) with d the mean ball diameter; the options are those of
// contact_force_stats (box, sphere, balls_only, walls_only, group, bins). porosity_profile:
// slabs across `axis` between lo and hi spanning the domain along the other two axes; exact
// porosities (overlaps subtracted), so the slab average is the porosity of the whole box.

fn normalized_forces(closure, opts) {
    if !(closure > 0.0) { throw `measure::normalized_forces: the closure stress must be > 0, got ${closure}`; }
    let s = contact_force_stats(opts);
    let r = radii();
    if r.len() == 0 { throw "measure::normalized_forces: there are no balls"; }
    let sum = 0.0;
    for x in r { sum += x; }
    let d = 2.0 * sum / r.len().to_float();
    let scale = closure * d * d;
    #{ mean: s.mean / scale, max: s.max / scale, std: s.std / scale, min: s.min / scale,
       mean_normal: s.mean_normal / scale, count: s.count, d_mean: d, scale: scale,
       histogram: s.histogram, bin_width: s.bin_width / scale }
}

fn normalized_forces(closure) { normalized_forces(closure, #{}) }

fn porosity_profile(axis, lo, hi, bins) {
    let k = if axis == "x" { 0 } else if axis == "y" { 1 } else if axis == "z" { 2 } else {
        throw `measure::porosity_profile: axis must be "x", "y" or "z", got ${axis}`;
    };
    if bins < 1 || !(hi > lo) { throw "measure::porosity_profile: need hi > lo and bins >= 1"; }
    let d = domain_box();
    if d == () { throw "measure::porosity_profile: the model has no domain"; }
    let out = [];
    let h = (hi - lo) / bins.to_float();
    for i in 0..bins {
        let b = d;
        b[2 * k] = lo + i.to_float() * h;
        b[2 * k + 1] = lo + (i + 1).to_float() * h;
        out.push(#{ lo: b[2 * k], hi: b[2 * k + 1], centre: 0.5 * (b[2 * k] + b[2 * k + 1]),
                    porosity: porosity(#{ box: b }) });
    }
    out
}

fn produced_report() {
    let p = produced_faces();
    let total = 0;
    for k in p.keys() { total += p[k]; }
    p.total = total;
    p
}
