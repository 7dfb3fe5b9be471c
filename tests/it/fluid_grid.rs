//! The coarse-grid fluid scheme (docs/physics.md §8.1, eq. 3.20–3.32): Ergun's pressure drop through a
//! fixed bed, the Schiller–Naumann terminal velocity of a sand grain, hydrostatics (buoyancy),
//! the β branch at n = 0.8, two-way coupling, determinism and continuation.
use ballast::core::balls::{fix, volume};
use ballast::core::fluid::drag::{self, Branch};
use ballast::core::fluid::{Face, GridSettings};
use ballast::core::*;

const RHO_W: f64 = 998.2;
const MU_W: f64 = 1.002e-3;

/// A fixed body-centred cubic bed of spheres of diameter `d` at porosity `n` (lattice constant
/// s with 2 (π/6) d³ / s³ = 1 − n), `m` lattice cells along each axis of `[0, m s]`; every
/// ball that reaches into the box is present, so each cell of an integer number of lattice
/// cells holds exactly the lattice's solid fraction.
fn bcc_bed(d: f64, n: f64, m: [usize; 3]) -> (World, f64) {
    let s = d * (2.0 * std::f64::consts::PI / 6.0 / (1.0 - n)).cbrt();
    assert!(s * 3f64.sqrt() / 2.0 > d, "BCC neighbours must not overlap");
    let mut w = World::new();
    let hi = vec3(m[0] as f64 * s, m[1] as f64 * s, m[2] as f64 * s);
    w.set_domain(vec3(0.0, 0.0, 0.0), hi, [Condition::Open; 3])
        .unwrap();
    for i in -1..=m[0] as i64 + 1 {
        for j in -1..=m[1] as i64 + 1 {
            for k in -1..=m[2] as i64 + 1 {
                for off in [0.0, 0.5] {
                    let p = vec3(
                        (i as f64 + off) * s,
                        (j as f64 + off) * s,
                        (k as f64 + off) * s,
                    );
                    let inside = (0..3).all(|a| p[a] + 0.5 * d > 0.0 && p[a] - 0.5 * d < hi[a]);
                    if inside {
                        let id = w.add_ball(p, 0.5 * d, 2650.0, 0).unwrap();
                        let b = w.balls().index(id).unwrap();
                        w.set_fixity(b, fix::VEL | fix::SPIN);
                    }
                }
            }
        }
    }
    (w, s)
}

/// Ergun: 0.5 mm spheres, water, n = 0.40, U = 1 mm/s ↔ −dp/dx = 3414.5 Pa/m. The solver,
/// given the pressure drop of 3414.5 Pa/m over the bed, must give U = 1 mm/s (within 2 %), and
/// a pressure gradient of 3414.5 Pa/m in every cell.
#[test]
fn ergun_pressure_drop_through_a_fixed_bed() {
    let (d, n) = (0.5e-3, 0.40);
    // Ergun's equation at U = 1 mm/s.
    let u_sup = 1e-3;
    let ergun = 150.0 * MU_W * (1.0 - n) * (1.0 - n) * u_sup / (n * n * n * d * d)
        + 1.75 * RHO_W * (1.0 - n) * u_sup * u_sup / (n * n * n * d);
    assert!((ergun / 3414.5 - 1.0).abs() < 1e-4, "Ergun {ergun}");
    let (mut w, s) = bcc_bed(d, n, [8, 4, 4]);
    let len = 8.0 * s;
    let mut g = GridSettings::new([4, 2, 2], MU_W, RHO_W);
    g.inlet = Some((Face::XLow, 3414.5 * len));
    g.outlet = Some((Face::XHigh, 0.0));
    w.fluid_grid(g).unwrap();
    w.update_fluid().unwrap();
    let fl = w.fluid().unwrap();
    assert!(fl.report.converged, "{:?}", fl.report);
    for c in 0..fl.grid.as_ref().unwrap().len() {
        let cell = fl.cell(c).unwrap();
        assert!(
            (cell.porosity - n).abs() < 1e-12,
            "cell {c} porosity {}",
            cell.porosity
        );
        let q = cell.velocity * cell.porosity; // superficial velocity
        assert!(
            (q.x / u_sup - 1.0).abs() < 0.02,
            "cell {c}: superficial velocity {} m/s",
            q.x
        );
        assert!(
            q.y.abs() < 1e-9 * q.x && q.z.abs() < 1e-9 * q.x,
            "cell {c}: {q:?}"
        );
        assert!(
            (-cell.gradient.x / 3414.5 - 1.0).abs() < 0.02,
            "cell {c}: dp/dx {}",
            cell.gradient.x
        );
    }
    let q = fl.cell(0).unwrap().velocity.x * n;
    eprintln!("Ergun bed: superficial velocity {q:.6e} m/s for -dp/dx = 3414.5 Pa/m (Ergun: 1e-3)");
    // The bed carries the whole pressure drop: Σ drag = Δp × cross-section.
    let sum: Vec3 = fl.forces().iter().sum();
    let area = 16.0 * s * s;
    assert!(
        (sum.x / (3414.5 * len * area) - 1.0).abs() < 1e-6,
        "Σ drag {} N",
        sum.x
    );
}

