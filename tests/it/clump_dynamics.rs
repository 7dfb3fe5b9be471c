//! Clumps: inertia of the union of two overlapping spheres against the analytic solid of
//! revolution; a two-sphere clump rolling down a 30° incline; a free spinning clump conserves
//! angular momentum; members follow the body; `clump generate` places without overlaps.
use ballast::core::clump::{ClumpGenerateSpec, ClumpSpec};
use ballast::core::*;

const G: f64 = 9.81;
const RHO: f64 = 2650.0;

/// Union of two spheres of radius r whose centres are ±c on x: (volume, I_xx, I_yy) per unit
/// density, from the profile ρ(x)² = r² − (|x| − c)² integrated by Simpson's rule (the
/// integrands are polynomials of degree 4 on [0, c + r]: Simpson with 2·10⁴ panels is exact
/// to rounding).
fn analytic_union(r: f64, c: f64) -> (f64, f64, f64) {
    let pi = std::f64::consts::PI;
    let n = 20_000;
    let (a, b) = (0.0, c + r);
    let h = (b - a) / n as f64;
    let f = |x: f64| {
        let rho2 = (r * r - (x - c) * (x - c)).max(0.0);
        (
            pi * rho2,
            0.5 * pi * rho2 * rho2,
            pi * rho2 * (0.25 * rho2 + x * x),
        )
    };
    let (mut v, mut ix, mut iy) = (0.0, 0.0, 0.0);
    for k in 0..=n {
        let wgt = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let (a1, a2, a3) = f(a + k as f64 * h);
        v += wgt * a1;
        ix += wgt * a2;
        iy += wgt * a3;
    }
    // Both halves.
    (2.0 * v * h / 3.0, 2.0 * ix * h / 3.0, 2.0 * iy * h / 3.0)
}

fn two_sphere_clump(w: &mut World, r: f64, c: f64, axis_y: bool, pos: Vec3) -> usize {
    let e = if axis_y {
        vec3(0.0, c, 0.0)
    } else {
        vec3(c, 0.0, 0.0)
    };
    let id = w
        .add_clump(&ClumpSpec {
            spheres: vec![(-e, r), (e, r)],
            props: None,
            position: pos,
            rotation: Vec3::zeros(),
            scale: 1.0,
            density: RHO,
            group: 0,
        })
        .unwrap();
    w.clumps().index(id).unwrap()
}

#[test]
fn two_sphere_inertia_matches_the_analytic_union() {
    let (r, c) = (1e-3, 0.6e-3);
    let mut w = World::new();
    let k = two_sphere_clump(&mut w, r, c, false, vec3(0.1, 0.2, 0.3));
    let cl = &w.clumps().list[k];
    let (v, ixx, iyy) = analytic_union(r, c);
    // Sanity of the reference: lens formula for the volume.
    let h = r - c;
    let lens = 2.0 * std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
    let v_lens = 2.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r - lens;
    assert!((v / v_lens - 1.0).abs() < 1e-10);
    let it = cl.inertia_world();
    println!(
        "mass {:.6e} (analytic {:.6e}); I_xx {:.6e} ({:.6e}); I_yy {:.6e} I_zz {:.6e} ({:.6e})",
        cl.mass,
        RHO * v,
        it[(0, 0)],
        RHO * ixx,
        it[(1, 1)],
        it[(2, 2)],
        RHO * iyy
    );
    assert!((cl.mass / (RHO * v) - 1.0).abs() < 0.01);
    assert!((it[(0, 0)] / (RHO * ixx) - 1.0).abs() < 0.01);
    assert!((it[(1, 1)] / (RHO * iyy) - 1.0).abs() < 0.01);
    assert!((it[(2, 2)] / (RHO * iyy) - 1.0).abs() < 0.01);
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        assert!(
            it[(a, b)].abs() < 1e-3 * RHO * iyy,
            "off-diagonal {a}{b}: {}",
            it[(a, b)]
        );
    }
    // Centre of mass where it was put; spheres at ±c from it.
    assert!((cl.pos - vec3(0.1, 0.2, 0.3)).norm() < 1e-15);
    let p: Vec<Vec3> = cl
        .members
        .iter()
        .map(|&id| w.balls().pos[w.balls().index(id).unwrap()])
        .collect();
    assert!(((p[0] - p[1]).norm() - 2.0 * c).abs() < 1e-12);
}

/// Least-squares acceleration of s(t).
fn fit_acceleration(t: &[f64], s: &[f64]) -> f64 {
    let n = t.len() as f64;
    let t0 = t.iter().sum::<f64>() / n;
    let mut m = [[0.0f64; 4]; 3];
    for (&ti, &si) in t.iter().zip(s) {
        let x = ti - t0;
        let basis = [1.0, x, x * x];
        for r in 0..3 {
            for c in 0..3 {
                m[r][c] += basis[r] * basis[c];
            }
            m[r][3] += basis[r] * si;
        }
    }
    for col in 0..3 {
        let piv = (col..3)
            .max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))
            .unwrap();
        m.swap(col, piv);
        for r in 0..3 {
            if r != col {
                let f = m[r][col] / m[col][col];
                let pivot_row = m[col];
                for (x, p) in m[r].iter_mut().zip(pivot_row) {
                    *x -= f * p;
                }
            }
        }
    }
    2.0 * m[2][3] / m[2][2]
}

