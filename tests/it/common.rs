//! Helpers shared by the test modules: picture comparison, the elastic materials and the
//! impact loop of the benchmark tests, and a child process for a test that changes the
//! working directory.

use ballast::core::{vec3, Material, Wall, WallShape, World};
use ballast::plot::canvas::Rect;
use std::process::Command;
use std::sync::Mutex;
use tiny_skia::Pixmap;

/// Held while a test has an HDF5 file open or runs a child process beside one: libhdf5 opens
/// files without close-on-exec, so a child would inherit (and keep locked) the file.
pub static HDF5_TURN: Mutex<()> = Mutex::new(());

/// Largest channel difference (0–255) of each pixel inside `area` of two PNG pictures of the
/// same size. Pass the plot area to leave out the captions, which count what was drawn.
pub fn pixel_differences(png_a: &[u8], png_b: &[u8], area: &Rect) -> Vec<i32> {
    let (a, b) = (
        Pixmap::decode_png(png_a).unwrap(),
        Pixmap::decode_png(png_b).unwrap(),
    );
    let width = a.width() as usize;
    let (x0, x1) = (area.x.floor() as usize, (area.x + area.w).ceil() as usize);
    let (y0, y1) = (area.y.floor() as usize, (area.y + area.h).ceil() as usize);
    a.pixels()
        .iter()
        .zip(b.pixels())
        .enumerate()
        .filter(|(i, _)| (x0..x1).contains(&(i % width)) && (y0..y1).contains(&(i / width)))
        .map(|(_, (p, q))| {
            let d = |x: u8, y: u8| (x as i32 - y as i32).abs();
            d(p.red(), q.red())
                .max(d(p.green(), q.green()))
                .max(d(p.blue(), q.blue()))
        })
        .collect()
}

/// A Hertz–Mindlin material from Young's modulus `e` (Pa), Poisson's ratio `nu` (-) and the
/// friction coefficient `friction` (-).
pub fn elastic(e: f64, nu: f64, friction: f64) -> Material {
    Material {
        shear_modulus: e / (2.0 * (1.0 + nu)),
        poisson: nu,
        friction,
        ..Material::default()
    }
}

/// A rigid floor: the plane z = 0 m, its normal +z.
pub fn rigid_floor(w: &mut World) {
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
}

/// The peaks of one impact, as the Chung & Ooi (2011) benchmarks report them.
#[derive(Clone, Copy, Debug)]
pub struct Impact {
    /// Largest contact force on the ball, N.
    pub fmax: f64,
    /// Largest overlap, m.
    pub dmax: f64,
    /// Contact duration, s: from the step before the first with a force on the ball to the
    /// step before the first without one after it.
    pub tc: f64,
}

/// Steps `w` `steps` times at its fixed timestep `dt` (s), following the force on ball `i`
/// and the overlap `overlap(w)` (m). Panics if the contact did not begin and end.
pub fn impact(
    w: &mut World,
    i: usize,
    steps: usize,
    dt: f64,
    overlap: impl Fn(&World) -> f64,
) -> Impact {
    let (mut fmax, mut dmax, mut t_start, mut t_end) = (0.0f64, 0.0f64, None, None);
    for _ in 0..steps {
        w.step().unwrap();
        let d = overlap(w);
        let f = w.balls().force[i].norm();
        if f > 0.0 && t_start.is_none() {
            t_start = Some(w.time() - dt);
        }
        if f == 0.0 && t_start.is_some() && t_end.is_none() {
            t_end = Some(w.time() - dt);
        }
        fmax = fmax.max(f);
        dmax = dmax.max(d);
    }
    Impact {
        fmax,
        dmax,
        tc: t_end.expect("the contact did not end") - t_start.expect("no contact began"),
    }
}

/// For a test that changes the process's working directory, which every thread of this test
/// binary shares: true in a child process of this binary running only the test `name`
/// (`module::test`), where the caller goes on with the test's body; false in the parent, once
/// that child has passed (the parent then returns).
pub fn alone(name: &str) -> bool {
    const VAR: &str = "BALLAST_TEST_ALONE";
    if std::env::var(VAR).is_ok_and(|v| v == name) {
        return true;
    }
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", name, "--nocapture", "--test-threads", "1"])
        .env(VAR, name)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("1 passed"),
        "{name} in its own process:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    false
}
