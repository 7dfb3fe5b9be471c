//! Gravity deposition of equal frictional spheres into a box: random loose-to-poured packing.
use ballast::core::rng::Rng;
use ballast::core::*;

/// Fraction of `pts³` regularly spaced sample points of the box [lo, hi] that lie inside a ball.
fn solid_fraction(w: &World, lo: Vec3, hi: Vec3, pts: usize) -> f64 {
    let b = w.balls();
    let r_max = b.radius.iter().cloned().fold(0.0, f64::max);
    let cell = 2.0 * r_max;
    let dims: Vec<usize> = (0..3)
        .map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize + 2).max(1))
        .collect();
    let cell_of = |p: &Vec3, k: usize| -> isize { ((p[k] - lo[k]) / cell).floor() as isize + 1 };
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    for i in 0..b.len() {
        let c: Vec<isize> = (0..3).map(|k| cell_of(&b.pos[i], k)).collect();
        if (0..3).all(|k| c[k] >= 0 && (c[k] as usize) < dims[k]) {
            bins[(c[2] as usize * dims[1] + c[1] as usize) * dims[0] + c[0] as usize].push(i);
        }
    }
    let mut inside = 0usize;
    for a in 0..pts {
        for bb in 0..pts {
            for c in 0..pts {
                let f =
                    |q: usize, k: usize| lo[k] + (q as f64 + 0.5) / pts as f64 * (hi[k] - lo[k]);
                let p = vec3(f(a, 0), f(bb, 1), f(c, 2));
                let cc: Vec<isize> = (0..3).map(|k| cell_of(&p, k)).collect();
                let mut hit = false;
                'search: for dz in -1..=1isize {
                    for dy in -1..=1isize {
                        for dx in -1..=1isize {
                            let (x, y, z) = (cc[0] + dx, cc[1] + dy, cc[2] + dz);
                            if x < 0 || y < 0 || z < 0 {
                                continue;
                            }
                            let (x, y, z) = (x as usize, y as usize, z as usize);
                            if x >= dims[0] || y >= dims[1] || z >= dims[2] {
                                continue;
                            }
                            for &i in &bins[(z * dims[1] + y) * dims[0] + x] {
                                if (p - b.pos[i]).norm_squared() < b.radius[i] * b.radius[i] {
                                    hit = true;
                                    break 'search;
                                }
                            }
                        }
                    }
                }
                inside += hit as usize;
            }
        }
    }
    inside as f64 / (pts * pts * pts) as f64
}

#[test]
fn gravity_deposition_porosity() {
    let (r, rho) = (0.005, 2650.0);
    let d = 2.0 * r;
    let side = 12.0 * d;
    let mut w = World::new();
    let mat = Material {
        kn: 5e3,
        ks: 2.5e3,
        friction: 0.5,
        damp_normal: 0.2,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    for (name, p, n) in [
        ("floor", vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
        ("x0", vec3(0.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
        ("x1", vec3(side, 0.0, 0.0), vec3(-1.0, 0.0, 0.0)),
        ("y0", vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)),
        ("y1", vec3(0.0, side, 0.0), vec3(0.0, -1.0, 0.0)),
    ] {
        w.add_wall(Wall::new(name, WallShape::Plane, p, n)).unwrap();
    }
    // A perturbed lattice, 10 × 10 per layer, 20 layers, spacing 1.2 d.
    let mut rng = Rng::new(7);
    let spacing = 1.2 * d;
    for layer in 0..20 {
        for a in 0..10 {
            for b in 0..10 {
                let jit = |rng: &mut Rng| rng.range(-0.08, 0.08) * d;
                let p = vec3(
                    0.6 * d + a as f64 * spacing + jit(&mut rng),
                    0.6 * d + b as f64 * spacing + jit(&mut rng),
                    0.6 * d + layer as f64 * spacing + jit(&mut rng),
                );
                let id = w.add_ball(p, r, rho, 0).unwrap();
                let i = w.balls().index(id).unwrap();
                w.balls_mut().vel_mut()[i] =
                    vec3(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), 0.0);
            }
        }
    }
    assert_eq!(w.balls().len(), 2000);
    let m = w.balls().mass[0];
    let dt = 0.2 * (m / 5e3).sqrt();
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    // Fall freely (local damping would slow the fall), then settle with local damping 0.7.
    w.cycle((0.25 / dt) as u64, |_| false).unwrap();
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    let mut steps = 0;
    while steps < 20_000 {
        w.cycle(200, |_| false).unwrap();
        steps += 200;
        let vmax = w.balls().vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if w.unbalanced_ratio() < 1e-3 && vmax < 2e-3 {
            break;
        }
    }
    let top = w.balls().pos.iter().map(|p| p.z).fold(0.0, f64::max);
    let ke = w.kinetic_energy();
    let vmax = w.balls().vel.iter().map(|v| v.norm()).fold(0.0, f64::max);
    // Away from the side walls and the floor by 2 d, below the free surface by 2.5 d.
    let lo = vec3(2.0 * d, 2.0 * d, 2.0 * d);
    let hi = vec3(side - 2.0 * d, side - 2.0 * d, top - 2.5 * d);
    assert!(hi.z - lo.z > 4.0 * d, "pack too shallow: top {top}");
    let porosity = 1.0 - solid_fraction(&w, lo, hi, 60);
    println!(
        "deposition: {} steps (dt {dt:.3e}), ratio {:.2e}, KE {ke:.3e} J, vmax {vmax:.2e} m/s, top {top:.4} m, porosity {porosity:.4}",
        w.step_count(),
        w.unbalanced_ratio()
    );
    assert!(
        w.unbalanced_ratio() < 1e-3 && vmax < 2e-3,
        "not settled: ratio {}, vmax {vmax}",
        w.unbalanced_ratio()
    );
    assert!((0.36..=0.45).contains(&porosity), "porosity {porosity}");
}
