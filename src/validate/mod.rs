//! Validation of estimates against measurements.

pub mod grf;
