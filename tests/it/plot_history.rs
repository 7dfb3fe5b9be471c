//! Histories through the command language: `history add` of built-in quantities and of a Rhai
//! function, `history export` (CSV, checked against free fall z = z0 − g t²/2 and against the
//! Rhai function's values), `plot history` (PNG size, each series' colour present, SVG parses),
//! and `plot fluid pressure|porosity` maps of a fluid grid.
use ballast::plot::colormap::Colormap;
use ballast::script::{Session, SessionOptions};
use std::path::PathBuf;
use tiny_skia::Pixmap;

fn dir(tag: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("plot-history-{tag}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

/// Pixels within `tol` of colour `c` (each channel).
fn count_colour(p: &Pixmap, c: (u8, u8, u8), tol: i32) -> usize {
    p.pixels()
        .iter()
        .filter(|q| {
            let q = q.demultiply();
            (q.red() as i32 - c.0 as i32).abs() <= tol
                && (q.green() as i32 - c.1 as i32).abs() <= tol
                && (q.blue() as i32 - c.2 as i32).abs() <= tol
        })
        .count()
}

#[test]
fn history_export_and_chart_of_a_falling_ball() {
    let d = dir("fall");
    let f = |n: &str| d.join(n).to_string_lossy().into_owned();
    let mut s = session();
    s.run_commands(
        "t.dem",
        &format!(
            r#"
model new
model gravity 0 0 -9.81
model timestep fix 1e-4
ball create position (0,0,1) radius 0.01
ball attribute density 2650
define
  fn twice_z() {{ ball(0).pos.z * 2.0 }}
end
history add name z ball.pos.z id 0 every 100
history add name clock time every 100
history add name zz twice_z every 200
model cycle 2000
history export "{}"
plot history z zz file "{}"
plot history z clock file "{}"
"#,
            f("h.csv"),
            f("z.png"),
            f("zt.svg")
        ),
    )
    .unwrap();
    let csv = std::fs::read_to_string(d.join("h.csv")).unwrap();
    let mut lines = csv.lines();
    let head = lines.next().unwrap();
    assert!(head.starts_with("step,time [s],"), "{head}");
    assert!(
        head.contains("z") && head.contains("zz") && head.contains("[m]"),
        "{head}"
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    // Samples at steps 0, 100, ..., 2000 (the start is recorded by `history add`).
    assert_eq!(rows.len(), 21, "{csv}");
    for r in &rows {
        let step: u64 = r[0].parse().unwrap();
        let t: f64 = r[1].parse().unwrap();
        assert!(
            (t - step as f64 * 1e-4).abs() < 1e-12,
            "time {t} at step {step}"
        );
        let z: f64 = r[2].parse().unwrap();
        // Leapfrog free fall differs from z0 - g t^2 / 2 by at most g t dt / 2 (5e-4 m at 0.2 s).
        let exact = 1.0 - 0.5 * 9.81 * t * t;
        assert!(
            (z - exact).abs() <= 0.5 * 9.81 * t * 1e-4 + 1e-12,
            "z {z} vs {exact} at t {t}"
        );
        assert_eq!(r[3].parse::<f64>().unwrap(), t);
        if step.is_multiple_of(200) {
            assert_eq!(
                r[4].parse::<f64>().unwrap(),
                2.0 * z,
                "Rhai history at step {step}"
            );
        } else {
            assert_eq!(r[4], "", "zz is sampled every 200 steps only");
        }
    }
    let png = Pixmap::load_png(d.join("z.png")).unwrap();
    assert_eq!(png.width(), 1600);
    for k in 0..2 {
        let c = Colormap::category(k);
        let n = count_colour(&png, (c.0, c.1, c.2), 10);
        assert!(n > 300, "series {k} colour {c:?}: {n} pixels");
    }
    let svg = std::fs::read_to_string(d.join("zt.svg")).unwrap();
    let doc = roxmltree::Document::parse(&svg).expect("SVG is XML");
    assert!(doc
        .descendants()
        .any(|n| n.has_tag_name("polyline") || n.has_tag_name("path")));
    // Time axis named once (under the last panel), in ms for this 0.2 s run; y axes with units.
    assert_eq!(svg.matches("time [ms]").count(), 1, "time axis label");
    assert!(
        svg.contains("z [m]") && !svg.contains("> [ms]<"),
        "axes with units"
    );

    // Errors name the problem and change nothing.
    let e = s
        .run_commands(
            "t.dem",
            &format!("plot history nope file \"{}\"", f("x.png")),
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no history named 'nope'") && e.contains("known: z, clock, zz"),
        "{e}"
    );
    let e = s
        .run_commands("t.dem", "history add name q wall.stress every 10")
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.dem:1:"), "{e}");
    let e = s
        .run_commands("t.dem", "history add name w2 no_such_fn every 10")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a built-in quantity"), "{e}");
    assert_eq!(s.model().output.histories.list.len(), 3);
}

#[test]
fn fluid_pressure_and_porosity_maps() {
    let d = dir("fluid");
    let f = |n: &str| d.join(n).to_string_lossy().into_owned();
    let mut s = session();
    let e = s
        .run_commands(
            "t.dem",
            &format!("plot fluid pressure file \"{}\"", f("none.png")),
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("fluid coupling is off"), "{e}");
    s.run_commands(
        "t.dem",
        &format!(
            r#"
model new
model seed 3
model domain extent 0 0.04 0 0.04 0 0.08 condition stop stop stop
ball generate number 200 radius 0.002 0.0025 box 0 0.04 0 0.04 0 0.04
ball attribute density 2650
fluid grid cells 4 4 8 viscosity 1e-3 density 1000 inlet z-low 2000 outlet z-high 0
model cycle 1
plot fluid pressure file "{}"
plot fluid porosity view xy file "{}"
plot fluid porosity file "{}"
"#,
            f("p.png"),
            f("n.png"),
            f("n.svg")
        ),
    )
    .unwrap();
    for n in ["p.png", "n.png"] {
        let p = Pixmap::load_png(d.join(n)).unwrap();
        assert_eq!(p.width(), 1600, "{n}");
    }
    let svg = std::fs::read_to_string(d.join("n.svg")).unwrap();
    roxmltree::Document::parse(&svg).expect("SVG is XML");
    assert!(svg.contains("porosity"), "colour bar label");
}