/// A 0.5 mm sand grain (2650 kg/m³) released in still water in one large cell reaches the
/// Schiller–Naumann terminal velocity 0.07849 m/s (within 1 %): drag from eq. 3.29–3.32, and
/// buoyancy through the hydrostatic pressure gradient in the ∇p term.
#[test]
fn terminal_velocity_of_a_sand_grain() {
    let d = 0.5e-3;
    let mut w = World::new();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.02, 0.02, 0.04),
        [Condition::Open; 3],
    )
    .unwrap();
    w.set_timestep(Timestep::Fixed(2e-5)).unwrap();
    w.add_ball(vec3(0.01, 0.01, 0.032), 0.5 * d, 2650.0, 0)
        .unwrap();
    w.fluid_grid(GridSettings::new([1, 1, 1], MU_W, RHO_W))
        .unwrap();
    // 0.15 s: the grain has relaxed to within 1e-7 of its terminal speed (≈ 11 mm fallen).
    for _ in 0..7500 {
        w.step().unwrap();
    }
    let v = -w.balls().vel[0].z;
    eprintln!("terminal velocity {v:.6e} m/s (Schiller-Naumann 7.849e-2)");
    assert!((v / 0.07849 - 1.0).abs() < 0.01, "terminal velocity {v}");
    assert!(
        (v / 0.0784903 - 1.0).abs() < 1e-3,
        "terminal velocity {v} (tighter)"
    );
    let cell = w.fluid().unwrap().cell(0).unwrap();
    assert!(cell.porosity > 0.99999);
    // The fluid moves up to make room for the grain (mixture continuity): n u = −(1−n) v.
    let expect = (1.0 - cell.porosity) * v / cell.porosity;
    assert!(
        (cell.velocity.z / expect - 1.0).abs() < 1e-3,
        "fluid {:e} vs {expect:e}",
        cell.velocity.z
    );
}

/// No flow, gravity on: the pressure is hydrostatic and every ball feels exactly its buoyancy.
#[test]
fn hydrostatic_buoyancy() {
    let (mut w, _s) = bcc_bed(0.5e-3, 0.45, [4, 4, 6]);
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    let mut g = GridSettings::new([2, 2, 3], MU_W, RHO_W);
    g.outlet = Some((Face::ZHigh, 1.0e5));
    w.fluid_grid(g).unwrap();
    w.update_fluid().unwrap();
    let fl = w.fluid().unwrap();
    for c in 0..fl.grid.as_ref().unwrap().len() {
        let cell = fl.cell(c).unwrap();
        assert!(
            (cell.gradient.z / (-RHO_W * 9.81) - 1.0).abs() < 1e-9,
            "dp/dz {}",
            cell.gradient.z
        );
        assert!(cell.velocity.norm() < 1e-12, "u {:?}", cell.velocity);
    }
    // Each ball: f = ρ_f |g| V (upward) for the part of it inside the grid.
    let grid = fl.grid.as_ref().unwrap();
    for i in 0..w.balls().len() {
        let mut inside = 0.0;
        grid.pieces(&w.balls().pos[i], w.balls().radius[i], |_, v| inside += v);
        let f = fl.forces()[i];
        assert!(
            (f.z - RHO_W * 9.81 * inside).abs()
                <= 1e-9 * RHO_W * 9.81 * volume(w.balls().radius[i]),
            "ball {i}: {f:?}"
        );
    }
}

