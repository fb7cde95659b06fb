//! The internal kernels the `muscles` benchmark times one frame at a time (the coordination
//! model's hexagon and static optimisation by each solver), reachable only with the `bench`
//! feature: `cargo bench --features bench --bench muscles`. Nothing else uses this module; the
//! library's users get the same results through [`crate::pipeline::run`] (stage `muscles`).

pub use crate::muscle::hexagon::{Jacobian, LimbPairs, limb_pairs};
pub use crate::muscle::params::MuscleTable;
pub use crate::muscle::static_opt::{SoSolver, StaticOptimiser};
pub use crate::stages::muscles::{LimbCounts, coordination_forces, limb_frames, optimised_forces, so_muscles};
