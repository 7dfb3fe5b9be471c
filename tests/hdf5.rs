//! The tests that need the `hdf5` feature (the system libhdf5), in a test binary of their own,
//! so that a build with the feature compiles the library, the `ballast` binary and this small
//! file only, not the whole `it` binary again:
//!
//! ```text
//! cargo test --features hdf5 --test hdf5
//! ```
//!
//! Without the feature this binary is empty.
#![cfg(feature = "hdf5")]

// The helpers of the `it` binary, of which these tests use a few.
#[allow(dead_code)]
#[path = "it/common.rs"]
mod common;
#[path = "hdf5/io_hdf5.rs"]
mod io_hdf5;
#[path = "it/restart_run.rs"]
mod restart_run;

/// The restart of the `it` binary's `restart_commands` through HDF5 saves (`.h5`).
#[test]
fn restart_from_hdf5_in_a_new_process_is_bit_identical() {
    restart_run::restart("h5");
}