/// Eq. 3.28 at n ≤ 0.8 exactly, eq. 3.29 above; the grid uses the branch of each cell.
#[test]
fn beta_branches() {
    let (d, w, mu, rho) = (0.5e-3, 0.01, MU_W, RHO_W);
    let n = 0.8;
    let ergun = 150.0 * (1.0 - n) * (1.0 - n) / (n * d * d) * mu + 1.75 * (1.0 - n) / d * rho * w;
    let (b, br) = drag::beta(n, d, w, mu, rho);
    assert_eq!(br, Branch::Ergun);
    assert_eq!(b, drag::beta_ergun(n, d, w, mu, rho));
    assert!((b / ergun - 1.0).abs() < 1e-14);
    let n2 = 0.8 + 1e-12;
    let (b2, br2) = drag::beta(n2, d, w, mu, rho);
    assert_eq!(br2, Branch::WenYu);
    let re = n2 * w * d * rho / mu;
    let cd = 24.0 / re * (1.0 + 0.15 * re.powf(0.687));
    let wen_yu = 0.75 * rho * cd * (1.0 - n2) * n2.powf(-1.7) / d * w;
    assert!((b2 / wen_yu - 1.0).abs() < 1e-12, "{b2} vs {wen_yu}");
    assert_eq!(b2, drag::beta_wen_yu(n2, d, w, mu, rho));
    // C_D above Re = 1000.
    assert_eq!(drag::drag_coefficient(2000.0), 0.44);
    assert!(
        (drag::drag_coefficient(1000.0) - 0.024 * (1.0 + 0.15 * 1000f64.powf(0.687))).abs() < 1e-15
    );
    // In the grid: a dense cell (n = 0.4) is Ergun, a cell with one grain is Wen–Yu.
    let (mut wd, s) = bcc_bed(d, 0.4, [4, 2, 2]);
    let mut g = GridSettings::new([2, 1, 1], mu, rho);
    g.region = Some((vec3(0.0, 0.0, 0.0), vec3(8.0 * s, 2.0 * s, 2.0 * s)));
    g.inlet = Some((Face::XLow, 10.0));
    g.outlet = Some((Face::XHigh, 0.0));
    wd.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(8.0 * s, 2.0 * s, 2.0 * s),
        [Condition::Open; 3],
    )
    .unwrap();
    // Keep only the balls of the lower half in x for the second cell to be nearly empty.
    let far: Vec<usize> = (0..wd.balls().len())
        .filter(|&i| wd.balls().pos[i].x > 4.5 * s)
        .collect();
    wd.delete_balls(&far);
    wd.fluid_grid(g).unwrap();
    wd.update_fluid().unwrap();
    let fl = wd.fluid().unwrap();
    for c in 0..2 {
        let cell = fl.cell(c).unwrap();
        let dm = fl.cells.diameter[c];
        let wrel = cell.velocity.norm();
        let (want, br) = drag::beta(cell.porosity, dm, wrel, mu, rho);
        assert_eq!(
            br,
            if c == 0 { Branch::Ergun } else { Branch::WenYu },
            "cell {c} n = {}",
            cell.porosity
        );
        assert!(
            (cell.beta / want - 1.0).abs() < 1e-6,
            "cell {c}: β {} vs {want}",
            cell.beta
        );
    }
}