#[test]
fn clump_rolls_down_a_30_degree_incline_as_its_inertia_predicts() {
    // The plane z = 0 with gravity tilted by 30°: an incline. The clump's axis (line of
    // centres) is y, across the slope; it rolls on both spheres about that axis.
    let th = 30f64.to_radians();
    let (r, c) = (5e-3, 3e-3);
    let kn = 1e5;
    let mut w = World::new();
    let mat = Material {
        kn,
        ks: kn,
        friction: 0.5,
        damp_normal: 0.5,
        damp_shear: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.add_wall(Wall::new(
        "slope",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    let k = two_sphere_clump(&mut w, r, c, true, vec3(0.0, 0.0, r));
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    // Settle under the normal component, then release along the slope.
    w.set_gravity(vec3(0.0, 0.0, -G * th.cos())).unwrap();
    w.set_clump_damping(k, 0.7).unwrap();
    w.cycle(8000, |_| false).unwrap();
    w.set_clump_damping(k, 0.0).unwrap();
    assert!(
        w.clumps().list[k].vel.norm() < 1e-6,
        "not settled: {:?}",
        w.clumps().list[k].vel
    );
    w.set_gravity(vec3(G * th.sin(), 0.0, -G * th.cos()))
        .unwrap();
    w.cycle(2000, |_| false).unwrap();
    let (mut ts, mut xs) = (Vec::new(), Vec::new());
    for _ in 0..20000 {
        w.step().unwrap();
        ts.push(w.time());
        xs.push(w.clumps().list[k].pos.x);
    }
    assert_eq!(w.stats().contacts, 2, "both spheres on the slope");
    let cl = &w.clumps().list[k];
    let i_axis = cl.inertia_world()[(1, 1)];
    let height = cl.pos.z; // lever of the contact forces about the centre (≈ r)
    let theory = G * th.sin() / (1.0 + i_axis / (cl.mass * height * height));
    let a = fit_acceleration(&ts, &xs);
    let (_, ix_an, _) = analytic_union(r, c);
    println!(
        "a = {a:.6} m/s² (theory {theory:.6}; sphere 5/7 g sin = {:.6}); I_axis/(M r²) = {:.5} (analytic {:.5})",
        5.0 / 7.0 * G * th.sin(),
        i_axis / (cl.mass * r * r),
        RHO * ix_an / (cl.mass * r * r)
    );
    assert!((a / theory - 1.0).abs() < 0.01);
    // Rolling, not sliding: v = ω × r at the contact.
    let slip = cl.vel.x - cl.spin.y * height;
    assert!(slip.abs() < 1e-3 * cl.vel.x, "slip {slip}");
}

#[test]
fn free_spinning_clump_conserves_angular_momentum() {
    let mut w = World::new();
    w.set_gravity(vec3(0.0, 0.0, -G)).unwrap();
    // An asymmetric clump of three spheres.
    let id = w
        .add_clump(&ClumpSpec {
            spheres: vec![
                (vec3(0.0, 0.0, 0.0), 1e-3),
                (vec3(1.2e-3, 0.3e-3, 0.0), 0.8e-3),
                (vec3(0.2e-3, 1.0e-3, 0.7e-3), 0.6e-3),
            ],
            props: None,
            position: vec3(0.0, 0.0, 1.0),
            rotation: vec3(0.3, -0.2, 0.5),
            scale: 1.0,
            density: RHO,
            group: 0,
        })
        .unwrap();
    let k = w.clumps().index(id).unwrap();
    w.set_clump_motion(k, Some(vec3(0.1, 0.0, 0.0)), Some(vec3(40.0, -25.0, 60.0)))
        .unwrap();
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    let l0 = w.clumps().list[k].ang_mom;
    let e0 = 0.5 * w.clumps().list[k].spin.dot(&l0);
    let offsets0: Vec<f64> = {
        let cl = &w.clumps().list[k];
        cl.members
            .iter()
            .map(|&m| (w.balls().pos[w.balls().index(m).unwrap()] - cl.pos).norm())
            .collect()
    };
    let steps = 20000;
    let mut max_rel: f64 = 0.0;
    let mut e_drift: f64 = 0.0;
    for _ in 0..steps {
        w.step().unwrap();
        let cl = &w.clumps().list[k];
        // Angular momentum about the centre of mass from the body state: I_world(q) ω.
        max_rel = max_rel.max((cl.ang_mom - l0).norm() / l0.norm());
        e_drift = e_drift.max((0.5 * cl.spin.dot(&cl.ang_mom) / e0 - 1.0).abs());
    }
    let cl = &w.clumps().list[k];
    let t = w.time();
    println!(
        "max |ΔL|/|L| = {max_rel:.3e}, rotational energy drift {e_drift:.3e}, spin now {:?}",
        cl.spin
    );
    assert!(max_rel < 1e-9);
    assert!(e_drift < 1e-4);
    // The spin precesses (asymmetric body), so ω is not constant while L is.
    assert!((cl.spin - vec3(40.0, -25.0, 60.0)).norm() > 1.0);
    // Free fall of the centre of mass (leapfrog: exact for constant force up to the half step).
    let z_theory = 1.0 - 0.5 * G * t * t;
    assert!(
        (cl.pos.z - z_theory).abs() < G * 1e-5 * t,
        "z {} vs {}",
        cl.pos.z,
        z_theory
    );
    assert!((cl.pos.x - 0.1 * t).abs() < 1e-12);
    // Spheres stay rigidly attached.
    for (m, &id) in cl.members.iter().enumerate() {
        let d = (w.balls().pos[w.balls().index(id).unwrap()] - cl.pos).norm();
        assert!((d - offsets0[m]).abs() < 1e-12);
    }
}

#[test]
fn clump_generate_places_without_overlaps() {
    let mut w = World::new();
    w.set_seed(4);
    let t = w
        .add_clump_template(
            "peanut",
            vec![
                (vec3(-0.5e-3, 0.0, 0.0), 1e-3),
                (vec3(0.5e-3, 0.0, 0.0), 1e-3),
            ],
        )
        .unwrap();
    let rep = w
        .generate_clumps(&ClumpGenerateSpec {
            template: t,
            number: 60,
            lo: vec3(0.0, 0.0, 0.0),
            hi: vec3(0.02, 0.02, 0.02),
            scale: (0.8, 1.2),
            tries: 100_000,
            density: RHO,
            group: None,
        })
        .unwrap();
    assert_eq!(rep.placed, 60);
    assert_eq!(w.balls().len(), 120);
    // No two spheres of different clumps overlap; every sphere is inside the box.
    let owner: Vec<usize> = (0..w.balls().len())
        .map(|i| w.clumps().clump_of_ball(w.balls().id[i]).unwrap())
        .collect();
    for i in 0..w.balls().len() {
        for k in 0..3 {
            assert!(
                w.balls().pos[i][k] - w.balls().radius[i] >= -1e-12
                    && w.balls().pos[i][k] + w.balls().radius[i] <= 0.02 + 1e-12
            );
        }
        for j in i + 1..w.balls().len() {
            if owner[i] != owner[j] {
                let d = (w.balls().pos[i] - w.balls().pos[j]).norm();
                assert!(d >= w.balls().radius[i] + w.balls().radius[j] - 1e-12);
            }
        }
    }
    // The spheres of one clump overlap but never form contacts.
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    w.step().unwrap();
    assert_eq!(w.stats().contacts, 0);
    // Deleting a sphere recomputes its clump; deleting a clump removes its spheres.
    let i0 = w.balls().index(w.clumps().list[0].members[0]).unwrap();
    let m_before = w.clumps().list[0].mass;
    w.delete_balls(&[i0]);
    assert_eq!(w.clumps().list[0].members.len(), 1);
    assert!(w.clumps().list[0].mass < m_before);
    w.delete_clumps(&[1]);
    assert_eq!(w.clumps().list.len(), 59);
    assert_eq!(w.balls().len(), 117);
}

#[test]
fn clumps_continue_bit_identically_after_save_and_restore() {
    // Two spinning clumps colliding on a plane under gravity, saved mid-run.
    let mut w = World::new();
    let mat = Material {
        kn: 1e5,
        ks: 1e5,
        friction: 0.5,
        damp_normal: 0.2,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    w.set_gravity(vec3(0.0, 0.0, -G)).unwrap();
    let a = two_sphere_clump(&mut w, 1e-3, 0.6e-3, false, vec3(0.0, 0.0, 0.999e-3));
    let b = two_sphere_clump(&mut w, 1e-3, 0.6e-3, true, vec3(3.0e-3, 0.0, 1.2e-3));
    w.set_clump_motion(a, Some(vec3(0.05, 0.0, 0.0)), Some(vec3(0.0, 30.0, 10.0)))
        .unwrap();
    w.set_clump_motion(b, Some(vec3(-0.05, 0.0, 0.0)), Some(vec3(-20.0, 0.0, 5.0)))
        .unwrap();
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    w.cycle(3000, |_| false).unwrap();
    let path = std::env::temp_dir().join(format!("ballast_clump_{}.sav", std::process::id()));
    ballast::io::save::save(&path, &w, &Default::default()).unwrap();
    let mut w2 = ballast::io::save::load(&path).unwrap().world;
    let _ = std::fs::remove_file(&path);
    assert_eq!(w.clumps().list, w2.clumps().list);
    let mut touching = 0;
    for _ in 0..3000 {
        w.step().unwrap();
        w2.step().unwrap();
        touching += w.stats().contacts;
    }
    assert!(touching > 0, "the clumps touch something");
    assert_eq!(w.clumps().list, w2.clumps().list);
    assert_eq!(w.balls().pos, w2.balls().pos);
    assert_eq!(w.balls().vel, w2.balls().vel);
}
