//! Porosity by exact sphere–region intersection volumes: FCC and simple cubic lattices,
//! overlap lenses, periodic images.
use ballast::core::measure::{lens_volume, sphere_volume, Region};
use ballast::core::*;
use std::f64::consts::PI;

/// Balls of a lattice (lattice constant `a`, basis in units of `a`) covering [lo, hi] ± 2a.
fn lattice(w: &mut World, a: f64, r: f64, basis: &[[f64; 3]], lo: f64, hi: f64) {
    let (i0, i1) = ((lo / a).floor() as i64 - 2, (hi / a).ceil() as i64 + 2);
    for i in i0..=i1 {
        for j in i0..=i1 {
            for k in i0..=i1 {
                for b in basis {
                    let p = vec3(
                        (i as f64 + b[0]) * a,
                        (j as f64 + b[1]) * a,
                        (k as f64 + b[2]) * a,
                    );
                    w.add_ball(p, r, 2650.0, 0).unwrap();
                }
            }
        }
    }
}

const FCC: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [0.5, 0.5, 0.0],
    [0.5, 0.0, 0.5],
    [0.0, 0.5, 0.5],
];

#[test]
fn fcc_porosity_by_box_and_sphere() {
    let a = 1e-3;
    let r = a * 2f64.sqrt() / 4.0;
    let exact = 1.0 - PI / (3.0 * 2f64.sqrt()); // 0.259519
    let mut w = World::new();
    lattice(&mut w, a, r, &FCC, -12.0 * a, 12.0 * a);
    // A box of whole lattice periods at an arbitrary offset: balls cut by faces, edges, corners.
    let lo = vec3(0.31 * a, -0.17 * a, 0.43 * a);
    let boxed = Region::cuboid(lo, lo + vec3(4.0 * a, 4.0 * a, 4.0 * a)).unwrap();
    let nb = w.porosity(&boxed).unwrap();
    // A box aligned with the lattice (faces through ball centres).
    let aligned = Region::cuboid(vec3(0.0, 0.0, 0.0), vec3(3.0 * a, 3.0 * a, 3.0 * a)).unwrap();
    let na = w.porosity(&aligned).unwrap();
    // A sphere holds no whole number of lattice periods: even with exact ball–sphere volumes it
    // samples the lattice with an error that falls off as ~1/R² (FCC at a generic centre:
    // 9e-5 at R = 6 a, 1e-5 at 10–12 a). R = 12 a (29,000 balls inside).
    let sphere = Region::sphere(vec3(0.13 * a, 0.29 * a, -0.07 * a), 12.0 * a).unwrap();
    let ns = w.porosity(&sphere).unwrap();
    println!("FCC porosity: exact {exact:.6}, box {nb:.6}, aligned box {na:.6}, sphere {ns:.6}");
    assert!((exact - 0.259520).abs() < 1e-6);
    assert!((nb - 0.259520).abs() < 1e-4, "{nb}");
    assert!((na - 0.259520).abs() < 1e-4, "{na}");
    assert!((ns - 0.259520).abs() < 1e-4, "{ns}");
    // Exactness of the box volumes: whole periods give the lattice value to round-off.
    assert!((nb - exact).abs() < 1e-9, "{}", nb - exact);
}

#[test]
fn simple_cubic_porosity_by_box_and_sphere() {
    let a = 2e-3;
    let r = 0.5 * a;
    let exact = 1.0 - PI / 6.0; // 0.476401
    let mut w = World::new();
    lattice(&mut w, a, r, &[[0.0, 0.0, 0.0]], -20.0 * a, 20.0 * a);
    let lo = vec3(-0.37 * a, 0.11 * a, 0.26 * a);
    let nb = w
        .porosity(&Region::cuboid(lo, lo + vec3(3.0 * a, 5.0 * a, 2.0 * a)).unwrap())
        .unwrap();
    // The simple cubic lattice samples worse than FCC (8e-4 at R = 7 a, 8e-5 at 20 a): R = 20 a.
    let ns = w
        .porosity(&Region::sphere(vec3(0.13 * a, 0.29 * a, -0.07 * a), 20.0 * a).unwrap())
        .unwrap();
    println!("SC porosity: exact {exact:.6}, box {nb:.6}, sphere {ns:.6}");
    assert!((exact - 0.476401).abs() < 1e-6);
    assert!((nb - 0.476401).abs() < 1e-4, "{nb}");
    assert!((ns - 0.476401).abs() < 1e-4, "{ns}");
    assert!((nb - exact).abs() < 1e-9);
}