/// Two-way coupling: grains moving through a periodic box drag the fluid along (no pressure
/// boundary, no mean gradient): u = v̄ and no drag once the fluid follows.
#[test]
fn grains_drag_the_fluid_along() {
    let (mut w, s) = bcc_bed(0.5e-3, 0.45, [4, 4, 4]);
    let l = 4.0 * s;
    w.set_domain(vec3(0.0, 0.0, 0.0), vec3(l, l, l), [Condition::Periodic; 3])
        .unwrap();
    // Only the balls centred in the periodic box (the lattice is periodic over it).
    let out: Vec<usize> = (0..w.balls().len())
        .filter(|&i| (0..3).any(|a| w.balls().pos[i][a] < 0.0 || w.balls().pos[i][a] >= l - 1e-12))
        .collect();
    w.delete_balls(&out);
    for v in w.balls_mut().vel_mut().iter_mut() {
        *v = vec3(0.01, 0.0, 0.0);
    }
    w.fluid_grid(GridSettings::new([2, 2, 2], MU_W, RHO_W))
        .unwrap();
    w.update_fluid().unwrap();
    let fl = w.fluid().unwrap();
    for c in 0..8 {
        let cell = fl.cell(c).unwrap();
        assert!((cell.porosity - 0.45).abs() < 1e-12, "n {}", cell.porosity);
        assert!(
            (cell.velocity - vec3(0.01, 0.0, 0.0)).norm() < 1e-9,
            "u {:?}",
            cell.velocity
        );
    }
    assert!(fl.forces().iter().all(|f| f.norm() < 1e-12 * 1e-6));
}

/// A settling suspension, stepped: same forces for 1 and 2 threads, and a clone continues
/// bit for bit.
#[test]
fn deterministic_and_continuable() {
    let run = |threads: usize| {
        let (mut w, s) = bcc_bed(0.5e-3, 0.7, [4, 4, 4]);
        w.set_threads(threads).unwrap();
        let l = 4.0 * s;
        w.set_domain(
            vec3(0.0, 0.0, 0.0),
            vec3(l, l, l),
            [Condition::Periodic, Condition::Periodic, Condition::Stop],
        )
        .unwrap();
        let out: Vec<usize> = (0..w.balls().len())
            .filter(|&i| {
                (0..3).any(|a| w.balls().pos[i][a] < 0.0 || w.balls().pos[i][a] >= l - 1e-12)
            })
            .collect();
        w.delete_balls(&out);
        for i in 0..w.balls().len() {
            w.set_fixity(i, 0);
        }
        w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
        w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
        let mut g = GridSettings::new([2, 2, 3], MU_W, RHO_W);
        g.interval = 3;
        w.fluid_grid(g).unwrap();
        for _ in 0..20 {
            w.step().unwrap();
        }
        w
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(a.balls().pos, b.balls().pos);
    assert_eq!(a.fluid().unwrap().forces(), b.fluid().unwrap().forces());
    let mut c = a.clone();
    let mut a = a;
    for _ in 0..10 {
        a.step().unwrap();
        c.step().unwrap();
    }
    assert_eq!(a.balls().pos, c.balls().pos);
    assert_eq!(a.fluid().unwrap().cells, c.fluid().unwrap().cells);
}

/// Saved between two fluid updates (interval 4) and restored, the model continues bit for bit:
/// the held forces and the warm-start fields are part of the save.
#[test]
fn save_restore_continues_exactly() {
    use ballast::io::save::{decode, encode, SessionState};
    let (mut w, s) = bcc_bed(0.5e-3, 0.7, [4, 4, 4]);
    let l = 4.0 * s;
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(l, l, l),
        [Condition::Periodic, Condition::Periodic, Condition::Stop],
    )
    .unwrap();
    let out: Vec<usize> = (0..w.balls().len())
        .filter(|&i| (0..3).any(|a| w.balls().pos[i][a] < 0.0 || w.balls().pos[i][a] >= l - 1e-12))
        .collect();
    w.delete_balls(&out);
    for i in 0..w.balls().len() {
        w.set_fixity(i, 0);
    }
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    let mut g = GridSettings::new([2, 2, 3], MU_W, RHO_W);
    g.interval = 4;
    g.outlet = Some((Face::ZHigh, 0.0));
    w.fluid_grid(g).unwrap();
    for _ in 0..6 {
        w.step().unwrap();
    }
    let bytes = encode(&w, &SessionState::default()).unwrap();
    let mut r = decode(&bytes, std::path::Path::new("mem")).unwrap().world;
    for _ in 0..9 {
        w.step().unwrap();
        r.step().unwrap();
    }
    assert_eq!(w.balls().pos, r.balls().pos);
    assert_eq!(w.balls().vel, r.balls().vel);
    assert_eq!(w.fluid().unwrap().forces(), r.fluid().unwrap().forces());
    assert_eq!(w.fluid().unwrap().cells, r.fluid().unwrap().cells);
}
