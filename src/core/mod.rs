//! The DEM core: world, detection, contact laws, integration. Knows nothing of Rhai or the CLI.

pub mod balls;
pub mod bond;
pub mod budget;
pub mod clump;
pub mod contact;
pub mod detect;
pub mod domain;
pub mod error;
pub mod fluid;
pub mod generate;
pub mod math;
pub mod measure;
pub mod restore;
pub mod rigid;
pub mod rng;
pub mod step;
pub mod walls;
pub mod world;

pub use balls::{Balls, BallsMut};
pub use contact::{LawKind, Material};
pub use domain::Condition;
pub use error::{CoreError, CoreResult};
pub use math::{vec3, Real, Shown, Vec3};
pub use walls::{Servo, ServoTarget, Wall, WallShape};
pub use world::{SolveCriteria, SolveReport, SolveStop, Timestep, World, MAX_THREADS};
