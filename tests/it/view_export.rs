//! `export html` without a browser: the data inside the page agrees with the model, a series
//! gains a frame every N steps, the Rhai twin writes the same page as the command, and bad
//! input is refused with its position and changes nothing.

use ballast::io::vtk::base64_decode;
use ballast::script::{Session, SessionOptions};
use std::path::{Path, PathBuf};

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-html-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ok(s: &mut Session, text: &str) -> String {
    if let Err(e) = s.run_commands("t.dem", text) {
        panic!("{text}: {e}");
    }
    s.take_output()
}

/// The base64 arrays named `key` in the page, frame by frame.
fn arrays(page: &str, key: &str) -> Vec<Vec<u8>> {
    let pat = format!("\"{key}\":\"");
    page.match_indices(&pat)
        .map(|(at, _)| {
            let rest = &page[at + pat.len()..];
            base64_decode(&rest[..rest.find('"').unwrap()]).unwrap()
        })
        .collect()
}

fn f32s(b: &[u8]) -> Vec<f32> {
    b.chunks(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

const PACK: &str = "model domain extent 0 1 0 1 0 1\n\
    model gravity (0,0,-9.81)\n\
    ball generate number 60 radius 0.04 0.06 box 0.1 0.9 0.1 0.9 0.1 0.9 group sand\n\
    ball attribute density 2600 damp 0.3\n\
    contact model linear kn 1e5 ks 1e5 friction 0.5\n\
    wall create name floor position (0,0,0) normal (0,0,1)\n";

#[test]
fn page_holds_the_models_balls_and_needs_no_network() {
    let d = tmp("data");
    let mut s = session();
    ok(&mut s, PACK);
    ok(&mut s, "model cycle 200");
    let file = d.join("v.html");
    let out = ok(
        &mut s,
        &format!(
            "export html '{}' color-by velocity forces walls",
            file.display()
        ),
    );
    assert!(out.contains("export: 60 balls, 1 frame ->"), "{out}");
    let page = std::fs::read_to_string(&file).unwrap();
    // Self-contained: nothing is fetched from elsewhere.
    assert!(
        !page.contains("http://") && !page.contains("https://") && !page.contains("src=\""),
        "no external resource"
    );
    let m = s.model();
    let b = &m.world.balls;
    let pos = f32s(&arrays(&page, "pos")[0]);
    let ids: Vec<u32> = arrays(&page, "ids")[0]
        .chunks(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(ids, b.id);
    for i in 0..b.len() {
        for k in 0..3 {
            // Single precision: within half an ulp of f32 at 1 m.
            assert!(
                (pos[3 * i + k] as f64 - b.pos[i][k]).abs() <= 6e-8,
                "ball {i} axis {k}"
            );
        }
    }
    // The field is the speed, its colours those of the picture's scale.
    let value = f32s(&arrays(&page, "value")[0]);
    let speeds = ballast::io::fields::speed(&m.world);
    let vmax = speeds.iter().cloned().fold(0.0, f64::max);
    for i in 0..b.len() {
        assert!(
            (value[i] as f64 - speeds[i]).abs() <= 1e-6 * vmax.max(1e-30),
            "speed of ball {i}"
        );
    }
    let color = &arrays(&page, "color")[0];
    let scale = ballast::plot::colormap::Scale {
        lo: 0.0,
        hi: vmax,
        map: ballast::plot::colormap::Colormap::Speed,
    };
    let c = scale.color(speeds[7]);
    assert_eq!(&color[21..24], &[c.0, c.1, c.2]);
    // Contacts in compression become chains, each with its normal force.
    let chains = arrays(&page, "chains")[0].len() / 8;
    let n_compressed = m
        .world
        .contacts()
        .iter()
        .filter(|c| matches!(c.other, ballast::core::world::Other::Ball(_)) && c.force_normal > 0.0)
        .count();
    assert_eq!(chains, n_compressed);
    assert!(chains > 0, "a settled pack has contacts");
    assert!(page.contains("\"unit\":\"") && page.contains("\"name\":\"speed\""));
}

#[test]
fn series_gains_a_frame_every_n_steps_and_the_rhai_twin_writes_the_same_page() {
    let d = tmp("series");
    let (f1, f2) = (d.join("a.html"), d.join("b.html"));
    let mut s = session();
    ok(&mut s, PACK);
    ok(
        &mut s,
        &format!(
            "export html '{}' color-by group series every 10 range group sand",
            f1.display()
        ),
    );
    ok(&mut s, "model cycle 30");
    let page = std::fs::read_to_string(&f1).unwrap();
    let steps: Vec<&str> = page
        .match_indices("{\"step\":")
        .map(|(at, _)| &page[at + 8..at + 11])
        .collect();
    assert_eq!(
        steps,
        ["0,\"", "10,", "20,", "30,"],
        "four frames: now and every 10 steps"
    );
    assert!(
        page.contains("\"legend\":[[\"sand\",\"#ff7f0e\"]]"),
        "the group legend (group 1: the second colour)"
    );
    // The same spec through Rhai, on a copy of the model: the same file.
    let mut t = session();
    ok(&mut t, PACK);
    let _ = t.run_rhai("t.rhai", &format!("export_html({:?}, #{{color_by: \"group\", series: true, every: 10, group: \"sand\"}});", f2.display().to_string()))
        .unwrap();
    ok(&mut t, "model cycle 30");
    let other = std::fs::read_to_string(&f2).unwrap();
    assert!(
        page.replace("a.html", "b.html") == other,
        "the command and export_html wrote different pages"
    );
}

#[test]
fn bad_input_is_refused_where_it_stands_and_changes_nothing() {
    let d = tmp("bad");
    let mut s = session();
    ok(&mut s, PACK);
    let png = d.join("v.png");
    let e = s
        .run_commands("t.dem", &format!("export html '{}'", png.display()))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("t.dem:1:13: error:") && e.contains("a .html file"),
        "{e}"
    );
    assert!(!png.exists());
    let e = s
        .run_commands("t.dem", "export html v.html color-by displacement")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("t.dem:1:") && e.contains("plot reference"),
        "{e}"
    );
    assert!(!Path::new("v.html").exists());
    let e = s
        .run_commands("t.dem", "export html v.html range group nosuch")
        .unwrap_err()
        .to_string();
    assert!(e.contains("t.dem:1:") && e.contains("nosuch"), "{e}");
    let e = s
        .run_rhai("r.rhai", "export_html(\"v.html\", #{colour_by: 3});")
        .unwrap_err()
        .to_string();
    assert!(e.contains("color_by") && e.contains("string"), "{e}");
    let e = s
        .run_rhai("r.rhai", "export_html(\"v.html\", #{slice: 3});")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown option `slice`"), "{e}");
    let e = s
        .run_commands("t.dem", "view start port 70000")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("t.dem:1:17:") && e.contains("0 to 65535"),
        "{e}"
    );
    let e = s
        .run_commands("t.dem", "view stop")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no live view is running"), "{e}");
    // Nothing was registered: cycling writes no page.
    ok(&mut s, "model cycle 5");
    assert!(s.model().html.is_empty() && s.model().live.is_none());
}

