//! HDF5 files (cargo feature `hdf5`; crate `hdf5-metno`, links the system libhdf5).
//!
//! # Snapshots (`export hdf5 FILE [append] [every N]`)
//! Each snapshot is a group `/snapshots/NNNNNN` (NNNNNN = 0, 1, ... in writing order) with
//! attributes `time` [s] and `step`, and three groups of datasets, each dataset with a `units`
//! attribute (`1` for dimensionless, `-` for indices):
//!
//! - `balls`: `id`, `group`, `position` (n×3) [m], `radius` [m], `mass` [kg], `velocity`
//!   (n×3) [m/s], `spin` (n×3) [rad/s], `force` (n×3) [N, resultant of the last step],
//!   `mean_stress` [Pa, compression positive]. The group's `group_names` attribute lists the
//!   group names, comma-separated, in index order.
//! - `contacts`: one row per touching contact: `ball1` (id), `ball2` (id, or −1 − wall index),
//!   `point` (m×3) [m], `normal` (m×3, from the other body to ball1) [1], `overlap` [m],
//!   `force_normal` [N], `force_shear` (m×3) [N].
//! - `walls`: `name`, `point` [m], `normal` [1], `velocity` [m/s], `force` [N],
//!   `normal_stress` [Pa].
//!
//! Without `append` the file is replaced atomically by a file holding one snapshot; with
//! `append` the snapshot is added to the file (created if missing), which makes a time series.
//!
//! # Save files (`model save FILE.h5`)
//! The root holds the dataset `ballast_save`: the bytes of the default save format
//! ([`super::save`]: header with version and checksums, then the serde payload), so restoring
//! from HDF5 is as exact and as well checked as from the default format; attributes
//! `format_version`, `ballast_version`, `time` [s], `step`; and a group `snapshot` laid out as
//! one snapshot above, for reading the saved state with HDF5 tools. The write is atomic.

use super::fields::ball_stress_with;
use super::save::{self, SaveFile, SessionState};
use super::{replace_atomic, ReplaceError};
use super::{IoError, IoResult};
use crate::core::world::Other;
use crate::core::{Vec3, World};
use ::hdf5 as h5;
use h5::types::VarLenUnicode;
use std::path::Path;

/// Name of the dataset that holds a save file's bytes.
pub const SAVE_DATASET: &str = "ballast_save";

fn h5err(path: &Path, e: h5::Error) -> IoError {
    IoError::Format {
        path: path.to_path_buf(),
        message: format!("HDF5: {e}"),
    }
}

fn text(s: &str) -> h5::Result<VarLenUnicode> {
    s.parse::<VarLenUnicode>()
        .map_err(|e| h5::Error::from(format!("string '{s}': {e}").as_str()))
}

fn attr_str(loc: &h5::Location, name: &str, v: &str) -> h5::Result<()> {
    loc.new_attr::<VarLenUnicode>()
        .create(name)?
        .write_scalar(&text(v)?)
}

fn attr_f64(loc: &h5::Location, name: &str, v: f64) -> h5::Result<()> {
    loc.new_attr::<f64>().create(name)?.write_scalar(&v)
}

fn attr_u64(loc: &h5::Location, name: &str, v: u64) -> h5::Result<()> {
    loc.new_attr::<u64>().create(name)?.write_scalar(&v)
}

/// A 1-D dataset with a `units` attribute.
fn column<T: h5::H5Type>(g: &h5::Group, name: &str, data: &[T], units: &str) -> h5::Result<()> {
    let ds = g.new_dataset::<T>().shape([data.len()]).create(name)?;
    if !data.is_empty() {
        ds.write_raw(data)?;
    }
    attr_str(&ds, "units", units)
}

/// An n×3 dataset of vectors with a `units` attribute.
fn vectors(g: &h5::Group, name: &str, data: &[Vec3], units: &str) -> h5::Result<()> {
    let flat: Vec<f64> = data.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
    let ds = g.new_dataset::<f64>().shape([data.len(), 3]).create(name)?;
    if !flat.is_empty() {
        ds.write_raw(flat.as_slice())?;
    }
    attr_str(&ds, "units", units)
}

