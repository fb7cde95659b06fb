//! FORCE_PLATFORM group → lab-frame wrenches (FORMATS.md §1.7).
//!
//! Per analog sample: the plate channels (already `(raw − OFFSET)·SCALE·GEN_SCALE`) give the
//! reaction force on the subject and the moment about the transducer origin in the plate frame
//! (type 2; type 4 after `CAL_MATRIX · V`; type 3 from the eight Kistler channels; type 1 from
//! CoP and free moment). The moment is moved to the working-surface centre with ORIGIN (sign
//! flipped when its z is positive, the Vicon/Qualisys convention), the CoP and free moment are
//! taken there, and everything is rotated into the lab frame with the CORNERS.
//!
//! The optional ZERO baseline is not subtracted: Nexus data are already zeroed, and the
//! parameter's presence does not say whether a baseline was applied.

use nalgebra::{Matrix3, Matrix6, Vector6};

use crate::session::Vec3;

/// Channel layout of one plate, by FORCE_PLATFORM:TYPE.
#[derive(Debug, Clone, PartialEq)]
pub enum PlateChannels {
    /// Fx, Fy, Fz, Px, Py (CoP, plate frame, about the surface centre), Tz.
    Type1,
    /// Fx, Fy, Fz, Mx, My, Mz about the transducer origin.
    Type2,
    /// Kistler: Fx12, Fx34, Fy14, Fy23, Fz1..Fz4; `a`, `b` half sensor spacings, `az0` depth (< 0).
    Type3 { a: f64, b: f64, az0: f64 },
    /// Volts through the 6×6 calibration matrix (row i, column j).
    Type4 { cal: Box<Matrix6<f64>> },
}

/// A plate's wrench at one sample, plate frame, file length units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlateWrench {
    /// Force on the subject.
    pub force: Vec3,
    /// Moment about the working-surface centre.
    pub moment_centre: Vec3,
    /// CoP relative to the surface centre (z = 0), NaN below the threshold.
    pub cop: Vec3,
    /// Free moment about the plate z axis, NaN below the threshold.
    pub tz: f64,
}

/// Computes one sample's plate-frame wrench from the plate's scaled channel values
/// (`ch.len()` is 6 or 8 as the type needs). `origin` is FORCE_PLATFORM:ORIGIN as stored.
/// The CoP is computed where `|Fz| > threshold`.
pub fn plate_wrench_sample(
    kind: &PlateChannels,
    ch: &[f64],
    origin: Vec3,
    threshold: f64,
) -> Option<PlateWrench> {
    let g = |i: usize| ch.get(i).copied();
    let r0 = if origin.z > 0.0 { -origin } else { origin };
    let (force, moment_centre) = match kind {
        PlateChannels::Type1 => {
            let f = Vec3::new(g(0)?, g(1)?, g(2)?);
            let p = Vec3::new(g(3)?, g(4)?, 0.0);
            let tz = g(5)?;
            (f, p.cross(&f) + Vec3::new(0.0, 0.0, tz))
        }
        PlateChannels::Type2 => {
            let f = Vec3::new(g(0)?, g(1)?, g(2)?);
            let m = Vec3::new(g(3)?, g(4)?, g(5)?);
            (f, m - r0.cross(&f))
        }
        PlateChannels::Type4 { cal } => {
            let v = Vector6::new(g(0)?, g(1)?, g(2)?, g(3)?, g(4)?, g(5)?);
            let w = cal.as_ref() * v;
            let f = Vec3::new(w[0], w[1], w[2]);
            let m = Vec3::new(w[3], w[4], w[5]);
            (f, m - r0.cross(&f))
        }
        PlateChannels::Type3 { a, b, az0 } => {
            let (fx12, fx34, fy14, fy23) = (g(0)?, g(1)?, g(2)?, g(3)?);
            let (fz1, fz2, fz3, fz4) = (g(4)?, g(5)?, g(6)?, g(7)?);
            let f = Vec3::new(fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4);
            let m = Vec3::new(
                b * (fz1 + fz2 - fz3 - fz4),
                a * (-fz1 + fz2 + fz3 - fz4),
                b * (-fx12 + fx34) + a * (fy14 - fy23),
            );
            let r = Vec3::new(0.0, 0.0, *az0);
            (f, m - r.cross(&f))
        }
    };
    let (cop, tz) = if force.z.abs() > threshold && force.z.is_finite() {
        let px = -moment_centre.y / force.z;
        let py = moment_centre.x / force.z;
        (Vec3::new(px, py, 0.0), moment_centre.z - (px * force.y - py * force.x))
    } else {
        (Vec3::new(f64::NAN, f64::NAN, f64::NAN), f64::NAN)
    };
    Some(PlateWrench { force, moment_centre, cop, tz })
}

