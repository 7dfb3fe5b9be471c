//! The integration tests: one test binary, a module per area (linking one binary instead of
//! one per file keeps `cargo test` fast to build). Run an area's tests with a filter on its
//! module: `cargo test --test it -- io_save::`; one test with `--exact io_save::NAME`.
//!
//! Each module gets its own temporary folder (or passes paths explicitly), and each
//! [`ballast::script::Session`] its own stop flag, so the tests run in parallel threads of one
//! process. A test that must change the process's working directory runs alone in a child
//! process ([`common::alone`]).

mod common;

mod ball_servo;
mod bond_commands;
mod bond_contact;
mod bond_parallel;
mod bond_script;
mod chung_ooi;
mod cli_messages;
mod cli_run;
mod clump_dynamics;
mod contact_report;
mod core_determinism;
mod core_domain;
mod core_dynamics;
mod core_faults;
mod core_packing;
mod core_timestep;
mod core_walls;
mod doc_examples;
mod error_kinds;
mod exec_commands;
mod flowback_reduced;
mod fluid_commands;
mod fluid_gradient;
mod fluid_grid;
mod fluid_overlap;
mod front_ends;
mod help_rhai;
mod io_progress;
mod io_save;
mod io_vtk;
mod io_write_targets;
mod lang_parse;
mod law_brittle;
mod law_nonlinear;
mod measure_porosity;
mod measure_stress;
mod pack_commands;
mod pack_expand;
mod pack_generate;
mod plot_balls;
mod plot_bonds;
mod plot_history;
mod registry_lists;
mod repl_journal;
mod repl_pty;
mod report_messages;
mod restart_commands;
mod restart_run;
mod restart_world;
mod rolling_resistance;
mod script_api;
mod script_fuzz;
mod script_sys;
mod servo_pack;
mod stdlib_pack;
mod stdlib_units;
mod sweep_local;
mod sweep_slurm;
mod view_browser;
mod view_export;
