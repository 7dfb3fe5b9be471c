//! Save files: atomic writes survive a crash or a full disk half way; truncated, bit-flipped,
//! foreign and other-version files are refused with a clear error.
use ballast::core::*;
use ballast::io::save::{
    self, CallbackSpec, GlobalVar, HostState, SessionState, Value, FORMAT_VERSION, HEADER_LEN,
    OLDEST_VERSION,
};
use ballast::io::{Fault, IoError};
use std::path::{Path, PathBuf};

fn small_world(n: usize) -> World {
    let mut w = World::new();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    for i in 0..n {
        w.add_ball(
            vec3(0.01 * i as f64, 0.0, 0.0045 + 0.0001 * (i % 3) as f64),
            0.005,
            2650.0,
            0,
        )
        .unwrap();
    }
    w.cycle(50, |_| false).unwrap();
    w
}

fn session() -> SessionState {
    SessionState {
        host: HostState {
            globals: vec![
                GlobalVar {
                    name: "closure".into(),
                    value: Value::Float(6.48e6),
                    constant: true,
                },
                GlobalVar {
                    name: "name".into(),
                    value: Value::Str("run 1".into()),
                    constant: false,
                },
            ],
            function_sources: vec!["fn f() { 42 }".into()],
            callbacks: vec![CallbackSpec {
                function: "f".into(),
                every: 10,
            }],
        },
        ..Default::default()
    }
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-io-save-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn round_trip_keeps_world_and_session() {
    let w = small_world(20);
    let dir = tmpdir("rt");
    let p = dir.join("m.sav");
    save::save(&p, &w, &session()).unwrap();
    let f = save::load(&p).unwrap();
    assert_eq!(f.session, session());
    assert_eq!(f.world.balls().len(), 20);
    assert_eq!(f.world.step_count(), w.step_count());
    assert_eq!(f.world.time().to_bits(), w.time().to_bits());
    for i in 0..20 {
        assert_eq!(f.world.balls().pos[i], w.balls().pos[i]);
    }
    // No temporary file left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn truncated_and_bit_flipped_files_are_refused() {
    let bytes = save::encode(&small_world(30), &session()).unwrap();
    let p = Path::new("m.sav");
    assert!(save::decode(&bytes, p).is_ok());
    // Truncated anywhere.
    for cut in [
        0,
        4,
        8,
        20,
        HEADER_LEN,
        HEADER_LEN + 1,
        bytes.len() / 2,
        bytes.len() - 1,
    ] {
        let err = save::decode(&bytes[..cut], p).unwrap_err();
        let msg = err.to_string();
        assert!(
            matches!(err, IoError::Truncated { .. } | IoError::NotASave { .. }),
            "cut at {cut}: {msg}"
        );
        assert!(msg.starts_with("m.sav: "), "{msg}");
    }
    // Too long (two saves concatenated, or garbage appended).
    let mut long = bytes.clone();
    long.push(0);
    assert!(matches!(
        save::decode(&long, p),
        Err(IoError::Truncated { .. })
    ));
    // A flipped bit anywhere is caught (magic, header, payload).
    let step = (bytes.len() / 97).max(1);
    for pos in (0..bytes.len())
        .step_by(step)
        .chain([9, 17, 25, 29, bytes.len() - 1])
    {
        let mut bad = bytes.clone();
        bad[pos] ^= 0x10;
        let err = save::decode(&bad, p).expect_err(&format!("flip at byte {pos} accepted"));
        let msg = err.to_string();
        assert!(
            msg.contains("corrupt")
                || msg.contains("not a ballast save")
                || msg.contains("truncated"),
            "flip at {pos}: {msg}"
        );
    }
    // Checksums of the payload name it.
    let mut bad = bytes.clone();
    let last = bad.len() - 1;
    bad[last] ^= 1;
    assert_eq!(
        save::decode(&bad, p).unwrap_err().to_string(),
        "m.sav: corrupt save file: checksum mismatch (data)"
    );
}

#[test]
fn other_version_and_foreign_files_are_refused() {
    let mut bytes = save::encode(&small_world(5), &SessionState::default()).unwrap();
    bytes[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    let crc = crc32fast::hash(&bytes[..28]);
    bytes[28..32].copy_from_slice(&crc.to_le_bytes());
    let msg = save::decode(&bytes, Path::new("old.sav"))
        .unwrap_err()
        .to_string();
    let (theirs, ours) = (
        format!("save format version {}", FORMAT_VERSION + 1),
        format!("reads versions {OLDEST_VERSION} to {FORMAT_VERSION}"),
    );
    assert!(msg.contains(&theirs) && msg.contains(&ours), "{msg}");
    let msg = save::decode(
        b"ball create position (0,0,0) radius 1\n",
        Path::new("x.dem"),
    )
    .unwrap_err()
    .to_string();
    assert_eq!(msg, "x.dem: not a ballast save file");
    let msg = save::load(Path::new("/nonexistent/dir/m.sav"))
        .unwrap_err()
        .to_string();
    assert!(msg.starts_with("/nonexistent/dir/m.sav: "), "{msg}");
}

#[test]
fn failed_write_leaves_previous_file_intact() {
    let dir = tmpdir("full");
    let p = dir.join("m.sav");
    let old = small_world(10);
    save::save(&p, &old, &SessionState::default()).unwrap();
    let before = std::fs::read(&p).unwrap();
    let bytes = save::encode(&small_world(40), &session()).unwrap();
    let err = ballast::io::write_atomic_with_fault(&p, &bytes, Fault::ErrorAfter(bytes.len() / 2))
        .unwrap_err();
    assert!(err.to_string().contains("no space left"), "{err}");
    assert_eq!(
        std::fs::read(&p).unwrap(),
        before,
        "the previous save was touched"
    );
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "temporary file left behind"
    );
    assert_eq!(save::load(&p).unwrap().world.balls().len(), 10);
    std::fs::remove_dir_all(dir).unwrap();
}

/// Child: abort the process half way through a save.
#[test]
fn crash_child() {
    let Ok(path) = std::env::var("BALLAST_CRASH_SAVE") else {
        return;
    };
    let bytes = save::encode(&small_world(40), &session()).unwrap();
    let _ = ballast::io::write_atomic_with_fault(
        Path::new(&path),
        &bytes,
        Fault::AbortAfter(bytes.len() / 2),
    );
    unreachable!("the child should have aborted");
}

#[test]
fn crash_half_way_leaves_previous_file_intact() {
    let dir = tmpdir("crash");
    let p = dir.join("m.sav");
    save::save(&p, &small_world(10), &SessionState::default()).unwrap();
    let before = std::fs::read(&p).unwrap();
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "io_save::crash_child",
            "--nocapture",
            "--test-threads",
            "1",
        ])
        .env("BALLAST_CRASH_SAVE", &p)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(!status.success(), "the child did not crash");
    assert_eq!(
        std::fs::read(&p).unwrap(),
        before,
        "the previous save was touched by the crash"
    );
    assert_eq!(save::load(&p).unwrap().world.balls().len(), 10);
    // The crash left a half-written temporary file beside it, never under the real name; it
    // is not a valid save, and the next save goes through.
    let tmps: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|q| q != &p)
        .collect();
    assert_eq!(tmps.len(), 1);
    assert!(save::load(&tmps[0]).is_err());
    save::save(&p, &small_world(12), &SessionState::default()).unwrap();
    assert_eq!(save::load(&p).unwrap().world.balls().len(), 12);
    std::fs::remove_dir_all(dir).unwrap();
}