/// Write one snapshot of `world` into the (new, empty) group `g`.
fn write_snapshot(g: &h5::Group, world: &World) -> h5::Result<()> {
    attr_f64(g, "time", world.time())?;
    attr_u64(g, "step", world.step_count())?;
    attr_str(g, "time_units", "s")?;
    let b = world.balls();
    let contacts = world.contacts();

    let bg = g.create_group("balls")?;
    attr_str(&bg, "group_names", &world.groups().join(","))?;
    column(&bg, "id", &b.id, "-")?;
    column(&bg, "group", &b.group, "-")?;
    vectors(&bg, "position", &b.pos, "m")?;
    column(&bg, "radius", &b.radius, "m")?;
    column(&bg, "mass", &b.mass, "kg")?;
    vectors(&bg, "velocity", &b.vel, "m/s")?;
    vectors(&bg, "spin", &b.spin, "rad/s")?;
    vectors(&bg, "force", &b.force, "N")?;
    column(
        &bg,
        "mean_stress",
        &ball_stress_with(world, &contacts),
        "Pa",
    )?;

    let cg = g.create_group("contacts")?;
    let id1: Vec<i64> = contacts.iter().map(|c| b.id[c.ball1] as i64).collect();
    let id2: Vec<i64> = contacts
        .iter()
        .map(|c| match c.other {
            Other::Ball(j) => b.id[j] as i64,
            Other::Wall(w) => -1 - w as i64,
        })
        .collect();
    column(&cg, "ball1", &id1, "-")?;
    column(&cg, "ball2", &id2, "-")?;
    vectors(
        &cg,
        "point",
        &contacts.iter().map(|c| c.point).collect::<Vec<_>>(),
        "m",
    )?;
    vectors(
        &cg,
        "normal",
        &contacts.iter().map(|c| c.normal).collect::<Vec<_>>(),
        "1",
    )?;
    column(
        &cg,
        "overlap",
        &contacts.iter().map(|c| c.overlap).collect::<Vec<_>>(),
        "m",
    )?;
    column(
        &cg,
        "force_normal",
        &contacts.iter().map(|c| c.force_normal).collect::<Vec<_>>(),
        "N",
    )?;
    vectors(
        &cg,
        "force_shear",
        &contacts.iter().map(|c| c.force_shear).collect::<Vec<_>>(),
        "N",
    )?;

    let wg = g.create_group("walls")?;
    let names = world
        .walls()
        .iter()
        .map(|w| text(&w.name))
        .collect::<h5::Result<Vec<_>>>()?;
    column(&wg, "name", &names, "-")?;
    vectors(
        &wg,
        "point",
        &world.walls().iter().map(|w| w.point).collect::<Vec<_>>(),
        "m",
    )?;
    vectors(
        &wg,
        "normal",
        &world.walls().iter().map(|w| w.normal).collect::<Vec<_>>(),
        "1",
    )?;
    vectors(
        &wg,
        "velocity",
        &world.walls().iter().map(|w| w.vel).collect::<Vec<_>>(),
        "m/s",
    )?;
    vectors(
        &wg,
        "force",
        &world.walls().iter().map(|w| w.force).collect::<Vec<_>>(),
        "N",
    )?;
    let stress: Vec<f64> = (0..world.walls().len())
        .map(|w| world.wall_stress(w).unwrap_or(f64::NAN))
        .collect();
    column(&wg, "normal_stress", &stress, "Pa")?;
    Ok(())
}

/// Add a snapshot group to the open file `f`; returns its index.
fn add_snapshot(f: &h5::File, world: &World) -> h5::Result<usize> {
    let snaps = if f.link_exists("snapshots") {
        f.group("snapshots")?
    } else {
        f.create_group("snapshots")?
    };
    let k = snaps.len() as usize;
    write_snapshot(&snaps.create_group(&format!("{k:06}"))?, world)?;
    Ok(k)
}

fn commit_err(path: &Path, e: ReplaceError<IoError>) -> IoError {
    match e {
        ReplaceError::Fill(e) => e,
        ReplaceError::Commit(e) => IoError::os(path, e),
    }
}

/// Write a snapshot of `world` to `path`: a new file holding it (atomically replacing any old
/// one), or with `append` one more snapshot in the file. Returns the snapshot's index.
pub fn export(world: &World, path: &Path, append: bool) -> IoResult<usize> {
    if append && path.exists() {
        let f = h5::File::open_rw(path).map_err(|e| h5err(path, e))?;
        let k = add_snapshot(&f, world).map_err(|e| h5err(path, e))?;
        f.close().map_err(|e| h5err(path, e))?;
        return Ok(k);
    }
    let mut k = 0;
    replace_atomic(path, |tmp| {
        let f = h5::File::create(tmp).map_err(|e| h5err(path, e))?;
        attr_str(&f, "format", "ballast snapshots").map_err(|e| h5err(path, e))?;
        k = add_snapshot(&f, world).map_err(|e| h5err(path, e))?;
        f.close().map_err(|e| h5err(path, e))
    })
    .map_err(|e| commit_err(path, e))?;
    Ok(k)
}

/// Save the model and session to `path` as HDF5, atomically.
pub fn save(path: &Path, world: &World, session: &SessionState) -> IoResult<()> {
    let bytes = save::encode(world, session).map_err(|e| match e {
        IoError::Format { message, .. } => IoError::Format {
            path: path.to_path_buf(),
            message,
        },
        e => e,
    })?;
    replace_atomic(path, |tmp| {
        let fill = || -> h5::Result<()> {
            let f = h5::File::create(tmp)?;
            attr_str(&f, "format", "ballast save")?;
            attr_u64(&f, "format_version", save::FORMAT_VERSION as u64)?;
            attr_str(&f, "ballast_version", env!("CARGO_PKG_VERSION"))?;
            attr_f64(&f, "time", world.time())?;
            attr_u64(&f, "step", world.step_count())?;
            let ds = f
                .new_dataset::<u8>()
                .shape([bytes.len()])
                .create(SAVE_DATASET)?;
            ds.write_raw(bytes.as_slice())?;
            attr_str(
                &ds,
                "content",
                "the ballast save format (header, version, CRC-32, serde payload)",
            )?;
            write_snapshot(&f.create_group("snapshot")?, world)?;
            f.close()
        };
        fill().map_err(|e| h5err(path, e))
    })
    .map_err(|e| commit_err(path, e))
}

/// Read and check an HDF5 save file. Nothing in memory changes: the caller swaps the returned
/// world in only on success.
pub fn load(path: &Path) -> IoResult<SaveFile> {
    // The OS error (a missing file, no permission) says more than HDF5's.
    std::fs::File::open(path).map_err(|e| IoError::os(path, e))?;
    let f = h5::File::open(path).map_err(|e| IoError::Format {
        path: path.to_path_buf(),
        message: format!("not a readable HDF5 file (truncated or damaged?): {e}"),
    })?;
    if !f.link_exists(SAVE_DATASET) {
        return Err(IoError::NotASave {
            path: path.to_path_buf(),
        });
    }
    let bytes: Vec<u8> = f
        .dataset(SAVE_DATASET)
        .and_then(|d| d.read_raw::<u8>())
        .map_err(|e| IoError::Format {
            path: path.to_path_buf(),
            message: format!("corrupt HDF5 save file: {e}"),
        })?;
    save::decode(&bytes, path)
}
