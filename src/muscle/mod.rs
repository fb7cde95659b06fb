//! Muscle models (METHODS.md §4–5): the time series every muscle stage exchanges
//! ([`series`]), the coordination-control and static-optimisation force sharing, and the Hill
//! model that turns forces into activations.

pub mod box_qp;
pub mod calibration;
pub mod coordinates;
pub mod curves;
pub mod excitation;
pub mod geometry;
pub mod heads;
pub mod hexagon;
pub mod hill;
pub mod limb_arms;
pub mod limb_plane;
pub(crate) mod millard;
pub mod musculotendon;
pub mod params;
pub mod series;
pub mod static_opt;

pub use series::{LimbModel, MuscleActivations, MuscleForces, MuscleId, MuscleSet, MuscleTrace, SharingModel};
