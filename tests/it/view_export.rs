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
    let b = m.world.balls();
    let pos = f32s(&arrays(&page, "pos")[0]);
    let ids: Vec<u32> = arrays(&page, "ids")[0]
        .chunks(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(ids, *b.id);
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
    assert!(
        matches!(&e, ballast::cli::CliError::Usage(m) if m.contains("--view") && m.contains("0 to 65535")),
        "{e}"
    );
    assert_eq!(e.exit_code(), 2);
    assert_eq!(parse_run_args(&args(&["case.dem"])).unwrap().view, None);
}

/// `GET PATH` from the live view at `addr`: the body.
fn get(addr: std::net::SocketAddr, path: &str) -> String {
    use std::io::{Read, Write};
    let mut c = std::net::TcpStream::connect(addr).unwrap();
    write!(c, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut r = String::new();
    c.read_to_string(&mut r).unwrap();
    r.split_once("\r\n\r\n")
        .map(|x| x.1.to_string())
        .unwrap_or(r)
}

/// The bits of every ball's position, velocity, spin and force.
fn state_bits(s: &Session) -> Vec<u64> {
    let m = s.model();
    let b = m.world.balls();
    [&b.pos, &b.vel, &b.spin, &b.force]
        .iter()
        .flat_map(|v| v.iter())
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
        .collect()
}

/// Three cycles of 100 steps, with a live view whose snapshots a page takes between them
/// (`GET /status`), or without a view. Returns the state's bits and the session.
fn three_cycles(view: bool) -> (Vec<u64>, Session) {
    let mut s = session();
    ok(&mut s, PACK);
    if view {
        ok(
            &mut s,
            "view start port 0 interval 0 every 7 color-by stress forces",
        );
    }
    for _ in 0..3 {
        if let Some(l) = &s.model().live {
            assert!(get(l.addr(), "/status").contains("\"version\":"));
        }
        ok(&mut s, "model cycle 100");
    }
    (state_bits(&s), s)
}

#[test]
fn the_live_view_leaves_the_results_bit_identical() {
    let (with, s) = three_cycles(true);
    // The view did copy while cycling: its first snapshot, and at least one a cycle.
    assert!(s.model().live.as_ref().unwrap().stats().copies >= 4);
    assert_eq!(three_cycles(false).0, with);
}

/// A number of the `/stats` JSON.
fn stat(json: &str, key: &str) -> f64 {
    let p = format!("\"{key}\":");
    let r = &json[json.find(&p).unwrap_or_else(|| panic!("{key} in {json}")) + p.len()..];
    r[..r.find([',', '}']).unwrap()].parse().unwrap()
}

#[test]
fn the_live_views_cost_is_counted_on_each_thread() {
    let (_, mut s) = three_cycles(true);
    let live = s.model().live.clone().unwrap();
    let addr = live.addr();
    // One frame sent: the server's sending is counted apart from its encoding.
    assert!(get(addr, "/frame").starts_with("{\"step\":300,"));
    let st = live.stats();
    let j = get(addr, "/stats");
    // Three cycles: each checks at least once after its steps and once at its end.
    assert!(st.checks >= 6, "{st:?}");
    assert!(st.copies >= 4 && st.copies <= st.checks, "{st:?}");
    assert_eq!(stat(&j, "checks") as u64, st.checks);
    assert_eq!(stat(&j, "copies") as u64, st.copies);
    // Times: the copies are part of the view's time, which is part of the cycles' time.
    assert!(st.copy_s > 0.0 && st.copy_s <= st.view_s, "{st:?}");
    assert!(st.view_s < st.cycle_s, "{st:?}");
    assert!(st.share() > 0.0 && st.share() < 1.0);
    assert!((stat(&j, "share") / st.share() - 1.0).abs() < 1e-3, "{j}");
    // The server encoded the snapshots the three polls and the frame request found (one
    // each), and sent one frame; its CPU times are its own (a thread's clock: >= 0).
    assert!(stat(&j, "encoded") as u64 >= 3, "{j}");
    assert_eq!(stat(&j, "sent"), 1.0, "{j}");
    assert!(stat(&j, "encode_cpu_s") >= 0.0 && stat(&j, "send_cpu_s") >= 0.0);
    drop(live);
    let out = ok(&mut s, "view stop");
    assert!(
        out.contains("view cost: stepping thread: ")
            && out.contains(" %)")
            && out.contains("a snapshot encoded"),
        "{out}"
    );
    // The cycle without a view counts nothing and costs nothing.
    ok(&mut s, "model cycle 10");
    assert!(s.model().live.is_none());
}

/// The colour bar of the first frame: (name, unit, si unit, lo, hi) as the page holds them.
fn bar_of(page: &str) -> (String, String, String, f64, f64) {
    let at = page.find("\"bar\":{").expect("a colour bar");
    let b = &page[at..];
    let text = |k: &str| {
        let p = format!("\"{k}\":\"");
        let r = &b[b.find(&p).unwrap() + p.len()..];
        r[..r.find('"').unwrap()].to_string()
    };
    let num = |k: &str| {
        let p = format!("\"{k}\":");
        let r = &b[b.find(&p).unwrap() + p.len()..];
        r[..r.find([',', '}']).unwrap()].parse::<f64>().unwrap()
    };
    (text("name"), text("unit"), text("si"), num("lo"), num("hi"))
}

#[test]
fn any_ball_field_colours_the_page_with_its_range_and_unit() {
    let d = tmp("fields");
    let mut s = session();
    // Three balls in a row along x, each touching the next (overlap 1 mm): coordination 1, 2, 1.
    // Radii 10, 20, 10 mm at density 2500: masses 2500·4/3·π·r³ = 10.47 g and 83.78 g.
    ok(
        &mut s,
        "model domain extent -1 1 -1 1 -1 1\n\
         contact model linear kn 1e5\n\
         ball create position (0,0,0) radius 0.01\n\
         ball create position (0.029,0,0) radius 0.02\n\
         ball create position (0.058,0,0) radius 0.01\n\
         ball attribute density 2500\n\
         ball attribute velocity (0,0,-0.3) range position-x -0.01 0.01\n\
         ball attribute velocity (0,0,0.2) range position-x 0.05 0.07\n\
         model cycle 1\n",
    );
    let page_of = |s: &mut Session, field: &str| {
        let f = d.join(format!("{field}.html"));
        ok(
            s,
            &format!("export html '{}' color-by {field}", f.display()),
        );
        std::fs::read_to_string(&f).unwrap()
    };
    let p = page_of(&mut s, "coordination");
    assert_eq!(f32s(&arrays(&p, "value")[0]), [1.0, 2.0, 1.0]);
    let (name, unit, si, lo, hi) = bar_of(&p);
    assert_eq!(
        (name.as_str(), unit.as_str(), si.as_str()),
        ("contacts", "-", "-")
    );
    assert_eq!((lo, hi), (0.0, 2.0), "a count, from 0");

    let p = page_of(&mut s, "mass");
    let m = |r: f64| 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let v = f32s(&arrays(&p, "value")[0]);
    for (got, r) in v.iter().zip([0.01, 0.02, 0.01]) {
        assert!((*got as f64 / m(r) - 1.0).abs() < 1e-6, "{got} vs {}", m(r));
    }
    let (name, unit, si, lo, hi) = bar_of(&p);
    assert_eq!(
        (name.as_str(), unit.as_str(), si.as_str()),
        ("mass", "g", "kg")
    );
    // Over the values' range, in grams (1e-6 relative: the bar's numbers are printed in full).
    assert!((lo / (m(0.01) * 1e3) - 1.0).abs() < 1e-9, "{lo}");
    assert!((hi / (m(0.02) * 1e3) - 1.0).abs() < 1e-9, "{hi}");

    // A signed component: symmetric about 0 on the two-sided map; 0.3 m/s reads 300 mm/s.
    let p = page_of(&mut s, "vz");
    let (name, unit, si, lo, hi) = bar_of(&p);
    assert_eq!(
        (name.as_str(), unit.as_str(), si.as_str()),
        ("velocity z", "mm/s", "m/s")
    );
    let vz = s.model().world.balls().vel[0].z * 1e3;
    assert!(
        vz < -100.0 && (lo + vz.abs()).abs() < 1e-9 && (hi - vz.abs()).abs() < 1e-9,
        "{lo} {hi} {vz}"
    );

    // The same field through Rhai; a wrong one is refused with the valid names, writing nothing.
    let f = d.join("r.html");
    let _ = s
        .run_rhai(
            "t.rhai",
            &format!(
                "export_html({:?}, #{{color_by: \"coordination\"}});",
                f.display().to_string()
            ),
        )
        .unwrap();
    assert_eq!(bar_of(&std::fs::read_to_string(&f).unwrap()).4, 2.0);
    let bad = d.join("bad.html");
    let e = s
        .run_rhai(
            "t.rhai",
            &format!(
                "export_html({:?}, #{{color_by: \"spinn\"}});",
                bad.display().to_string()
            ),
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown color-by 'spinn'") && e.contains("coordination, radius, mass"),
        "{e}"
    );
    let line = format!("export html '{}' color-by spinn", bad.display());
    let e = s.run_commands("t.dem", &line).unwrap_err().to_string();
    // The column of `spinn` depends on the temporary folder's name.
    let col = line.find("spinn").unwrap() + 1;
    assert!(
        e.starts_with(&format!("t.dem:1:{col}:")) && e.contains("did you mean `spin`?"),
        "{e}"
    );
    for k in ballast::plot::balls::COLOR_BY_NAMES {
        assert!(
            e.contains(&format!(" {k},")) || e.contains(&format!(" {k} ")),
            "{k} missing: {e}"
        );
    }
    assert!(!bad.exists());
    // `help export html` lists every field with its unit.
    let h = ballast::lang::help_text(Some("export html")).unwrap();
    for line in [
        "  spin           rad/s",
        "  coordination   -",
        "  density        kg/m³",
    ] {
        assert!(h.contains(line), "{line} missing from:\n{h}");
    }
}