/// A model with every saved part in use: periodic axes, walls and a servo, contact history,
/// contact bonds, a clump, a measurement region, the pressure-gradient drag on a grid,
/// histories, a callback and globals.
const RICH: &str = r#"
model seed 7
model domain extent 0 0.03 0 0.03 -0.01 0.08 condition periodic periodic stop
contact model linear kn 1e4 ks 5e3 friction 0.5 damp-normal 0.1
model gravity 0 0 -9.81
wall create plane name floor position (0,0,0) normal (0,0,1)
wall create plane name lid position (0,0,0.06) normal (0,0,-1)
ball generate number 60 radius 0.0025 0.003 box 0 0.03 0 0.03 0 0.05
ball attribute damp 0.3
clump template name pair spheres 0 0 0 0.002 0.002 0 0 0.002
clump create template pair position (0.015,0.015,0.055)
wall servo name lid stress 50 velocity-max 0.05
measure create name core box 0 0.03 0 0.03 0 0.02
fluid gradient (0,0,-100) cells 2 2 2
define
  let count = 0;
  fn tick() { count += 1; }
end
callback add tick every 3
history add name z wall.position-z name lid every 5
history add name ratio unbalanced every 5
model cycle 300
contact bond normal-strength 10 shear-strength 6
model cycle 20
"#;

