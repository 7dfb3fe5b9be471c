//! The web view in a real browser: headless Chromium (software GL) opens the page `export
//! html` writes and the live view's server, and the tests check what a person would see: the
//! balls drawn where the model has them, the colour bar's range and unit, the message of a
//! browser without WebGL, the live page's step counter following `model cycle`, and its stop
//! button interrupting the cycle.
//!
//! Chromium is found at `$CHROMIUM` or `/usr/bin/chromium` (Debian's `chromium` package).
//! Without it these tests say so and skip, unless `BALLAST_REQUIRE_BROWSER=1` (set by CI, which
//! installs Chromium first) makes them fail.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> Option<PathBuf> {
    let p = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if p.exists() {
        return Some(p);
    }
    if std::env::var("BALLAST_REQUIRE_BROWSER").is_ok_and(|v| v == "1") {
        panic!(
            "no Chromium at {} (apt-get install chromium, or set CHROMIUM), and BALLAST_REQUIRE_BROWSER=1",
            p.display()
        );
    }
    eprintln!(
        "skipped: no Chromium at {} (apt-get install chromium to run the browser tests; CI sets BALLAST_REQUIRE_BROWSER=1)",
        p.display()
    );
    None
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-view-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn ballast(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the binary runs")
}

/// Run headless Chromium on `url` with `extra` arguments; returns stdout.
fn browse(chrome: &Path, dir: &Path, url: &str, extra: &[&str]) -> String {
    let profile = dir.join(format!("profile-{}", extra.len()));
    let mut args: Vec<String> = [
        "--headless",
        "--no-sandbox",
        "--use-gl=angle",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--hide-scrollbars",
        "--window-size=800,600",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(format!("--user-data-dir={}", profile.display()));
    args.extend(extra.iter().map(|s| s.to_string()));
    args.push(url.to_string());
    let out = Command::new(chrome)
        .args(&args)
        .current_dir(dir)
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn file_url(p: &Path) -> String {
    format!("file://{}", p.canonicalize().unwrap().display())
}

/// Three balls on the x axis, radii 0.1, 0.2, 0.3 m, in a bounded 2 m cube.
const THREE: &str = "model domain extent -1 1 -1 1 -1 1\n\
    ball create position (-0.6,0,0) radius 0.1\n\
    ball create position (0,0,0) radius 0.2\n\
    ball create position (0.6,0,0) radius 0.3\n\
    export html three.html color-by radius\n";

fn decode_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px: Vec<u8> = buf[..info.buffer_size()]
        .chunks(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, px)
}

/// Centroid and equivalent radius of the pixels that are a shade (0.4 to 1 times) of `c`.
fn blob(w: u32, h: u32, px: &[u8], c: [u8; 3], region: (u32, u32, u32, u32)) -> (f64, f64, f64) {
    let cf = [c[0] as f64, c[1] as f64, c[2] as f64];
    let cc = cf.iter().map(|v| v * v).sum::<f64>();
    let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for y in region.1..region.3.min(h) {
        for x in region.0..region.2.min(w) {
            let k = 3 * (y * w + x) as usize;
            let p = [px[k] as f64, px[k + 1] as f64, px[k + 2] as f64];
            let s = (p[0] * cf[0] + p[1] * cf[1] + p[2] * cf[2]) / cc;
            let err = (0..3)
                .map(|i| (p[i] - s * cf[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if (0.4..=1.05).contains(&s) && err < 12.0 {
                n += 1.0;
                sx += x as f64;
                sy += y as f64;
            }
        }
    }
    assert!(n > 0.0, "no pixel of colour {c:?}");
    (sx / n, sy / n, (n / std::f64::consts::PI).sqrt())
}

#[test]
fn exported_page_draws_the_balls_where_the_model_has_them() {
    let Some(chrome) = chromium() else { return };
    let d = tmp("three");
    std::fs::write(d.join("three.dem"), THREE).unwrap();
    let o = ballast(&["run", "three.dem"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let shot = d.join("shot.png");
    browse(
        &chrome,
        &d,
        &(file_url(&d.join("three.html")) + "#ortho"),
        &[&format!("--screenshot={}", shot.display())],
    );
    let (w, h, px) = decode_png(&shot);
    assert_eq!((w, h), (800, 600));
    // The orthographic front view (x right, z up) fits the scene's bounding sphere, of radius
    // R = √3 m (the domain's half diagonal), into the height: the camera stands at
    // 1.02 R / sin(fov/2) and sees tan(fov/2) of that above and below the centre (fov 0.6).
    let fov: f64 = 0.6;
    let half_height = 3f64.sqrt() * 1.02 / (fov / 2.0).sin() * (fov / 2.0).tan();
    let ppm = 300.0 / half_height;
    // Viridis at the bottom, middle and top of the radius scale (0.1 to 0.3 m).
    let colours = [0.0, 0.5, 1.0].map(|t| {
        let c = ballast::plot::colormap::Colormap::Viridis.at(t);
        [c.0, c.1, c.2]
    });
    for (k, (c, (x, r))) in colours
        .iter()
        .zip([(-0.6, 0.1), (0.0, 0.2), (0.6, 0.3)])
        .enumerate()
    {
        // Below the control panel; the colour bar is at the right edge.
        let (cx, cy, rr) = blob(w, h, &px, *c, (0, 170, 660, 600));
        let (ex, ey, er) = (400.0 + x * ppm, 300.0, r * ppm);
        assert!(
            (cx - ex).abs() < 3.0 && (cy - ey).abs() < 3.0,
            "ball {k}: centre at ({cx:.1}, {cy:.1}) px, expected ({ex:.1}, {ey:.1})"
        );
        // The rim is darker than 0.4 of the colour for the yellow ball only; 12 % covers it.
        assert!(
            (rr - er).abs() < 0.12 * er,
            "ball {k}: radius {rr:.1} px, expected {er:.1}"
        );
    }
}

#[test]
fn colour_bar_shows_the_fields_range_with_its_unit_and_no_webgl_gives_a_message() {
    let Some(chrome) = chromium() else { return };
    let d = tmp("bar");
    std::fs::write(d.join("three.dem"), THREE).unwrap();
    assert!(ballast(&["run", "three.dem"], &d).status.success());
    let url = file_url(&d.join("three.html"));
    let dom = browse(&chrome, &d, &url, &["--dump-dom"]);
    assert!(
        dom.contains("id=\"bar-title\">radius (mm)<"),
        "bar title: {}",
        &dom[..dom.len().min(3000)]
    );
    // The ticks of 0.1 to 0.3 m in mm, the ends included, at the bar's bottom and top.
    assert!(dom.contains("top: 100%;\">100<"), "low tick");
    assert!(dom.contains("top: 0%;\">300<"), "high tick");
    assert!(dom.contains("data-webgl=\"2\""), "WebGL2 drew the page");
    assert!(dom.contains("step 0, t = 0 s, 3 balls"));
    let dom = browse(&chrome, &d, &url, &["--disable-3d-apis", "--dump-dom"]);
    assert!(
        dom.contains("data-webgl=\"none\""),
        "the page knows it has no WebGL"
    );
    assert!(
        dom.contains("id=\"nogl\" class=\"panel\" style=\"display: block;\""),
        "the message is shown"
    );
    assert!(dom.contains("needs WebGL2"));
    assert!(
        dom.contains("id=\"bar-title\">radius (mm)<"),
        "the colour bar is still there"
    );
    // Another per-ball field: masses 1000 kg/m³ · 4/3 π r³ = 4.19, 33.5 and 113.1 kg, a bar
    // over that range in kg with round ticks inside it (20 ... 100).
    let mass = THREE.replace(
        "export html three.html color-by radius",
        "ball attribute density 1000\nexport html mass.html color-by mass",
    );
    std::fs::write(d.join("mass.dem"), mass).unwrap();
    assert!(ballast(&["run", "mass.dem"], &d).status.success());
    let dom = browse(
        &chrome,
        &d,
        &file_url(&d.join("mass.html")),
        &["--dump-dom"],
    );
    assert!(
        dom.contains("id=\"bar-title\">mass (kg)<"),
        "mass bar title"
    );
    // A tick at v sits at (1 − (v − lo)/(hi − lo)) of the bar's height from its top.
    let (lo, hi) = (
        4000.0 / 3.0 * std::f64::consts::PI * 1e-3,
        4000.0 / 3.0 * std::f64::consts::PI * 27e-3,
    );
    for v in [20.0, 100.0] {
        let top = 100.0 * (1.0 - (v - lo) / (hi - lo));
        let tick = format!("top: {top:.2}%;\">{v}<");
        assert!(dom.contains(&tick), "tick {tick} missing");
    }
    assert!(!dom.contains(">120<"), "no tick beyond the largest mass");
}

/// Spawn `ballast run FILE [--view 0]` and read the page's address from its first line.
// The child goes back to the caller, which stops it and waits for it.
#[allow(clippy::zombie_processes)]
fn spawn_live(dir: &Path, args: &[&str]) -> (Child, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            out.read_line(&mut line).unwrap() > 0,
            "ballast ended before printing the view's address"
        );
        if let Some(at) = line.find("http://127.0.0.1:") {
            let url = line[at..].split_whitespace().next().unwrap().to_string();
            // Keep draining stdout so the child never blocks on a full pipe.
            std::thread::spawn(move || {
                let _ = std::io::copy(&mut out, &mut std::io::sink());
            });
            return (child, url);
        }
    }
}

/// A plain HTTP/1.0 request to the live server; returns the body.
fn http(url: &str, method: &str, path: &str) -> String {
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    let mut s = TcpStream::connect(host).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(
        s,
        "{method} {path} HTTP/1.0\r\nHost: {host}\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    let mut r = String::new();
    s.read_to_string(&mut r).unwrap();
    assert!(
        r.starts_with("HTTP/1.1 200") || r.starts_with("HTTP/1.0 200"),
        "{method} {path}: {r}"
    );
    r.split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default()
}

fn status_step(body: &str) -> u64 {
    let Some(at) = body.find("\"step\":").map(|a| a + 7) else {
        return 0;
    };
    body[at..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// A pack settling under gravity for far longer than a test lasts.
const SETTLE: &str = "model domain extent -1 1 -1 1 -1 1\n\
    model gravity (0,0,-9.81)\n\
    ball generate number 200 radius 0.03 0.05 box -0.8 0.8 -0.8 0.8 -0.8 0.8\n\
    ball attribute density 2600 damp 0.3\n\
    contact model linear kn 1e5 ks 1e5 friction 0.5\n\
    wall create name floor position (0,0,-1) normal (0,0,1)\n\
    history add name ke every 20 kinetic-energy\n";

fn wait_interrupted(mut child: Child, limit: Duration) -> String {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            assert_eq!(st.code(), Some(1), "an interrupted run exits with 1: {err}");
            return err;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("the cycle did not stop within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn live_page_follows_the_cycle_and_its_stop_button_interrupts_it() {
    let Some(chrome) = chromium() else { return };
    let d = tmp("live");
    std::fs::write(
        d.join("live.dem"),
        format!("{SETTLE}model cycle 100000000\n"),
    )
    .unwrap();
    let (child, url) = spawn_live(&d, &["run", "live.dem", "--view", "0"]);
    // The step counter the server reports advances while the model cycles.
    let t0 = Instant::now();
    let mut steps = vec![];
    while steps.len() < 2 || steps[steps.len() - 1] == steps[0] {
        let st = http(&url, "GET", "/status");
        if st.contains("\"running\":true") {
            steps.push(status_step(&st));
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the status never advanced: {steps:?}"
        );
        std::thread::sleep(Duration::from_millis(300));
    }
    assert!(steps.windows(2).all(|w| w[1] >= w[0]), "{steps:?}");
    // The page shows it and, with the test hook `#test-stop`, clicks its stop button once it
    // has seen the model cycling.
    let dom = browse(
        &chrome,
        &d,
        &format!("{url}#test-stop"),
        &["--virtual-time-budget=4000", "--dump-dom"],
    );
    assert!(
        dom.contains("data-stop=\"sent\""),
        "the stop button was pressed"
    );
    let at = dom.find("data-step=\"").expect("the page shows the step") + 11;
    let page_step: u64 = dom[at..].split('"').next().unwrap().parse().unwrap();
    assert!(page_step > 0, "the page's step counter is {page_step}");
    let err = wait_interrupted(child, Duration::from_secs(10));
    assert!(
        err.contains("interrupted (the live view's stop button) at step")
            && err.contains("the model is intact"),
        "{err}"
    );
}

#[test]
fn view_start_in_a_command_file_serves_and_stop_endpoint_interrupts() {
    let d = tmp("start");
    // No browser here: the endpoints as the page uses them.
    std::fs::write(
        d.join("start.dem"),
        format!("{SETTLE}view start port 0 interval 0.1\nmodel cycle 100000000\n"),
    )
    .unwrap();
    let (child, url) = spawn_live(&d, &["run", "start.dem"]);
    let page = http(&url, "GET", "/");
    assert!(
        page.contains("<canvas id=\"gl\">") && page.contains("\"live\":true"),
        "the page is served"
    );
    let t0 = Instant::now();
    loop {
        let st = http(&url, "GET", "/status");
        if status_step(&st) > 0 && st.contains("\"name\":\"ke\"") {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no snapshot of the cycle: {st}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let frame = http(&url, "GET", "/frame");
    assert!(frame.contains("\"n\":200"), "the frame has the 200 balls");
    http(&url, "POST", "/stop");
    let err = wait_interrupted(child, Duration::from_secs(10));
    assert!(
        err.contains("interrupted (the live view's stop button) at step"),
        "{err}"
    );
}

/// Each frame draws only the balls its view can show: in a loose pack of 3,000 balls, the
/// pictures with and without the hidden balls are the same, pixel for pixel, in the front, 3D,
/// orthographic, sliced and close views, exact and moving, and fewer balls are drawn.
#[test]
fn hidden_balls_are_left_out_without_changing_the_picture() {
    let Some(chrome) = chromium() else { return };
    let d = tmp("cull");
    // Solid fraction about 0.2: balls of 1 mm radius in a box 20 diameters across.
    std::fs::write(
        d.join("pack.dem"),
        "model seed 3\nmodel domain extent 0 0.04 0 0.04 0 0.04\n\
         ball generate number 3000 radius 0.0009 0.0011 box 0 0.04 0 0.04 0 0.04\n\
         export html pack.html color-by position-z\n",
    )
    .unwrap();
    let o = ballast(&["run", "pack.dem"], &d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let dom = browse(
        &chrome,
        &d,
        &(file_url(&d.join("pack.html")) + "#cullcheck"),
        &["--dump-dom"],
    );
    let check = dom
        .split("id=\"cull-check\">")
        .nth(1)
        .and_then(|s| s.split('<').next())
        .unwrap_or_else(|| panic!("no check result: {}", &dom[..dom.len().min(3000)]));
    let views: Vec<&str> = check.split("; ").collect();
    assert_eq!(views.len(), 5, "{check}");
    for v in &views {
        assert!(!v.contains("differs"), "a picture changed: {check}");
        assert_eq!(v.matches("same").count(), 2, "{check}");
    }
    // "xz still same K/3000 moving same M/3000": the exact front view draws under 90 % of the
    // balls (the pack is loose: one sees deep into it), a moving one under half.
    let w: Vec<&str> = views[0].split_whitespace().collect();
    let drawn = |s: &str| -> f64 {
        let (k, n) = s.split_once('/').unwrap();
        k.parse::<f64>().unwrap() / n.parse::<f64>().unwrap()
    };
    assert!(
        drawn(w[3]) < 0.9,
        "exact front view draws {}: {check}",
        w[3]
    );
    assert!(
        drawn(w[6]) < 0.5,
        "moving front view draws {}: {check}",
        w[6]
    );
}