/// Plate-to-lab rotation (columns = plate axes in the lab) and surface centre from the four
/// corners (quadrant order +x+y, −x+y, −x−y, +x−y). `None` for degenerate corners.
pub fn plate_frame(c: &[Vec3; 4]) -> Option<(Matrix3<f64>, Vec3)> {
    let x = (c[0] - c[1]).try_normalize(1e-12)?;
    let z = x.cross(&(c[0] - c[3])).try_normalize(1e-12)?;
    let y = z.cross(&x);
    let r = Matrix3::from_columns(&[x, y, z]);
    let centre = (c[0] + c[1] + c[2] + c[3]) / 4.0;
    Some((r, centre))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type2_cop_and_free_moment_exact() {
        // Force (10, −5, −800) applied at plate point (30, −20, 0) relative to the surface
        // centre, free moment 2 about z, surface 40 mm above the transducer origin (stored +40,
        // Vicon sign).
        let f = Vec3::new(10.0, -5.0, -800.0);
        let p = Vec3::new(30.0, -20.0, 0.0);
        let r0 = Vec3::new(0.0, 0.0, -40.0);
        let m_centre = p.cross(&f) + Vec3::new(0.0, 0.0, 2.0);
        let m_origin = m_centre + r0.cross(&f);
        let ch = [f.x, f.y, f.z, m_origin.x, m_origin.y, m_origin.z];
        let w = plate_wrench_sample(&PlateChannels::Type2, &ch, Vec3::new(0.0, 0.0, 40.0), 20.0)
            .unwrap_or_else(|| panic!("wrench"));
        assert!((w.cop - p).norm() < 1e-9, "{:?}", w.cop);
        assert!((w.tz - 2.0).abs() < 1e-9);
        // Below threshold: no CoP.
        let ch = [0.0, 0.0, -5.0, 0.0, 0.0, 0.0];
        let w = plate_wrench_sample(&PlateChannels::Type2, &ch, Vec3::zeros(), 20.0)
            .unwrap_or_else(|| panic!("wrench"));
        assert!(w.cop.x.is_nan() && w.tz.is_nan());
    }

    #[test]
    fn corners_give_z_down_plate() {
                // Plate x = lab +X, plate y = lab −Y (corner 1 is the +x,+y quadrant), so plate z = lab −Z.
        let c = [
            Vec3::new(500.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, 600.0, 0.0),
            Vec3::new(500.0, 600.0, 0.0),
        ];
        let (r, centre) = plate_frame(&c).unwrap_or_else(|| panic!("frame"));
        assert!((r * Vec3::z() - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        assert!((centre - Vec3::new(250.0, 300.0, 0.0)).norm() < 1e-12);
        // Reaction force −800 plate z → +800 lab Z.
        assert!(((r * Vec3::new(0.0, 0.0, -800.0)).z - 800.0).abs() < 1e-9);
    }

    #[test]
    fn kistler_centre_load() {
        // Equal 200 N on each sensor: CoP at the centre, no moment.
        let ch = [0.0, 0.0, 0.0, 0.0, -200.0, -200.0, -200.0, -200.0];
        let k = PlateChannels::Type3 { a: 120.0, b: 200.0, az0: -50.0 };
        let w = plate_wrench_sample(&k, &ch, Vec3::zeros(), 20.0).unwrap_or_else(|| panic!("w"));
        assert!((w.force.z + 800.0).abs() < 1e-9);
        assert!(w.cop.norm() < 1e-9);
        // All load on sensor 1 (+x, +y quadrant): CoP at (a, b).
        let ch = [0.0, 0.0, 0.0, 0.0, -800.0, 0.0, 0.0, 0.0];
        let w = plate_wrench_sample(&k, &ch, Vec3::zeros(), 20.0).unwrap_or_else(|| panic!("w"));
        assert!((w.cop - Vec3::new(120.0, 200.0, 0.0)).norm() < 1e-9, "{:?}", w.cop);
    }
}
