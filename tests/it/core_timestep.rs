//! The automatic timestep on an undamped Hertz pack: a step that follows the contact state
//! from step to step is not symplectic and pumps energy in; re-evaluated every 100 steps from
//! the window's smallest critical step, the kinetic energy stays at the level a fixed step gives.

use ballast::core::Timestep;
use ballast::script::{Session, SessionOptions};

/// 300 nearly frictionless Hertz grains dropped into a box, no damping; kinetic energy (J) after
/// `settle` steps and the largest after `settle + more`.
fn undamped_pack(timestep: &str, settle: u64, more: u64) -> (f64, f64) {
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    let text = format!(
        "model domain extent 0 0.004 0 0.004 0 0.016 condition stop stop stop\n\
         contact model hertz shear 1e8 poisson 0.2 friction 0.0001\n\
         wall create plane name floor position (0,0,0) normal (0,0,1)\n\
         wall create plane name x0 position (0,0,0) normal (1,0,0)\n\
         wall create plane name x1 position (0.004,0,0) normal (-1,0,0)\n\
         wall create plane name y0 position (0,0,0) normal (0,1,0)\n\
         wall create plane name y1 position (0,0.004,0) normal (0,-1,0)\n\
         ball gen num 300 radius 1.5e-4 2.5e-4 gauss cutoff 0.75 1.25 box 0 0.004 0 0.004 0 0.016\n\
         model gravity 0 0 -9.81\n\
         model timestep {timestep}\n\
         model cycle {settle}\n"
    );
    s.run_commands("t.dem", &text).unwrap();
    let settled = s.model().world.kinetic_energy();
    let mut most: f64 = 0.0;
    for _ in 0..more / 1000 {
        s.run_commands("t.dem", "model cycle 1000").unwrap();
        most = most.max(s.model().world.kinetic_energy());
    }
    (settled, most)
}

#[test]
fn windowed_auto_timestep_keeps_an_undamped_hertz_pack_bounded() {
    let (settled, most) = undamped_pack("auto interval 100", 20_000, 200_000);
    let (fixed_settled, fixed_most) = undamped_pack("fix 1.5e-6", 20_000, 200_000);
    println!("auto interval 100: {settled:.3e} -> max {most:.3e} J; fixed 1.5 µs: {fixed_settled:.3e} -> {fixed_most:.3e} J");
    // A fixed step keeps the rattling energy within a factor of about 2 of its settled level;
    // the windowed automatic step must do as well. (Re-evaluated every step, the same pack goes
    // from 2.1e-6 to 3.7e-4 J in these 2e5 steps.)
    assert!(
        most < 3.0 * settled.max(fixed_settled),
        "kinetic energy grew from {settled:e} to {most:e} J"
    );
}

#[test]
fn interval_is_parsed_checked_and_listed() {
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands("t.dem", "model timestep auto safety 0.5 interval 100")
        .unwrap();
    assert_eq!(
        s.model().world.timestep(),
        Timestep::Auto {
            safety: 0.5,
            interval: 100
        }
    );
    let e = s
        .run_commands("t.dem", "model timestep auto interval 0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.dem:1:") && e.contains("interval"), "{e}");
    assert_eq!(
        s.model().world.timestep(),
        Timestep::Auto {
            safety: 0.5,
            interval: 100
        },
        "a refused command changes nothing"
    );
    s.run_commands("t.dem", "model list").unwrap();
    assert!(s.take_output().contains("re-evaluated every 100 steps"));
}
