//! HDF5 output (feature `hdf5`): snapshots read back with `h5dump` (Debian `hdf5-tools`) agree
//! with the model bit for bit (`h5dump -m %.17g` prints every double exactly), carry units,
//! append into a time series; an `.h5` save restores exactly, and a damaged one is refused.
//! The bit-identical restart from `.h5` across processes is in `tests/hdf5.rs`.

use ballast::core::rng::Rng;
use ballast::core::*;
use ballast::io::fields::mean_stress;
use ballast::io::hdf5;
use ballast::io::save::SessionState;
use std::path::{Path, PathBuf};
use std::process::Command;

fn pack() -> World {
    let mut w = World::new();
    let mat = Material {
        kn: 1e4,
        ks: 5e3,
        friction: 0.4,
        damp_normal: 0.3,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.04, 0.04, 0.1),
        [Condition::Stop; 3],
    )
    .unwrap();
    crate::common::rigid_floor(&mut w);
    let mut rng = Rng::new(3);
    for k in 0..4 {
        for j in 0..3 {
            for i in 0..3 {
                let p = vec3(
                    0.007 + 0.0125 * i as f64,
                    0.007 + 0.0125 * j as f64,
                    0.006 + 0.011 * k as f64,
                );
                w.add_ball(p, 0.005 * rng.range(0.9, 1.1), 2650.0, 0)
                    .unwrap();
            }
        }
    }
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(1500, |_| false).unwrap();
    w
}

