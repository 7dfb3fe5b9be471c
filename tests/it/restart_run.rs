//! The restart run shared by the restart tests of the `it` binary (the default save format)
//! and of the `hdf5` binary (HDF5 saves): a model with a servo, friction, histories (built-in
//! and a Rhai function), a callback and Rhai globals runs 2,000 steps in one process, or 1,000,
//! `model save`, then `model restore` in a new `ballast` process and 1,000 more; the two final
//! saves must agree bit for bit (world, contact history, histories, globals, callbacks).
use ballast::io::save::{self, SaveFile, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

pub const SETUP: &str = r#"
model new
model seed 42
model domain extent 0 0.06 0 0.02 -0.01 0.2 condition periodic periodic stop
contact model linear kn 1e4 ks 5e3 friction 0.5 damp-normal 0.1
model gravity 0 0 -9.81
wall create plane name floor position (0,0,0) normal (0,0,1)
wall create plane name lid position (0,0,0.12) normal (0,0,-1)
ball generate number 250 radius 0.003 0.004 box 0 0.06 0 0.02 0 0.1
ball attribute density 2650
ball attribute damp 0.3
wall servo name lid stress 100 velocity-max 0.1
define
  let count = 0;
  const label = "run one";
  let things = [1, 2.5, "x", vec3(1.0, 2.0, 3.0), #{a: 1}];
  fn tick() { count += 1; }
  fn lidz() { wall("lid").pos.z }
end
callback add tick every 7
history add name z wall.position-z name lid every 10
history add name ratio unbalanced every 25
history add name f lidz every 20
model cycle 1000
"#;

pub fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-restart-cmd-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn ballast(d: &Path, file: &str, text: &str) {
    std::fs::write(d.join(file), text).unwrap();
    // BALLAST_TEST_BIN: a binary built with other features than the one cargo last linked
    // at CARGO_BIN_EXE_ballast (a target directory shared between builds).
    let bin = std::env::var("BALLAST_TEST_BIN")
        .unwrap_or_else(|_| env!("CARGO_BIN_EXE_ballast").to_string());
    // The child would inherit (and keep locked) an HDF5 file a test of io_hdf5 has open (in
    // the binary of the HDF5 tests).
    let _turn = crate::common::HDF5_TURN
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    let out = Command::new(bin)
        .args(["run", file])
        .current_dir(d)
        .env("BALLAST_PROGRESS", "off")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ballast run {file} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

pub fn state_bits(f: &SaveFile) -> Vec<u64> {
    let w = &f.world;
    let b = &w.balls();
    let mut out = Vec::new();
    for arr in [&b.pos, &b.vel, &b.spin, &b.force, &b.torque] {
        for v in arr.iter() {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    for c in w.contacts() {
        out.extend([
            c.ball1 as u64,
            c.force_normal.to_bits(),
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
    ]);
    out
}

pub fn restart(ext: &str) {
    let d = dir(ext);
    ballast(
        &d,
        "whole.dem",
        &format!("{SETUP}\nmodel cycle 1000\nmodel save \"a.{ext}\"\n"),
    );
    ballast(
        &d,
        "first.dem",
        &format!("{SETUP}\nmodel save \"mid.{ext}\"\n"),
    );
    ballast(
        &d,
        "second.dem",
        &format!("model restore \"mid.{ext}\"\nmodel cycle 1000\nmodel save \"b.{ext}\"\n"),
    );
    let load = |p: &str| -> SaveFile {
        let path = d.join(p);
        if ext == "h5" {
            #[cfg(feature = "hdf5")]
            return ballast::io::hdf5::load(&path).unwrap();
        }
        save::load(&path).unwrap()
    };
    let (a, b) = (load(&format!("a.{ext}")), load(&format!("b.{ext}")));
    assert_eq!(a.world.step_count(), 2000);
    assert!(
        a.world.stats().contacts > 200,
        "{} contacts",
        a.world.stats().contacts
    );
    let (sa, sb) = (state_bits(&a), state_bits(&b));
    assert_eq!(sa.len(), sb.len());
    let first = sa.iter().zip(&sb).position(|(x, y)| x != y);
    assert!(
        first.is_none(),
        "{ext}: restarted run differs at word {first:?}"
    );
    assert_eq!(
        a.session.output.histories, b.session.output.histories,
        "{ext}: histories differ"
    );
    assert_eq!(
        a.session.output.histories.get("f").unwrap().values.len(),
        2000 / 20 + 1
    );
    assert_eq!(a.session.host, b.session.host, "{ext}: Rhai state differs");
    let count = a
        .session
        .host
        .globals
        .iter()
        .find(|g| g.name == "count")
        .unwrap();
    assert_eq!(count.value, Value::Int(2000 / 7));
    let label = a
        .session
        .host
        .globals
        .iter()
        .find(|g| g.name == "label")
        .unwrap();
    assert!(label.constant);
    assert_eq!(a.session.host.callbacks.len(), 1);
    let _ = std::fs::remove_dir_all(&d);
}
