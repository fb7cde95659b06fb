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

use nalgebra::{Matrix3, Matrix6};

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
pub fn plate_wrench_sample(kind: &PlateChannels, ch: &[f64], origin: Vec3, threshold: f64) -> Option<PlateWrench> {
    let prepared = PreparedPlate::new(kind, origin);
    let w = prepared.wrench(ch, threshold)?;
    let v = |a: [f64; 3]| Vec3::new(a[0], a[1], a[2]);
    Some(PlateWrench { force: v(w.force), moment_centre: v(w.moment_centre), cop: v(w.cop), tz: w.tz })
}

/// Plate-frame wrench on plain arrays (the per-sample hot path).
#[derive(Debug, Clone, Copy)]
pub(super) struct RawWrench {
    pub force: [f64; 3],
    pub moment_centre: [f64; 3],
    pub cop: [f64; 3],
    pub tz: f64,
}

#[derive(Debug, Clone)]
enum PreparedKind {
    Type1,
    Type2,
    Type3 { a: f64, b: f64 },
    Type4 { cal: Box<[[f64; 6]; 6]> },
}

/// A plate's constants, prepared once per plate so the per-sample work is plain arithmetic.
#[derive(Debug, Clone)]
pub(super) struct PreparedPlate {
    kind: PreparedKind,
    /// Vector from the transducer origin to the surface centre (plate frame, z ≤ 0).
    r0: [f64; 3],
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

impl PreparedPlate {
    /// `origin` as stored; its sign is flipped when z > 0 (Vicon/Qualisys convention). For
    /// Kistler plates the depth comes from the kind itself.
    pub(super) fn new(kind: &PlateChannels, origin: Vec3) -> PreparedPlate {
        let o = if origin.z > 0.0 { -origin } else { origin };
        let (kind, r0) = match kind {
            PlateChannels::Type1 => (PreparedKind::Type1, [0.0; 3]),
            PlateChannels::Type2 => (PreparedKind::Type2, [o.x, o.y, o.z]),
            PlateChannels::Type3 { a, b, az0 } => (PreparedKind::Type3 { a: *a, b: *b }, [0.0, 0.0, *az0]),
            PlateChannels::Type4 { cal } => {
                let mut m = [[0.0; 6]; 6];
                for (i, row) in m.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        *x = cal[(i, j)];
                    }
                }
                (PreparedKind::Type4 { cal: Box::new(m) }, [o.x, o.y, o.z])
            }
        };
        PreparedPlate { kind, r0 }
    }

    #[inline]
    pub(super) fn wrench(&self, ch: &[f64], threshold: f64) -> Option<RawWrench> {
        let (force, moment_centre) = match &self.kind {
            PreparedKind::Type1 => {
                let &[fx, fy, fz, px, py, tz, ..] = ch else {
                    return None;
                };
                let f = [fx, fy, fz];
                let m = cross([px, py, 0.0], f);
                (f, [m[0], m[1], m[2] + tz])
            }
            PreparedKind::Type2 => {
                let &[fx, fy, fz, mx, my, mz, ..] = ch else {
                    return None;
                };
                let f = [fx, fy, fz];
                (f, sub([mx, my, mz], cross(self.r0, f)))
            }
            PreparedKind::Type4 { cal } => {
                let v: &[f64; 6] = ch.get(..6)?.try_into().ok()?;
                let mut w = [0.0; 6];
                for (wi, row) in w.iter_mut().zip(cal.iter()) {
                    *wi = row.iter().zip(v).map(|(a, b)| a * b).sum();
                }
                let f = [w[0], w[1], w[2]];
                (f, sub([w[3], w[4], w[5]], cross(self.r0, f)))
            }
            PreparedKind::Type3 { a, b } => {
                let &[fx12, fx34, fy14, fy23, fz1, fz2, fz3, fz4, ..] = ch else {
                    return None;
                };
                let f = [fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4];
                let m =
                    [b * (fz1 + fz2 - fz3 - fz4), a * (-fz1 + fz2 + fz3 - fz4), b * (-fx12 + fx34) + a * (fy14 - fy23)];
                (f, sub(m, cross(self.r0, f)))
            }
        };
        let (cop, tz) = if force[2].abs() > threshold && force[2].is_finite() {
            let px = -moment_centre[1] / force[2];
            let py = moment_centre[0] / force[2];
            ([px, py, 0.0], moment_centre[2] - (px * force[1] - py * force[0]))
        } else {
            ([f64::NAN; 3], f64::NAN)
        };
        Some(RawWrench { force, moment_centre, cop, tz })
    }
}

/// Plate-to-lab transform on arrays: `r` row-major, `centre` the surface centre.
#[derive(Debug, Clone, Copy)]
pub(super) struct LabTransform {
    pub r: [[f64; 3]; 3],
    pub centre: [f64; 3],
}

impl LabTransform {
    pub(super) fn new(r: &Matrix3<f64>, centre: Vec3) -> LabTransform {
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = r[(i, j)];
            }
        }
        LabTransform { r: m, centre: [centre.x, centre.y, centre.z] }
    }

    #[inline]
    pub(super) fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        let r = &self.r;
        [
            r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
            r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
            r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
        ]
    }

    /// Force in the lab, moment about the lab origin (`centre × F + R·M_centre`, equal to
    /// `cop × F + free moment` where the CoP is defined), CoP in the lab, free moment as a lab
    /// vector along the plate normal. File length units.
    #[inline]
    pub(super) fn apply(&self, w: &RawWrench) -> ([f64; 3], [f64; 3], [f64; 3], [f64; 3]) {
        let f = self.rotate(w.force);
        let mc = self.rotate(w.moment_centre);
        let c = cross(self.centre, f);
        let m = [c[0] + mc[0], c[1] + mc[1], c[2] + mc[2]];
        let p = self.rotate(w.cop);
        let cop = [self.centre[0] + p[0], self.centre[1] + p[1], self.centre[2] + p[2]];
        let tz = self.rotate([0.0, 0.0, w.tz]);
        (f, m, cop, tz)
    }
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
        let w =
            plate_wrench_sample(&PlateChannels::Type2, &ch, Vec3::zeros(), 20.0).unwrap_or_else(|| panic!("wrench"));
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
