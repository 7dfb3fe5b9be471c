//! Pictures: ball fields (stress, velocity, force chains) as PFC users know them,
//! history line charts, fluid-grid maps. PNG or SVG by the file extension, drawn without
//! system fonts or a display (the font is embedded).
//!
//! Everything here is a pure function of the model (and histories): no state, no Rhai.

pub mod axes;
pub mod balls;
pub mod canvas;
pub mod chart;
pub mod colormap;
pub mod fluid;

pub use balls::{BallsOptions, ColorBy, Frame, View};
pub use chart::ChartOptions;

use crate::io::{IoError, IoResult};
use std::path::Path;

/// Picture file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// PNG raster.
    Png,
    /// SVG vector.
    Svg,
}

impl Format {
    /// The format of a file name, by its extension (case-insensitive).
    pub fn from_path(path: &Path) -> IoResult<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("png") => Ok(Format::Png),
            Some("svg") => Ok(Format::Svg),
            Some(other) => Err(IoError::Invalid(format!(
                "{}: unknown picture format '.{other}': use a .png or .svg file name",
                path.display()
            ))),
            None => Err(IoError::Invalid(format!(
                "{}: a picture file name needs .png or .svg",
                path.display()
            ))),
        }
    }
}

/// Write picture bytes atomically, creating the directory if needed.
pub(crate) fn write_picture(path: &Path, bytes: &[u8]) -> IoResult<()> {
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() && !dir.exists() {
            std::fs::create_dir_all(dir).map_err(|e| IoError::os(dir, e))?;
        }
    }
    crate::io::write_atomic(path, bytes)
}
