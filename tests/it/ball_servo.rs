//! A rigid group of balls under a servo (`ball servo`): a platen of grains on columns of known
//! stiffness settles where the closed form says, the group moves as one body, results are
//! bit-identical at 1, 2 and 4 threads and across a save, saves of the previous format still
//! load, and bad input changes nothing.

use ballast::core::generate::{DistributeSpec, RadiusLaw, RelaxSpec};
use ballast::core::rigid::RigidServoSpec;
use ballast::core::*;
use ballast::io::save::{self, SessionState};
use ballast::script::{Session, SessionOptions};
use std::path::Path;

const D: f64 = 1e-3; // grain diameter, m
const KN: f64 = 1e5; // normal stiffness of the linear law, N/m
const SPACING: f64 = 1.2 * D; // column spacing: no contact between columns, m

/// M × M columns along z: a fixed bottom grain (z = 0), a free grain touching it (z = D) and a
/// platen grain (z = 2D + gap) above each, in a square lattice of spacing 1.2 D (columns never
/// touch). Linear law without friction, local damping 0.7 on the free grains, no gravity.
/// Returns the world and the indices of the platen grains.
fn columns(m: usize, gap: f64) -> (World, Vec<usize>) {
    let mut w = World::new();
    let mat = Material {
        kn: KN,
        ks: 0.0,
        friction: 0.0,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let mut platen = Vec::new();
    for a in 0..m {
        for b in 0..m {
            let (x, y) = (a as f64 * SPACING, b as f64 * SPACING);
            for (k, z) in [0.0, D, 2.0 * D + gap].into_iter().enumerate() {
                w.add_ball(vec3(x, y, z), 0.5 * D, 2650.0, 0).unwrap();
                let i = w.balls().len() - 1;
                match k {
                    0 => w.set_fixity(i, ballast::core::balls::fix::ALL),
                    1 => w.set_local_damping(i, 0.7).unwrap(),
                    _ => platen.push(i),
                }
            }
        }
    }
    (w, platen)
}

fn servo_spec(balls: Vec<usize>, target: ServoTarget, area: Option<f64>) -> RigidServoSpec {
    RigidServoSpec {
        balls: Some(balls),
        direction: Some(vec3(0.0, 0.0, -1.0)),
        area,
        target: Some(target),
        gain: Some(0.5),
        velocity_max: Some(0.1),
    }
}

/// Positions of `idx` relative to the first, m.
fn relative(w: &World, idx: &[usize]) -> Vec<Vec3> {
    idx.iter()
        .map(|&i| w.balls().pos[i] - w.balls().pos[idx[0]])
        .collect()
}

/// Closed form: each of the M² columns carries F = σ A / M²; its free grain has two linear
/// contacts in series, each compressed F / k_n, so the platen stops 2 F / k_n below touching
/// (z = 2 D). The servo must hold σ to 0.1 % and the platen sit there to 0.5 %.
#[test]
fn platen_on_columns_reaches_stress_and_closed_form_displacement() {
    let m = 3;
    let (mut w, platen) = columns(m, 0.1 * D);
    let area = (m as f64 * SPACING).powi(2);
    let f_col = 1.0; // N per column
    let sigma = f_col * (m * m) as f64 / area;
    w.set_rigid_servo(
        "platen",
        servo_spec(platen.clone(), ServoTarget::Stress(sigma), Some(area)),
    )
    .unwrap();
    let before = relative(&w, &platen);
    let rep = w
        .solve(
            &SolveCriteria {
                ratio: Some(1e-6),
                servo: Some(1e-4),
                cycles: Some(200_000),
                ..Default::default()
            },
            |_| false,
        )
        .unwrap();
    assert!(rep.stop == SolveStop::Converged, "{}", rep.message());
    let k = w.rigid_index("platen").unwrap();
    let g = &w.rigid()[k];
    let stress = g.stress().unwrap();
    assert!(
        ((stress - sigma) / sigma).abs() < 1e-3,
        "stress {stress} vs target {sigma}"
    );
    let z = w.rigid_position(k).z;
    let expected = 2.0 * D - 2.0 * f_col / KN;
    let closure = 2.0 * D - z;
    assert!(
        ((closure - 2.0 * f_col / KN) / (2.0 * f_col / KN)).abs() < 5e-3,
        "platen at z = {z}, closed form {expected} (closure {closure} vs {})",
        2.0 * f_col / KN
    );
    // The group moved as one (0.1 D + 2e-5 m) without rotating.
    for (a, b) in relative(&w, &platen).iter().zip(&before) {
        assert!((a - b).norm() < 1e-12 * D, "{a} vs {b}");
    }
    for &i in &platen {
        assert_eq!(w.balls().spin[i], Vec3::zeros());
    }
}

/// With no contact the group approaches at the speed cap along its (normalised) direction:
/// after n steps of dt it has moved v_max n dt along it, to rounding (1e-12 relative), and its
/// balls keep their relative positions to 1e-12 D.
#[test]
fn free_group_moves_as_one_at_the_cap_along_its_direction() {
    let mut w = World::new();
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    for p in [
        vec3(0.0, 0.0, 0.0),
        vec3(0.9e-3, 0.3e-3, -0.2e-3),
        vec3(-0.4e-3, 1.1e-3, 0.5e-3),
    ] {
        w.add_ball(p, 0.5 * D, 2650.0, 0).unwrap();
    }
    let idx = vec![0, 1, 2];
    let mut spec = servo_spec(idx.clone(), ServoTarget::Force(1.0), None);
    spec.direction = Some(vec3(1.0, 2.0, -2.0)); // normalised to (1, 2, -2) / 3
    spec.velocity_max = Some(0.05);
    w.set_rigid_servo("g", spec).unwrap();
    let start = w.rigid_position(0);
    let before = relative(&w, &idx);
    let steps = 1000;
    w.cycle(steps, |_| false).unwrap();
    let moved = w.rigid_position(0) - start;
    let expected = vec3(1.0, 2.0, -2.0) / 3.0 * (0.05 * 1e-6 * steps as f64);
    assert!(
        (moved - expected).norm() < 1e-12 * expected.norm() * 1e3,
        "{moved} vs {expected}"
    );
    for (a, b) in relative(&w, &idx).iter().zip(&before) {
        assert!((a - b).norm() < 1e-12 * D, "{a} vs {b}");
    }
    // `off` stops it where it is, still fixed.
    w.clear_rigid_servo("g").unwrap();
    let here = w.balls().pos[1];
    w.cycle(10, |_| false).unwrap();
    assert_eq!(w.balls().pos[1], here);
    assert!(w.rigid().is_empty());
}

/// A pack between a fixed face of grains and a servo-controlled platen of grains (two chunks
/// of balls and more, so the cross-chunk sums run): every position and the platen's stress are
/// bit-identical at 1, 2 and 4 threads.
fn platen_pack(threads: usize) -> World {
    let r = 0.5 * D;
    let (l, h) = (16.0 * D, 10.0 * D);
    let mut w = World::new();
    w.set_threads(threads).unwrap();
    w.set_seed(7);
    w.set_domain(
        vec3(0.0, 0.0, -2.0 * D),
        vec3(l, l, h + 2.0 * D),
        [Condition::Periodic, Condition::Periodic, Condition::Open],
    )
    .unwrap();
    let mat = Material {
        kn: KN,
        ks: 0.5 * KN,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    // Faces: square layers of grains at z = 0 and z = h.
    let face = |w: &mut World, z: f64| -> Vec<usize> {
        let mut out = Vec::new();
        let n = (l / D).round() as usize;
        for a in 0..n {
            for b in 0..n {
                w.add_ball(
                    vec3((a as f64 + 0.5) * D, (b as f64 + 0.5) * D, z),
                    r,
                    2650.0,
                    0,
                )
                .unwrap();
                out.push(w.balls().len() - 1);
            }
        }
        out
    };
    let bottom = face(&mut w, 0.0);
    for &i in &bottom {
        w.set_fixity(i, ballast::core::balls::fix::ALL);
    }
    let spec = DistributeSpec {
        porosity: 0.45,
        radius: RadiusLaw::gauss(0.9 * r, 1.1 * r, Some((0.75, 1.25))).unwrap(),
        bounds: Some((vec3(0.0, 0.0, D), vec3(l, l, h - D))),
        group: None,
        density: 2650.0,
        seed: None,
        relax: Some(RelaxSpec::default()),
    };
    w.distribute(&spec).unwrap();
    let top = face(&mut w, h);
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    let area = l * l;
    let mut spec = servo_spec(top, ServoTarget::Stress(2e4), Some(area));
    spec.velocity_max = Some(1.0);
    w.set_rigid_servo("top", spec).unwrap();
    w
}

#[test]
fn bit_identical_at_1_2_4_threads() {
    let run = |threads: usize| {
        let mut w = platen_pack(threads);
        assert!(
            w.balls().len() > 2 * ballast::core::detect::CHUNK,
            "{}",
            w.balls().len()
        );
        w.cycle(300, |_| false).unwrap();
        let g = &w.rigid()[0];
        (
            w.balls().pos.to_vec(),
            g.force,
            g.stress().unwrap().to_bits(),
            g.vel,
        )
    };
    let one = run(1);
    assert!(one.2 != 0.0f64.to_bits(), "the platen touched the pack");
    for t in [2, 4] {
        let other = run(t);
        assert!(one.0 == other.0, "positions differ at {t} threads");
        assert_eq!(
            (one.1, one.2, one.3),
            (other.1, other.2, other.3),
            "{t} threads"
        );
    }
}

/// Save in the middle of the servo's run, restore, continue: bit-identical to the run that
/// went on; a damaged group in a save is refused with the reason.
#[test]
fn save_restore_is_bit_identical_and_checked() {
    let (mut w, platen) = columns(2, 0.05 * D);
    let area = (2.0 * SPACING).powi(2);
    w.set_rigid_servo(
        "platen",
        servo_spec(platen, ServoTarget::Stress(1e6), Some(area)),
    )
    .unwrap();
    w.cycle(400, |_| false).unwrap();
    let bytes = save::encode(&w, &SessionState::default()).unwrap();
    w.cycle(400, |_| false).unwrap();
    let mut r = save::decode(&bytes, Path::new("mid.bsave")).unwrap().world;
    assert_eq!(r.rigid().len(), 1);
    r.cycle(400, |_| false).unwrap();
    assert!(r.balls().pos == w.balls().pos);
    assert_eq!(r.rigid(), w.rigid());

    let damaged = |damage: fn(&mut ballast::core::rigid::RigidGroup)| {
        let mut groups = w.rigid().to_vec();
        damage(&mut groups[0]);
        let bytes = with_rigid(
            &save::encode(&w, &SessionState::default()).unwrap(),
            &w,
            &groups,
        );
        save::decode(&bytes, Path::new("bad.bsave"))
            .unwrap_err()
            .to_string()
    };
    let e = damaged(|g| g.direction = Vec3::zeros());
    assert!(
        e.contains("damaged save") && e.contains("rigid group 'platen'"),
        "{e}"
    );
    let e = damaged(|g| g.area = None);
    assert!(e.contains("area"), "{e}");
}

/// `bytes`, a save of `w`, with its rigid groups replaced by `groups` and the length and
/// checksums made good again: a crafted file that only the checks of its content refuse.
fn with_rigid(bytes: &[u8], w: &World, groups: &[ballast::core::rigid::RigidGroup]) -> Vec<u8> {
    let (old, new) = (
        postcard::to_stdvec(w.rigid()).unwrap(),
        postcard::to_stdvec(groups).unwrap(),
    );
    let payload = &bytes[save::HEADER_LEN..];
    let at = payload
        .windows(old.len())
        .position(|s| s == old.as_slice())
        .expect("the rigid groups in the save");
    let mut p = payload[..at].to_vec();
    p.extend_from_slice(&new);
    p.extend_from_slice(&payload[at + old.len()..]);
    let mut out = bytes[..save::HEADER_LEN].to_vec();
    out[16..24].copy_from_slice(&(p.len() as u64).to_le_bytes());
    out[24..28].copy_from_slice(&crc32fast::hash(&p).to_le_bytes());
    let head = crc32fast::hash(&out[..28]);
    out[28..32].copy_from_slice(&head.to_le_bytes());
    out.extend_from_slice(&p);
    out
}

/// A save of the previous format (version 2, written before rigid groups existed) still
/// loads and continues bit for bit: 50 steps from its step 20 give the step-70 save that the
/// same build wrote.
#[test]
fn format_2_saves_still_load_and_continue() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let mut a = save::load(&dir.join("format2.bsave")).unwrap().world;
    assert_eq!((a.step_count(), a.balls().len()), (20, 2));
    assert!(a.rigid().is_empty());
    a.cycle(50, |_| false).unwrap();
    let b = save::load(&dir.join("format2-step70.bsave")).unwrap().world;
    assert_eq!(b.step_count(), 70);
    assert!(a.balls().pos == b.balls().pos && a.balls().vel == b.balls().vel);
}

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

/// The command: creates the group, reports it, records history; bad input is refused where it
/// is, and changes nothing.
#[test]
fn command_language_and_errors() {
    let mut s = session();
    let setup = "\
ball create position (0,0,0) radius 5e-4 group face
ball create position (1e-3,0,0) radius 5e-4 group face
ball create position (0,0,2e-3) radius 5e-4
model timestep fix 1e-6
";
    s.run_commands("t.dem", setup).unwrap();
    s.take_output();
    let e = s
        .run_commands(
            "t.dem",
            "ball servo name p stress 1e5 direction (0,0,1) area 1e-6",
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.dem:1:1") && e.contains("give its balls with `range`"),
        "{e}"
    );
    let e = s
        .run_commands(
            "t.dem",
            "ball servo name p stress 1e5 direction (0,0,1) range group face",
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.dem:1:26") && e.contains("area"), "{e}");
    let e = s
        .run_commands(
            "t.dem",
            "ball servo name p stress 1e5 direction (0,0,0) area 1 range group face",
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.dem:1:41") && e.contains("non-zero"), "{e}");
    let e = s
        .run_commands(
            "t.dem",
            "ball servo name p stress -1 direction (0,0,1) area 1 range group face",
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.dem:1:26") && e.contains("stress"), "{e}");
    {
        let w = &s.model().world;
        assert!(w.rigid().is_empty());
        assert!(w.balls().fixity.iter().all(|&f| f == 0));
    }
    s.run_commands(
        "t.dem",
        "ball servo name p stress 1e5 direction (0,0,1) area 1e-6 velocity-max 0.01 range group face\n\
         history add name sz rigid.position-z name p every 1\n\
         history add name ss rigid.stress name p every 1\n\
         model cycle 100",
    )
    .unwrap();
    let out = s.take_output();
    assert!(
        out.contains("rigid group p: 2 ball(s), direction (0.000000e0, 0.000000e0, 1.000000e0)"),
        "{out}"
    );
    {
        let w = &s.model().world;
        // No contact: up at the cap, 0.01 m/s for 100 steps of 1e-6 s.
        let z = w.rigid_position(0).z;
        assert!((z - 1e-6).abs() < 1e-15, "{z}");
    }
    let e = s
        .run_commands("t.dem", "history add name q rigid.stress name nope")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no rigid group named 'nope'"), "{e}");
}