/// Random byte changes and truncations of a valid save, with the header length and both
/// CRC-32s recomputed so that only the content checks stand between the bytes and the core:
/// each file is refused as "damaged save" or restores into a model that cycles (or whose
/// step is refused by the core's own checks); none panics.
#[test]
fn fuzzed_saves_are_refused_or_cycle_cleanly() {
    use ballast::script::{Session, SessionOptions};
    use std::panic::{catch_unwind, AssertUnwindSafe};
    let d = tmpdir("fuzz");
    let good = d.join("good.sav");
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands("setup.dem", RICH)
        .unwrap_or_else(|e| panic!("{e}"));
    s.run_commands("save.dem", &format!("model save \"{}\"", good.display()))
        .unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let payload_len = bytes.len() - HEADER_LEN;
    // xorshift64*: the cases are the same on every run. BALLAST_FUZZ_CASES=N and
    // BALLAST_FUZZ_SEED=S run a longer or another series.
    let env = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let cases = env("BALLAST_FUZZ_CASES", 300);
    let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ env("BALLAST_FUZZ_SEED", 0);
    let mut next = move |m: usize| {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as usize % m.max(1)
    };
    let path = d.join("fuzz.sav");
    let (mut refused, mut cycled, mut step_refused) = (0, 0, 0);
    let mut panics = Vec::new();
    for case in 0..cases {
        let mut b = bytes.clone();
        if case % 5 == 4 {
            b.truncate(HEADER_LEN + next(payload_len));
        } else {
            for _ in 0..1 + next(4) {
                let at = HEADER_LEN + next(payload_len);
                b[at] = match next(3) {
                    0 => b[at] ^ (1 << next(8)),
                    1 => next(256) as u8,
                    _ => [0x00, 0xff, 0x7f, 0x80][next(4)],
                };
            }
        }
        let len = (b.len() - HEADER_LEN) as u64;
        b[16..24].copy_from_slice(&len.to_le_bytes());
        let crc = crc32fast::hash(&b[HEADER_LEN..]);
        b[24..28].copy_from_slice(&crc.to_le_bytes());
        let head = crc32fast::hash(&b[..28]);
        b[28..32].copy_from_slice(&head.to_le_bytes());
        std::fs::write(&path, &b).unwrap();
        let run = catch_unwind(AssertUnwindSafe(|| {
            let mut s = Session::new(SessionOptions {
                capture: true,
                ..Default::default()
            });
            if let Err(e) =
                s.run_commands("r.dem", &format!("model restore \"{}\"", path.display()))
            {
                return Err(e.to_string());
            }
            Ok(s.run_commands("c.dem", "model cycle 30").err())
        }));
        match run {
            Err(_) => panics.push(case),
            Ok(Err(msg)) => {
                assert!(
                    msg.contains("damaged save"),
                    "case {case}: refused with another message: {msg}"
                );
                refused += 1;
            }
            Ok(Ok(None)) => cycled += 1,
            Ok(Ok(Some(e))) => {
                // A state the core takes but cannot step (a radius grown past the periodic
                // cell, a velocity that blows up): the step refusal, exit code 1; or a changed
                // Rhai source that compiles but fails in the callback: a Rhai error.
                use ballast::exec::ErrorKind;
                assert!(
                    matches!(e.kind, ErrorKind::Model | ErrorKind::Script),
                    "case {case}: {e}"
                );
                step_refused += 1;
            }
        }
    }
    assert!(panics.is_empty(), "cases that panicked: {panics:?}");
    eprintln!("fuzzed saves: {refused} refused as damaged, {cycled} cycled, {step_refused} refused a step");
    // The cases exercise both sides.
    assert!(
        refused >= cases / 6 && cycled >= cases / 15,
        "{refused} refused, {cycled} cycled"
    );
}

/// A save whose checksums hold but whose content breaks an invariant of the core (as a damaged
/// disk block with recomputed checksums, or a crafted file, would) is refused with what is
/// wrong, before anything uses it.
#[test]
fn damaged_contents_are_refused_with_what() {
    let p = Path::new("m.sav");
    type Damage = fn(&mut World);
    // State no setter accepts (unequal arrays, a negative radius, a group out of range, a
    // zero wall normal, a damaged rigid group) cannot be made through the public API: the
    // core's unit tests `balls::column_tests::unequal_arrays_are_refused_by_check`,
    // `restore::tests::restored_ball_and_wall_state_is_checked` and
    // `restore::tests::restored_rigid_groups_are_checked` cover those checks, and
    // `ball_servo::save_restore_is_bit_identical_and_checked` a crafted file's rigid group.
    let cases: [(Damage, &str); 1] = [(
        |w| w.balls_mut().vel_mut()[3].x = f64::NAN,
        "ball 3: velocity not finite",
    )];
    for (damage, what) in cases {
        let mut w = small_world(10);
        damage(&mut w);
        let bytes = save::encode(&w, &SessionState::default()).unwrap();
        let e = save::decode(&bytes, p).unwrap_err().to_string();
        assert!(
            e.starts_with("m.sav: damaged save: ") && e.contains(what),
            "{what}: {e}"
        );
    }
    // Undamaged, the same world restores and steps on.
    let bytes = save::encode(&small_world(10), &SessionState::default()).unwrap();
    save::decode(&bytes, p)
        .unwrap()
        .world
        .cycle(5, |_| false)
        .unwrap();
}
