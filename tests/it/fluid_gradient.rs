//! Pressure-gradient drag (docs/physics.md §8.2, eq. 3.26): Asgian et al.'s number, the force balance
//! on a fixed pack, coupling into the step (with local damping), update interval, sanity errors.
use ballast::core::balls::fix;
use ballast::core::fluid::{GradientSettings, GridSettings, Porosity};
use ballast::core::*;

const PSI: f64 = 6894.757;
const FT: f64 = 0.3048;
const INCH: f64 = 0.0254;
const LBF: f64 = 4.44822;

/// Asgian et al. (1995): d = 0.023 in, ∇p = 75 psi/ft, n = 0.5 → 3.54e-4 N (7.9e-5 lbf).
#[test]
fn asgian_drag_on_one_grain() {
    let d = 0.023 * INCH;
    let grad = 75.0 * PSI / FT;
    assert!(
        (grad / 1.6965e6 - 1.0).abs() < 1e-4,
        "75 psi/ft = {grad} Pa/m"
    );
    let mut w = World::new();
    w.add_ball(vec3(0.0, 0.0, 0.0), 0.5 * d, 2650.0, 0).unwrap();
    let mut s = GradientSettings::new(vec3(grad, 0.0, 0.0));
    s.porosity = Porosity::Fixed(0.5);
    w.fluid_gradient(s).unwrap();
    w.update_fluid().unwrap();
    let f = w.fluid_force(0);
    // The drag pushes the grain down the gradient.
    assert!(f.x < 0.0 && f.y == 0.0 && f.z == 0.0, "{f:?}");
    let mag = f.norm();
    assert!(
        (mag / 3.54e-4 - 1.0).abs() < 0.005,
        "drag {mag} N, Asgian et al. 3.54e-4 N"
    );
    // 7.9e-5 lbf is the same number rounded to two digits (7.96e-5).
    assert!(
        (mag / LBF / 7.9e-5 - 1.0).abs() < 0.01,
        "drag {} lbf",
        mag / LBF
    );
}

/// A jittered cubic lattice of fixed balls filling `[0, l]³`, spacing `a`, radius `r`.
fn fixed_pack(l: f64, a: f64, r: f64, seed: u64) -> World {
    let mut w = World::new();
    w.set_seed(seed);
    w.set_domain(vec3(0.0, 0.0, 0.0), vec3(l, l, l), [Condition::Open; 3])
        .unwrap();
    let m = (l / a).round() as usize;
    for i in 0..m {
        for j in 0..m {
            for k in 0..m {
                let jit = 0.5 * (a - 2.0 * r);
                let (jx, jy, jz) = (
                    w.random_range(-jit, jit),
                    w.random_range(-jit, jit),
                    w.random_range(-jit, jit),
                );
                let p = vec3(
                    (i as f64 + 0.5) * a + jx,
                    (j as f64 + 0.5) * a + jy,
                    (k as f64 + 0.5) * a + jz,
                );
                let rr = r * (0.8 + 0.2 * w.random_range(0.0, 1.0));
                let id = w.add_ball(p, rr, 2650.0, 0).unwrap();
                let b = w.balls().index(id).unwrap();
                w.set_fixity(b, fix::VEL | fix::SPIN);
            }
        }
    }
    w
}

/// Σ f_i = −∇p × (pack volume), to 1e-9: with a given porosity equal to the pack's, and with
/// the local porosity of the cells (balls split among cells by volume).
#[test]
fn force_balance_on_a_fixed_pack() {
    let (l, a, r) = (0.012, 1e-3, 0.48e-3);
    let grad = vec3(2.0e5, -3.0e4, 1.0e4);
    let mut w = fixed_pack(l, a, r, 7);
    let vbox = l * l * l;
    let solid: f64 = w
        .balls()
        .radius
        .iter()
        .map(|&r| ballast::core::balls::volume(r))
        .sum();
    let n_pack = 1.0 - solid / vbox;
    // Given porosity: the pack's own.
    let mut s = GradientSettings::new(grad);
    s.porosity = Porosity::Fixed(n_pack);
    w.fluid_gradient(s).unwrap();
    w.step().unwrap();
    let sum: Vec3 = w.fluid().unwrap().forces().iter().sum();
    let want = -grad * vbox;
    assert!(
        (sum - want).norm() / want.norm() < 1e-9,
        "fixed n = {n_pack}: {sum:?} vs {want:?}"
    );
    // Local porosity on 3 x 4 x 5 cells over the pack (cells larger than a ball).
    let mut s = GradientSettings::new(grad);
    s.cells = Some([3, 4, 5]);
    w.fluid_gradient(s).unwrap();
    w.step().unwrap();
    let fl = w.fluid().unwrap();
    assert!(
        fl.cells.porosity.iter().all(|&n| n > 0.5 && n < 0.8),
        "porosities {:?}",
        fl.cells.porosity
    );
    let sum: Vec3 = fl.forces().iter().sum();
    assert!(
        (sum - want).norm() / want.norm() < 1e-9,
        "local porosity: {sum:?} vs {want:?}"
    );
    // The porosity is by volume: the mean cell porosity is the pack's (balls cut by cell faces
    // count in both cells).
    let mean_n = fl.cells.porosity.iter().sum::<f64>() / fl.cells.porosity.len() as f64;
    assert!(
        (mean_n - n_pack).abs() < 1e-12,
        "mean cell porosity {mean_n} vs pack {n_pack}"
    );
}

