//! Save files: atomic writes survive a crash or a full disk half way; truncated, bit-flipped,
//! foreign and other-version files are refused with a clear error.
use ballast::core::*;
use ballast::io::save::{
    self, CallbackSpec, Fault, GlobalVar, HostState, SessionState, Value, FORMAT_VERSION,
    HEADER_LEN,
};
use ballast::io::IoError;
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
    assert_eq!(f.world.balls.len(), 20);
    assert_eq!(f.world.step, w.step);
    assert_eq!(f.world.time.to_bits(), w.time.to_bits());
    for i in 0..20 {
        assert_eq!(f.world.balls.pos[i], w.balls.pos[i]);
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
        format!("reads version {FORMAT_VERSION}"),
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
    let err =
        save::write_atomic_with_fault(&p, &bytes, Fault::ErrorAfter(bytes.len() / 2)).unwrap_err();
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
    assert_eq!(save::load(&p).unwrap().world.balls.len(), 10);
    std::fs::remove_dir_all(dir).unwrap();
}

/// Child: abort the process half way through a save.
#[test]
fn crash_child() {
    let Ok(path) = std::env::var("BALLAST_CRASH_SAVE") else {
        return;
    };
    let bytes = save::encode(&small_world(40), &session()).unwrap();
    let _ =
        save::write_atomic_with_fault(Path::new(&path), &bytes, Fault::AbortAfter(bytes.len() / 2));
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
            "crash_child",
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
    assert_eq!(save::load(&p).unwrap().world.balls.len(), 10);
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
    assert_eq!(save::load(&p).unwrap().world.balls.len(), 12);
    std::fs::remove_dir_all(dir).unwrap();
}
