//! Segment inertia as a solid cylinder (METHODS.md §2, thesis 2.3): length `l` along the long
//! axis `y`, radius `r`, `I_x = I_z = m (3r² + l²)/12`, `I_y = m r²/2`, about the centre of mass.
//!
//! The thesis does not say where `r` comes from. Following METHODS.md: from the table's
//! longitudinal radius of gyration `k_y` (fraction of length) when the table has one — the
//! cylinder with the table's `I_y = m (k_y l)²` has `r = √2 k_y l` — otherwise from the mass and
//! length at a uniform density of 1.05 g/cm³, `r = sqrt(m / (ρ π l))`. [`InertiaMethod`]
//! records which, for provenance.

use serde::{Deserialize, Serialize};

use super::BodyError;
use super::segments::RadiiOfGyration;
use crate::units::{Kilograms, Metres};

/// Density of body segments for the cylinder radius when no radius of gyration is known
/// (1.05 g/cm³), kg/m³.
pub const SEGMENT_DENSITY: f64 = 1050.0;

/// How the cylinder's radius was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum InertiaMethod {
    /// `r = √2 k_y l` from the table's longitudinal radius of gyration `k_y`.
    LongitudinalRadiusOfGyration { fraction: f64 },
    /// `r = sqrt(m / (ρ π l))` at the given density (kg/m³).
    UniformDensity { density: f64 },
}

/// Principal moments of inertia of a segment's cylinder about its centre of mass (kg·m²), long
/// axis `y`, with the radius used and how it was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CylinderInertia {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub radius: Metres,
    pub method: InertiaMethod,
}

/// Principal moments `(I_x, I_y, I_z)` of a solid cylinder of mass `m`, length `l` (along `y`)
/// and radius `r`, about its centre (2.3).
pub fn cylinder_inertia(mass: Kilograms, length: Metres, radius: Metres) -> (f64, f64, f64) {
    let (m, l, r) = (mass.0, length.0, radius.0);
    let transverse = m * (3.0 * r * r + l * l) / 12.0;
    (transverse, m * r * r / 2.0, transverse)
}

/// Cylinder inertia of one segment, the radius from `gyration` when given, else from density.
pub(crate) fn segment_inertia(
    segment: &'static str,
    mass: Kilograms,
    length: Metres,
    gyration: Option<RadiiOfGyration>,
) -> Result<CylinderInertia, BodyError> {
    for (what, value) in [("mass", mass.0), ("length", length.0)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(BodyError::InvalidValue { segment, what, value });
        }
    }
    let (radius, method) = match gyration {
        Some(k) => (
            std::f64::consts::SQRT_2 * k.longitudinal * length.0,
            InertiaMethod::LongitudinalRadiusOfGyration { fraction: k.longitudinal },
        ),
        None => (
            (mass.0 / (SEGMENT_DENSITY * std::f64::consts::PI * length.0)).sqrt(),
            InertiaMethod::UniformDensity { density: SEGMENT_DENSITY },
        ),
    };
    let (x, y, z) = cylinder_inertia(mass, length, Metres(radius));
    Ok(CylinderInertia { x, y, z, radius: Metres(radius), method })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_cylinder() {
        // m = 6 kg, l = 0.4 m, r = 0.05 m: I_x = 6 (0.0075 + 0.16)/12 = 0.08375, I_y = 0.0075.
        let (ix, iy, iz) = cylinder_inertia(Kilograms(6.0), Metres(0.4), Metres(0.05));
        assert!((ix - 0.08375).abs() < 1e-15);
        assert!((iy - 0.0075).abs() < 1e-15);
        assert_eq!(ix, iz);
    }

    #[test]
    fn density_radius_gives_the_density_mass() {
        let c = segment_inertia("test", Kilograms(5.0), Metres(0.4), None).unwrap();
        let volume = std::f64::consts::PI * c.radius.0.powi(2) * 0.4;
        assert!((volume * SEGMENT_DENSITY - 5.0).abs() < 1e-12);
        assert_eq!(c.method, InertiaMethod::UniformDensity { density: 1050.0 });
    }

    #[test]
    fn gyration_radius_reproduces_longitudinal_moment() {
        let k = RadiiOfGyration { sagittal: 0.3, transverse: 0.3, longitudinal: 0.15 };
        let c = segment_inertia("test", Kilograms(8.0), Metres(0.45), Some(k)).unwrap();
        // I_y of the cylinder equals m (k_y l)².
        assert!((c.y - 8.0 * (0.15f64 * 0.45).powi(2)).abs() < 1e-12);
        assert!(matches!(c.method, InertiaMethod::LongitudinalRadiusOfGyration { .. }));
        assert!(segment_inertia("test", Kilograms(-1.0), Metres(0.45), Some(k)).is_err());
    }
}