/// libhdf5 opens files without close-on-exec: an `h5dump` started by one test would inherit
/// (and keep locked) a file another test has open, so the tests take turns.
use crate::common::HDF5_TURN as SERIAL;

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-h5-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn h5dump(args: &[&str], file: &Path) -> String {
    let out = Command::new("h5dump")
        .args(args)
        .arg(file)
        .output()
        .expect("h5dump (apt-get install hdf5-tools)");
    assert!(
        out.status.success(),
        "h5dump {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The numbers of a dataset as h5dump prints them (`-y`: no indices; `-m %.17g`: exact).
fn numbers(file: &Path, dataset: &str) -> Vec<f64> {
    dump_numbers(file, "-d", dataset)
}

/// The numbers of a dataset (`-d`) or attribute (`-a`).
fn dump_numbers(file: &Path, what: &str, path: &str) -> Vec<f64> {
    let text = h5dump(&["-y", "-w", "0", "-m", "%.17g", what, path], file);
    let data = &text[text.find("DATA {").expect("a DATA block") + 6..];
    let data = &data[..data.find('}').unwrap()];
    data.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect()
}

fn flat(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|p| [p.x, p.y, p.z]).collect()
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn h5dump_reads_snapshots_that_agree_with_the_model() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut w = pack();
    let contacts = w.contacts();
    assert!(contacts.len() > 25, "{} contacts", contacts.len());
    let d = dir("snap");
    let f = d.join("snap.h5");
    assert_eq!(hdf5::export(&w, &f, false).unwrap(), 0);
    let g = "/snapshots/000000";
    let b = w.balls();
    assert!(same_bits(
        &numbers(&f, &format!("{g}/balls/position")),
        &flat(&b.pos)
    ));
    assert!(same_bits(
        &numbers(&f, &format!("{g}/balls/radius")),
        &b.radius
    ));
    assert!(same_bits(
        &numbers(&f, &format!("{g}/balls/velocity")),
        &flat(&b.vel)
    ));
    assert!(same_bits(
        &numbers(&f, &format!("{g}/balls/mean_stress")),
        &mean_stress(&w)
    ));
    let ids: Vec<f64> = b.id.iter().map(|&i| i as f64).collect();
    assert_eq!(numbers(&f, &format!("{g}/balls/id")), ids);
    let fnorm: Vec<f64> = contacts.iter().map(|c| c.force_normal).collect();
    assert!(same_bits(
        &numbers(&f, &format!("{g}/contacts/force_normal")),
        &fnorm
    ));
    let fs: Vec<Vec3> = contacts.iter().map(|c| c.force_shear).collect();
    assert!(same_bits(
        &numbers(&f, &format!("{g}/contacts/force_shear")),
        &flat(&fs)
    ));
    // A wall contact's second body is -1 - wall index.
    let b2 = numbers(&f, &format!("{g}/contacts/ball2"));
    assert!(b2.contains(&-1.0), "no floor contact in {b2:?}");
    assert!(same_bits(
        &numbers(&f, &format!("{g}/walls/force")),
        &flat(&[w.walls()[0].force])
    ));
    // Units and time as attributes.
    let units = h5dump(&["-a", &format!("{g}/balls/velocity/units")], &f);
    assert!(units.contains("\"m/s\""), "{units}");
    let units = h5dump(&["-a", &format!("{g}/balls/mean_stress/units")], &f);
    assert!(units.contains("\"Pa\""), "{units}");
    assert_eq!(dump_numbers(&f, "-a", &format!("{g}/time")), [w.time()]);
    let head = h5dump(&["-H"], &f);
    assert!(
        head.contains("ATTRIBUTE \"time\"") && head.contains("DATASET \"force_shear\""),
        "{head}"
    );

    // A snapshot without `append` replaces the file; with `append` the series grows.
    assert_eq!(hdf5::export(&w, &f, false).unwrap(), 0);
    w.cycle(100, |_| false).unwrap();
    assert_eq!(hdf5::export(&w, &f, true).unwrap(), 1);
    w.cycle(100, |_| false).unwrap();
    assert_eq!(hdf5::export(&w, &f, true).unwrap(), 2);
    let head = h5dump(&["-H"], &f);
    assert_eq!(head.matches("GROUP \"0000").count(), 3, "{head}");
    let last = numbers(&f, "/snapshots/000002/balls/position");
    assert!(same_bits(&last, &flat(&w.balls().pos)));
    let step = h5dump(&["-a", "/snapshots/000002/step"], &f);
    assert!(step.contains(&format!("{}", w.step_count())), "{step}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn h5_save_restores_exactly_and_a_damaged_file_is_refused() {
    let _turn = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut w = pack();
    let d = dir("save");
    let f = d.join("m.h5");
    hdf5::save(&f, &w, &SessionState::default()).unwrap();
    // Readable by HDF5 tools: the saved step, and the snapshot group.
    let step = h5dump(&["-a", "/step"], &f);
    assert!(step.contains(&format!("{}", w.step_count())), "{step}");
    assert!(same_bits(
        &numbers(&f, "/snapshot/balls/position"),
        &flat(&w.balls().pos)
    ));

    let mut r = hdf5::load(&f).unwrap().world;
    w.cycle(300, |_| false).unwrap();
    r.cycle(300, |_| false).unwrap();
    assert!(
        same_bits(&flat(&r.balls().pos), &flat(&w.balls().pos)),
        "restored run differs"
    );
    assert!(same_bits(&flat(&r.balls().vel), &flat(&w.balls().vel)));

    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(d.join("cut.h5"), &bytes[..bytes.len() / 2]).unwrap();
    let e = hdf5::load(&d.join("cut.h5")).unwrap_err().to_string();
    assert!(
        e.contains("cut.h5") && (e.contains("truncated") || e.contains("damaged")),
        "{e}"
    );
    // Flip a bit in the middle of the saved bytes (found by their magic).
    let at = bytes.windows(8).position(|x| x == b"BALLAST\x1a").unwrap();
    let mut flip = bytes.clone();
    flip[at + 200] ^= 8;
    std::fs::write(d.join("flip.h5"), &flip).unwrap();
    let e = hdf5::load(&d.join("flip.h5")).unwrap_err().to_string();
    assert!(e.contains("checksum mismatch"), "{e}");
    // A snapshot file is HDF5 but not a save.
    hdf5::export(&w, &d.join("snap.h5"), false).unwrap();
    let e = hdf5::load(&d.join("snap.h5")).unwrap_err().to_string();
    assert!(e.contains("not a ballast save file"), "{e}");
    let e = hdf5::load(&d.join("missing.h5")).unwrap_err().to_string();
    assert!(e.contains("No such file"), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}
