//! Restart: 2,000 steps in one go equal 1,000 steps, save, restore in a new process, 1,000
//! steps — bit for bit: positions, velocities, spins, contact forces and their tangential
//! history, wall state, histories.
//!
//! The second half runs in a child process: this test binary re-run with `--exact
//! restart_child` and the file names in environment variables.
use ballast::core::rng::Rng;
use ballast::core::*;
use ballast::io::history::{Histories, Quantity};
use ballast::io::save::{self, OutputState, SessionState};
use std::path::{Path, PathBuf};

/// A frictional pack of > 1 chunk of balls raining into a box whose lid is servo-controlled.
fn build() -> World {
    let mut w = World::new();
    let mat = Material {
        kn: 5e3,
        ks: 2.5e3,
        friction: 0.5,
        damp_normal: 0.1,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.set_seed(7);
    let side = 0.12;
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(side, side, 0.3),
        [Condition::Periodic, Condition::Stop, Condition::Stop],
    )
    .unwrap();
    for (name, p, n) in [
        ("floor", vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
        ("y0", vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)),
        ("y1", vec3(0.0, side, 0.0), vec3(0.0, -1.0, 0.0)),
        ("lid", vec3(0.0, 0.0, 0.25), vec3(0.0, 0.0, -1.0)),
    ] {
        let mut wall = Wall::new(name, WallShape::Plane, p, n);
        wall.friction = Some(0.3);
        w.add_wall(wall).unwrap();
    }
    let lid = w.wall_index("lid").unwrap();
    w.set_servo(lid, ServoTarget::Stress(50.0), 0.5, 0.2)
        .unwrap();
    let mut rng = Rng::new(3);
    let (nx, ny, nz) = (10, 10, 12);
    let pitch = side / nx as f64;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let r = (0.004 + 0.0004 * rng.normal()).clamp(0.003, 0.005);
                let p = vec3(
                    (i as f64 + 0.5) * pitch + rng.range(-0.001, 0.001),
                    (j as f64 + 0.5) * pitch + rng.range(-0.001, 0.001),
                    0.006 + k as f64 * pitch * 0.9 + rng.range(-0.001, 0.001),
                );
                let id = w.add_ball(p, r, 2650.0, 0).unwrap();
                let b = w.balls().index(id).unwrap();
                w.balls_mut().vel_mut()[b] = vec3(
                    rng.range(-0.2, 0.2),
                    rng.range(-0.2, 0.2),
                    rng.range(-1.0, -0.3),
                );
                w.balls_mut().spin_mut()[b] = vec3(
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                );
                w.set_local_damping(b, 0.2).unwrap();
            }
        }
    }
    assert!(w.balls().len() > detect::CHUNK);
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w
}

fn histories(w: &World) -> Histories {
    let mut h = Histories::default();
    let mut none = |_: &Quantity| None;
    h.add("z7", Quantity::BallPos(7, 2), 10, w, &mut none)
        .unwrap();
    h.add("lid", Quantity::WallStress("lid".into()), 25, w, &mut none)
        .unwrap();
    h.add("lidz", Quantity::WallPos("lid".into(), 2), 25, w, &mut none)
        .unwrap();
    h.add("ratio", Quantity::Unbalanced, 50, w, &mut none)
        .unwrap();
    h
}

fn run(w: &mut World, h: &mut Histories, steps: u64) {
    for _ in 0..steps {
        w.step().unwrap();
        h.sample(w, &mut |_| None).unwrap();
    }
}

