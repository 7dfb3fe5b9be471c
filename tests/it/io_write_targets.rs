//! Output paths that are not plain files: a symlink is followed (the link stays, its target
//! gets the bytes), a device or FIFO is written in place and its errors are reported.
#![cfg(unix)]

use ballast::io::write_atomic;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-write-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn symlink_is_followed_and_kept() {
    let d = tmpdir("link");
    std::fs::create_dir(d.join("real")).unwrap();
    std::fs::write(d.join("real/out.csv"), "old").unwrap();
    std::os::unix::fs::symlink("real/out.csv", d.join("out.csv")).unwrap();
    write_atomic(&d.join("out.csv"), b"new bytes").unwrap();
    assert!(
        std::fs::symlink_metadata(d.join("out.csv"))
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link was replaced"
    );
    assert_eq!(std::fs::read(d.join("real/out.csv")).unwrap(), b"new bytes");
    // The temporary file went beside the target and is gone.
    assert_eq!(entries(&d.join("real")), ["out.csv"]);
    assert_eq!(entries(&d), ["out.csv", "real"]);
    // A chain of links ends at the same file.
    std::os::unix::fs::symlink(d.join("out.csv"), d.join("chain")).unwrap();
    write_atomic(&d.join("chain"), b"third").unwrap();
    assert_eq!(std::fs::read(d.join("real/out.csv")).unwrap(), b"third");
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn dangling_symlink_creates_its_target() {
    let d = tmpdir("dangling");
    std::fs::create_dir(d.join("real")).unwrap();
    std::os::unix::fs::symlink("real/new.sav", d.join("m.sav")).unwrap();
    write_atomic(&d.join("m.sav"), b"abc").unwrap();
    assert!(std::fs::symlink_metadata(d.join("m.sav"))
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(d.join("real/new.sav")).unwrap(), b"abc");
    assert_eq!(std::fs::read(d.join("m.sav")).unwrap(), b"abc");
    // A loop of links is an error naming the file, not a hang.
    std::os::unix::fs::symlink("b", d.join("a")).unwrap();
    std::os::unix::fs::symlink("a", d.join("b")).unwrap();
    let e = write_atomic(&d.join("a"), b"x").unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: ", d.join("a").display())) && e.contains("symbolic links"),
        "{e}"
    );
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn devices_are_written_in_place() {
    // /dev/null stays a device and swallows the bytes.
    write_atomic(Path::new("/dev/null"), b"discarded").unwrap();
    let kind = std::fs::symlink_metadata("/dev/null").unwrap().file_type();
    assert!(!kind.is_file(), "/dev/null was replaced by a regular file");
    // /dev/full reports the full disk, naming the file.
    let e = write_atomic(Path::new("/dev/full"), b"lost")
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/dev/full: No space left on device"), "{e}");
    // A directory is refused, not renamed over.
    let d = tmpdir("dir");
    std::fs::create_dir(d.join("sub")).unwrap();
    let e = write_atomic(&d.join("sub"), b"x").unwrap_err().to_string();
    assert!(e.ends_with("sub: is a directory"), "{e}");
    std::fs::remove_dir_all(d).unwrap();
}

#[test]
fn fifo_is_written_in_place() {
    let d = tmpdir("fifo");
    let fifo = d.join("pipe");
    let st = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(st.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    write_atomic(&fifo, b"through the pipe").unwrap();
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    assert!(
        !std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_file(),
        "the FIFO was replaced"
    );
    assert_eq!(entries(&d), ["pipe"]);
    std::fs::remove_dir_all(d).unwrap();
}

/// The commands report the error with the file name and exit 1; nothing is replaced.
#[test]
fn commands_report_a_full_device() {
    let d = tmpdir("cmd");
    std::fs::write(
        d.join("full.dem"),
        "model new\nball create position (0,0,0) radius 0.1\nhistory add name ke kinetic_energy\nmodel cycle 2\nmodel save \"/dev/null\"\nhistory export \"/dev/null\"\nhistory export \"/dev/full\"\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .arg("run")
        .arg("full.dem")
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.starts_with("full.dem:7:"), "{err}");
    assert!(err.contains("/dev/full: No space left on device"), "{err}");
    std::fs::write(d.join("save.dem"), "model new\nmodel save \"/dev/full\"\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .arg("run")
        .arg("save.dem")
        .current_dir(&d)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("/dev/full: No space left on device"), "{err}");
    assert!(!std::fs::symlink_metadata("/dev/full")
        .unwrap()
        .file_type()
        .is_file());
    std::fs::remove_dir_all(d).unwrap();
}
