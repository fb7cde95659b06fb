//! Body model: the 15 rigid segments of METHODS.md §2, their inertial parameter tables (Ae,
//! Tang & Yokoi 1992 by default, de Leva 1996 as an option), the cylinder inertia (2.3), and
//! joint centres and segment frames from markers through marker-model files.
//!
//! [`segment_properties`] turns a body mass and a measured segment length into the segment's
//! mass, centre-of-mass offset and principal moments of inertia.

pub mod cast;
pub mod inertia;
pub mod joint_angles;
pub mod joint_centres;
pub mod landmark_names;
pub mod marker_model;
pub mod pelvis;
pub mod segments;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::units::{Kilograms, Metres};

pub use inertia::CylinderInertia;
#[cfg(test)]
pub use inertia::{InertiaMethod, SEGMENT_DENSITY};
pub use segments::{SegmentId, SegmentTable, Sex, Side};

/// Why segment properties could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BodyError {
    #[error("body mass {0} kg is not a positive finite number")]
    InvalidBodyMass(f64),
    #[error("segment {segment}: length {length} m is not a positive finite number")]
    InvalidLength { segment: &'static str, length: f64 },
    #[error("segment {segment}: {what} {value} is not a positive finite number")]
    InvalidValue { segment: &'static str, what: &'static str, value: f64 },
    #[error(
        "de Leva 1996 upper trunk: xiphion fraction {0} must be strictly between 0 and 1 (length \
         suprasternale→xiphion over suprasternale→omphalion)"
    )]
    InvalidXiphionFraction(f64),
    #[error(
        "de Leva 1996 lower trunk: omphalion fraction {0} must be strictly between 0 and 1 (length \
         xiphion→omphalion over xiphion→mid-hip)"
    )]
    InvalidOmphalionFraction(f64),
    #[error("{table}: mass fractions sum to {sum}, not 1 within {tolerance}")]
    MassFractionSum { table: &'static str, sum: f64, tolerance: f64 },
}

/// Mass, centre of mass and inertia of one segment of one subject.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SegmentProperties {
    pub segment: SegmentId,
    pub mass: Kilograms,
    /// Distance of the centre of mass from the segment's origin landmark (see
    /// [`SegmentParameters::com_fraction`]), along the segment's long axis.
    pub com_from_origin: Metres,
    pub length: Metres,
    /// Principal moments about the centre of mass, long axis `y`.
    pub inertia: CylinderInertia,
}

/// Mass, centre-of-mass offset and cylinder inertia (2.3) of `segment` for a subject of
/// `body_mass` whose segment measures `length` (between the table's landmarks).
pub fn segment_properties(
    table: SegmentTable,
    sex: Sex,
    segment: SegmentId,
    body_mass: Kilograms,
    length: Metres,
) -> Result<SegmentProperties, BodyError> {
    if !(body_mass.0.is_finite() && body_mass.0 > 0.0) {
        return Err(BodyError::InvalidBodyMass(body_mass.0));
    }
    if !(length.0.is_finite() && length.0 > 0.0) {
        return Err(BodyError::InvalidLength { segment: segment.name(), length: length.0 });
    }
    let p = table.parameters(sex, segment.kind())?;
    let mass = Kilograms(p.mass_fraction * body_mass.0);
    let inertia = inertia::segment_inertia(segment.name(), mass, length, p.gyration)?;
    Ok(SegmentProperties { segment, mass, com_from_origin: Metres(p.com_fraction * length.0), length, inertia })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thigh_of_a_70_kg_man() {
        let p = segment_properties(
            SegmentTable::Ae1992,
            Sex::Male,
            SegmentId::Thigh(Side::Right),
            Kilograms(70.0),
            Metres(0.42),
        )
        .unwrap();
        assert!((p.mass.0 - 7.7).abs() < 1e-12);
        assert!((p.com_from_origin.0 - 0.475 * 0.42).abs() < 1e-12);
        assert_eq!(p.inertia.method, InertiaMethod::UniformDensity { density: SEGMENT_DENSITY });
        // r = sqrt(7.7 / (1050 π 0.42)) = 0.07456 m.
        assert!((p.inertia.radius.0 - 0.074_56).abs() < 1e-5);
        assert!((p.inertia.x - 7.7 * (3.0 * p.inertia.radius.0.powi(2) + 0.42f64.powi(2)) / 12.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_inputs() {
        let seg = SegmentId::Head;
        let t = SegmentTable::Ae1992;
        assert!(segment_properties(t, Sex::Male, seg, Kilograms(0.0), Metres(0.2)).is_err());
        assert!(segment_properties(t, Sex::Male, seg, Kilograms(70.0), Metres(f64::NAN)).is_err());
        let bad = SegmentTable::DeLeva1996 { xiphion_fraction: 1.0 };
        assert!(matches!(
            segment_properties(bad, Sex::Male, SegmentId::UpperTrunk, Kilograms(70.0), Metres(0.4)),
            Err(BodyError::InvalidXiphionFraction(_))
        ));
    }
}