/// Every state word as raw bits.
fn snapshot(w: &World, h: &Histories) -> Vec<u64> {
    let b = w.balls();
    let mut out = Vec::new();
    for arr in [&b.pos, &b.vel, &b.spin, &b.force, &b.torque] {
        for v in arr.iter() {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    for c in w.contacts() {
        out.extend([c.ball1 as u64, c.force_normal.to_bits()]);
        out.extend([
            c.force_shear.x.to_bits(),
            c.force_shear.y.to_bits(),
            c.force_shear.z.to_bits(),
        ]);
    }
    for wall in w.walls() {
        out.extend([
            wall.point.z.to_bits(),
            wall.vel.z.to_bits(),
            wall.force.z.to_bits(),
        ]);
    }
    out.extend([
        w.time().to_bits(),
        w.dt().to_bits(),
        w.step_count(),
        w.neighbors().rebuilds,
        w.stats().contacts,
    ]);
    for hist in &h.list {
        out.extend(hist.steps.iter().copied());
        out.extend(hist.values.iter().map(|v| v.to_bits()));
    }
    out
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ballast-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The second half, in a child process.
#[test]
fn restart_child() {
    let (Ok(input), Ok(output)) = (
        std::env::var("BALLAST_RESTART_IN"),
        std::env::var("BALLAST_RESTART_OUT"),
    ) else {
        return; // run by the parent only
    };
    let file = save::load(Path::new(&input)).unwrap();
    let (mut w, mut session) = (file.world, file.session);
    w.set_threads(3).unwrap(); // a thread count different from the parent's: results must not change
    run(&mut w, &mut session.output.histories, 1000);
    save::save(Path::new(&output), &w, &session).unwrap();
}

fn in_child(input: &Path, output: &Path) {
    let exe = std::env::current_exe().unwrap();
    let out = std::process::Command::new(exe)
        .args([
            "--exact",
            "restart_world::restart_child",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("BALLAST_RESTART_IN", input)
        .env("BALLAST_RESTART_OUT", output)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "child run failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn save_restore_in_new_process_is_bit_identical() {
    // Uninterrupted.
    let mut a = build();
    let mut ha = histories(&a);
    run(&mut a, &mut ha, 2000);
    let expected = snapshot(&a, &ha);
    assert!(
        a.neighbors().rebuilds >= 4,
        "the run must cross neighbour rebuilds (got {})",
        a.neighbors().rebuilds
    );
    assert!(
        a.stats().contacts > 500,
        "too few contacts: {}",
        a.stats().contacts
    );

    // Interrupted at 1000.
    let mut b = build();
    let mut hb = histories(&b);
    run(&mut b, &mut hb, 1000);
    let mid = tmp("mid.ballast");
    let end = tmp("end.ballast");
    save::save(
        &mid,
        &b,
        &SessionState {
            output: OutputState {
                histories: hb,
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    in_child(&mid, &end);
    let file = save::load(&end).unwrap();
    let got = snapshot(&file.world, &file.session.output.histories);
    assert_eq!(got.len(), expected.len(), "different sizes");
    let first = got.iter().zip(&expected).position(|(x, y)| x != y);
    assert!(
        first.is_none(),
        "restart differs from the uninterrupted run at word {first:?}"
    );
    let _ = std::fs::remove_dir_all(mid.parent().unwrap());
}

#[test]
fn restore_in_process_continues_identically_also_before_first_step() {
    // A save taken before any step (contact lists never built, marked stale) and one taken
    // in the middle both continue exactly.
    for save_at in [0u64, 333] {
        let mut a = build();
        let mut ha = histories(&a);
        run(&mut a, &mut ha, save_at + 400);
        let mut b = build();
        let mut hb = histories(&b);
        run(&mut b, &mut hb, save_at);
        let bytes = save::encode(
            &b,
            &SessionState {
                output: OutputState {
                    histories: hb,
                    ..Default::default()
                },
                ..Default::default()
            },
        )
        .unwrap();
        drop(b);
        let file = save::decode(&bytes, Path::new("memory")).unwrap();
        let (mut c, mut hc) = (file.world, file.session.output.histories);
        run(&mut c, &mut hc, 400);
        assert!(
            snapshot(&c, &hc) == snapshot(&a, &ha),
            "save at step {save_at}: continuation differs"
        );
    }
}