#[test]
fn overlap_lenses_are_subtracted() {
    let r = 1e-3;
    let mut w = World::new();
    // Two overlapping balls well inside a box: solid = 2 V − lens.
    w.add_ball(vec3(0.0, 0.0, 0.0), r, 2650.0, 0).unwrap();
    w.add_ball(vec3(1.5 * r, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let region = Region::cuboid(
        vec3(-3.0 * r, -3.0 * r, -3.0 * r),
        vec3(4.0 * r, 3.0 * r, 3.0 * r),
    )
    .unwrap();
    let solid = 2.0 * sphere_volume(r) - lens_volume(r, r, 1.5 * r);
    let expect = 1.0 - solid / region.volume();
    let n = w.porosity(&region).unwrap();
    assert!((n - expect).abs() < 1e-14, "{n} vs {expect}");
    // Half of each ball inside a box ending at x = 0.75 r (the lens's plane): the lens's point
    // is on the face, counted inside.
    let half = Region::cuboid(
        vec3(-3.0 * r, -3.0 * r, -3.0 * r),
        vec3(0.75 * r, 3.0 * r, 3.0 * r),
    )
    .unwrap();
    let n = w.porosity(&half).unwrap();
    let inside = ballast::core::measure::sphere_box_volume(
        &vec3(0.0, 0.0, 0.0),
        r,
        &vec3(-3.0 * r, -3.0 * r, -3.0 * r),
        &vec3(0.75 * r, 3.0 * r, 3.0 * r),
    ) + ballast::core::measure::sphere_box_volume(
        &vec3(1.5 * r, 0.0, 0.0),
        r,
        &vec3(-3.0 * r, -3.0 * r, -3.0 * r),
        &vec3(0.75 * r, 3.0 * r, 3.0 * r),
    );
    let expect = 1.0 - (inside - lens_volume(r, r, 1.5 * r)) / half.volume();
    assert!((n - expect).abs() < 1e-14);
}

#[test]
fn periodic_images_count() {
    // One ball straddling a corner of a periodic box: all of it counts.
    let r = 1e-3;
    let l = 5.0 * r;
    let mut w = World::new();
    w.set_domain(vec3(0.0, 0.0, 0.0), vec3(l, l, l), [Condition::Periodic; 3])
        .unwrap();
    w.add_ball(vec3(0.2 * r, l - 0.3 * r, 0.5 * r), r, 2650.0, 0)
        .unwrap();
    // And two overlapping across the x faces.
    w.add_ball(vec3(0.5 * r, 2.5 * r, 2.5 * r), r, 2650.0, 0)
        .unwrap();
    w.add_ball(vec3(l - 0.5 * r, 2.5 * r, 2.5 * r), r, 2650.0, 0)
        .unwrap();
    let n = w
        .porosity(&Region::cuboid(w.domain().lo, w.domain().hi).unwrap())
        .unwrap();
    let expect = 1.0 - (3.0 * sphere_volume(r) - lens_volume(r, r, r)) / (l * l * l);
    assert!((n - expect).abs() < 1e-12, "{n} vs {expect}");
    // A region reaching outside a periodic domain is refused.
    assert!(w
        .porosity(&Region::cuboid(vec3(-r, 0.0, 0.0), vec3(l, l, l)).unwrap())
        .is_err());
    assert!(Region::sphere(vec3(0.0, 0.0, 0.0), -1.0).is_err());
    assert!(Region::cuboid(vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 1.0)).is_err());
}
