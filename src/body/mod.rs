//! Body model: the 15 rigid segments and their inertial parameters (METHODS.md §2).

pub mod inertia;
pub mod segments;