#[test]
fn view_flag_takes_an_optional_port() {
    use ballast::cli::parse_run_args;
    let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let o = parse_run_args(&args(&["case.dem", "--view"])).unwrap();
    assert_eq!((o.view, o.files.len()), (Some(8080), 1));
    let o = parse_run_args(&args(&["--view", "case.dem"])).unwrap();
    assert_eq!(
        (o.view, o.files.len()),
        (Some(8080), 1),
        "a file after --view is a file"
    );
    let o = parse_run_args(&args(&["--view", "9000", "case.dem"])).unwrap();
    assert_eq!((o.view, o.files.len()), (Some(9000), 1));
    let o = parse_run_args(&args(&["--view=0", "case.dem"])).unwrap();
    assert_eq!(o.view, Some(0));
    let e = parse_run_args(&args(&["--view=80800", "case.dem"])).unwrap_err();
    assert!(e.contains("--view") && e.contains("0 to 65535"), "{e}");
    assert_eq!(parse_run_args(&args(&["case.dem"])).unwrap().view, None);
}

#[test]
fn the_live_view_leaves_the_results_bit_identical() {
    let run = |view: bool| {
        let mut s = session();
        ok(&mut s, PACK);
        if view {
            ok(&mut s, "view start port 0 interval 0 every 7");
        }
        ok(&mut s, "model cycle 300");
        let m = s.model();
        m.world
            .balls
            .pos
            .iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect::<Vec<u64>>()
    };
    assert_eq!(run(false), run(true));
}