/// The drag enters the force pass like an applied force: a free ball accelerates at f/m, and
/// PFC local damping reduces it once the ball moves.
#[test]
fn drag_moves_a_free_ball_and_is_damped() {
    let mut w = World::new();
    w.set_timestep(Timestep::Fixed(1e-5)).unwrap();
    let r = 0.5e-3;
    w.add_ball(vec3(0.0, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let mut s = GradientSettings::new(vec3(0.0, 0.0, 1.0e5));
    s.porosity = Porosity::Fixed(0.4);
    w.fluid_gradient(s).unwrap();
    let m = w.balls().mass[0];
    let f = -1.0e5 / 0.6 * ballast::core::balls::volume(r);
    w.step().unwrap();
    let dv = w.balls().vel[0].z;
    assert!(
        (dv / (f / m * 1e-5) - 1.0).abs() < 1e-12,
        "dv {dv} vs {}",
        f / m * 1e-5
    );
    // Local damping 0.7: each later step gains (1 − 0.7) f/m dt.
    w.set_local_damping(0, 0.7).unwrap();
    let v0 = w.balls().vel[0].z;
    w.step().unwrap();
    let dv = w.balls().vel[0].z - v0;
    assert!(
        (dv / (0.3 * f / m * 1e-5) - 1.0).abs() < 1e-9,
        "damped dv {dv}"
    );
    // Off: no more drag.
    w.fluid_off();
    let v1 = w.balls().vel[0];
    w.step().unwrap();
    assert_eq!(w.balls().vel[0], v1);
}

/// Local porosity is recomputed every `interval` steps and held in between; deleting balls
/// keeps the held forces with their balls.
#[test]
fn interval_and_deletion() {
    let mut w = fixed_pack(0.006, 1e-3, 0.45e-3, 3);
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    let mut s = GradientSettings::new(vec3(1e5, 0.0, 0.0));
    s.interval = 5;
    s.cells = Some([2, 2, 2]);
    w.fluid_gradient(s).unwrap();
    for _ in 0..11 {
        w.step().unwrap();
    }
    let fl = w.fluid().unwrap();
    assert_eq!(fl.updates, 3, "updates at steps 0, 5, 10");
    assert_eq!(fl.last_update, Some(10));
    let id_last = *w.balls().id.last().unwrap();
    let f_last = w.fluid_force(w.balls().len() - 1);
    w.delete_balls(&[0, 1, 2]);
    let i = w.balls().index(id_last).unwrap();
    assert_eq!(w.fluid_force(i), f_last);
    assert_eq!(w.fluid().unwrap().forces().len(), w.balls().len());
}

/// Bad input is an error that leaves the model as it was.
#[test]
fn sanity_errors() {
    let mut w = fixed_pack(0.004, 1e-3, 0.45e-3, 1);
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.004, 0.004, 0.004),
        [Condition::Open, Condition::Periodic, Condition::Open],
    )
    .unwrap();
    let mut s = GradientSettings::new(vec3(1.0, 0.0, 0.0));
    s.porosity = Porosity::Fixed(1.2);
    assert!(w.fluid_gradient(s).is_err());
    let mut s = GradientSettings::new(vec3(f64::NAN, 0.0, 0.0));
    s.porosity = Porosity::Fixed(0.4);
    assert!(w.fluid_gradient(s).is_err());
    assert!(w.fluid().is_none());
    // Negative viscosity.
    let e = w
        .fluid_grid(GridSettings::new([2, 2, 2], -1e-3, 1000.0))
        .unwrap_err();
    assert!(e.to_string().contains("viscosity"), "{e}");
    // A grid finer than a ball: 0.4 mm cells, 0.9 mm balls.
    let e = w
        .fluid_grid(GridSettings::new([10, 2, 2], 1e-3, 1000.0))
        .unwrap_err();
    assert!(e.to_string().contains("finer than a ball"), "{e}");
    // A pressure boundary on the periodic y axis.
    let mut g = GridSettings::new([2, 2, 2], 1e-3, 1000.0);
    g.inlet = Some((ballast::core::fluid::Face::YLow, 1e3));
    let e = w.fluid_grid(g).unwrap_err();
    assert!(e.to_string().contains("periodic"), "{e}");
    // Same face twice.
    let mut g = GridSettings::new([2, 2, 2], 1e-3, 1000.0);
    g.inlet = Some((ballast::core::fluid::Face::XLow, 1e3));
    g.outlet = Some((ballast::core::fluid::Face::XLow, 0.0));
    assert!(w.fluid_grid(g).is_err());
    assert!(w.fluid().is_none(), "a refused command changes nothing");
    // A grid box that does not span a periodic axis.
    let mut g = GridSettings::new([2, 2, 2], 1e-3, 1000.0);
    g.region = Some((vec3(0.0, 0.0, 0.0), vec3(0.004, 0.002, 0.004)));
    assert!(w.fluid_grid(g).is_err());
    // Zero interval.
    let mut g = GridSettings::new([2, 2, 2], 1e-3, 1000.0);
    g.interval = 0;
    assert!(w.fluid_grid(g).is_err());
    assert!(w.fluid().is_none());
}
