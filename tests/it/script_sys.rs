//! The Rhai functions beyond the model (files, JSON, jobs, the x–y chart): sandboxed unless
//! `--allow-files` / `--allow-jobs` allow them, refused with an error that names the flag.

use ballast::script::{Session, SessionOptions};
use std::path::PathBuf;
use std::process::Command;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-sys-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn session(allow_files: bool, allow_jobs: bool) -> Session {
    Session::new(SessionOptions {
        capture: true,
        allow_files,
        allow_jobs,
        ..Default::default()
    })
}

#[test]
fn changing_files_needs_allow_files() {
    let d = tmp("refused");
    let f = d.join("a.txt");
    let mut s = session(false, false);
    for (call, name) in [
        (
            format!("write_text({:?}, \"x\");", f.display().to_string()),
            "write_text",
        ),
        (
            format!("append_text({:?}, \"x\");", f.display().to_string()),
            "append_text",
        ),
        (
            format!("make_dir({:?});", d.join("sub").display().to_string()),
            "make_dir",
        ),
        (
            format!("copy_file({:?}, {:?});", file!(), f.display().to_string()),
            "copy_file",
        ),
    ] {
        let e = s.run_rhai("t.rhai", &call).unwrap_err().to_string();
        assert!(e.starts_with("t.rhai:1:"), "{call}: {e}");
        assert!(
            e.contains(&format!("{name}: changing files from a script is off"))
                && e.contains("--allow-files"),
            "{call}: {e}"
        );
    }
    assert!(
        !f.exists() && !d.join("sub").exists(),
        "nothing was written"
    );
    // Reading stays allowed.
    std::fs::write(&f, "kept").unwrap();
    let v = s
        .run_rhai(
            "t.rhai",
            &format!("read_text({:?})", f.display().to_string()),
        )
        .unwrap();
    assert_eq!(v.to_string(), "kept");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn allowed_file_functions_write_read_copy_and_parse() {
    let d = tmp("allowed");
    let mut s = session(true, false);
    let (a, b) = (d.join("x/a.json"), d.join("y/b.json"));
    let code = format!(
        "write_text({a:?}, #{{k: 1.5, n: \"z\"}}.to_json());\n\
         append_text({a:?}, \"\");\n\
         copy_file({a:?}, {b:?});\n\
         make_dir({m:?});\n\
         let m = parse_json(read_text({b:?}));\n\
         m.k * 2.0",
        a = a.display().to_string(),
        b = b.display().to_string(),
        m = d.join("m/n").display().to_string()
    );
    let v = s.run_rhai("t.rhai", &code).unwrap();
    assert_eq!(v.as_float().unwrap(), 3.0);
    assert!(d.join("m/n").is_dir());
    assert_eq!(
        std::fs::read_to_string(&a).unwrap(),
        std::fs::read_to_string(&b).unwrap()
    );
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn run_jobs_needs_allow_jobs() {
    let mut s = session(true, false);
    let e = s
        .run_rhai("t.rhai", "run_jobs([#{args: [\"--version\"]}], 1);")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("run_jobs: starting processes from a script is off")
            && e.contains("--allow-jobs"),
        "{e}"
    );
}

#[test]
fn plot_xy_draws_the_chart_at_its_size_and_checks_the_series() {
    let d = tmp("xy");
    let f = d.join("c/xy.png");
    let mut s = session(false, false);
    let _ = s.run_rhai(
        "t.rhai",
        &format!(
            "plot_xy({:?}, #{{title: \"t\", width: 640, height: 400, series: [#{{name: \"a\", x: [1, 2, 3], y: [1.0, 4.0, 9.0], lo: [0.5, 3.5, 8.0], hi: [1.5, 4.5, 10.0]}}]}});",
            f.display().to_string()
        ),
    )
    .unwrap();
    let png = std::fs::read(&f).unwrap();
    // The PNG header's IHDR: width and height, big-endian, at bytes 16..24.
    let w = u32::from_be_bytes(png[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(png[20..24].try_into().unwrap());
    assert_eq!((w, h), (640, 400));
    let e = s
        .run_rhai(
            "t.rhai",
            &format!(
                "plot_xy({:?}, #{{series: [#{{name: \"a\", x: [1, 2], y: [1, 2, 3]}}]}});",
                d.join("bad.png").display().to_string()
            ),
        )
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plot_xy: series 'a' has 2 x and 3 y values"),
        "{e}"
    );
    assert!(!d.join("bad.png").exists());
    std::fs::remove_dir_all(&d).ok();
}

/// `ballast run` refuses a script's write without `--allow-files`, saying where and which flag;
/// with the flag the file is written.
#[test]
fn ballast_run_takes_allow_files() {
    let d = tmp("cli");
    std::fs::write(
        d.join("w.rhai"),
        "let x = 1;\nwrite_text(\"out.txt\", \"hi\");\n",
    )
    .unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_ballast"))
            .args(args)
            .current_dir(&d)
            .output()
            .unwrap()
    };
    let o = run(&["run", "w.rhai"]);
    let err = String::from_utf8_lossy(&o.stderr);
    // A script error: exit code 2.
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("w.rhai:2:1:") && err.contains("ballast run --allow-files FILE"),
        "{err}"
    );
    assert!(!d.join("out.txt").exists());
    let o = run(&["run", "--allow-files", "w.rhai"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(d.join("out.txt")).unwrap(), "hi");
    let o = run(&["run", "--allow-files=yes", "w.rhai"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--allow-files takes no value"));
    std::fs::remove_dir_all(&d).ok();
}
