//! 3-D → sagittal reconstruction of a two-link limb (METHODS.md §4 "3D motion", thesis 3.5.1,
//! 3.14): the plane through P, Q and E, the 2-D chain in it, its joint angles, and the net joint
//! moments projected on the plane's normal.
//!
//! # Sign convention
//! The plane normal `n` is `(Q − P) × (E − Q)` normalised and turned, if needed, to point to the
//! subject's **right** (the `reference_right` argument: the proximal segment's z axis, which points
//! right in every shipped marker model for both sides). A positive rotation about a right-pointing
//! axis moves a hanging link forward, so with this `n`, for **both sides**:
//! - positive in-plane rotation (counter-clockwise seen from the right) = hip flexion, knee
//!   extension, ankle dorsiflexion, shoulder elevation (flexion), elbow flexion, which is the
//!   coordinate convention of the moment arms in PARAMETERS.md §2c/§3b;
//! - the sagittal net moment at a joint is `τ = M · n`, with `M` the 3-D moment the proximal segment
//!   exerts on the distal one about the joint centre (`Derived::joint_loads`, lab frame). A positive
//!   `τ` is then a net flexor moment at the hip, a net extensor moment at the knee, a net
//!   dorsiflexor moment at the ankle — the same sign as `Σ rᵢ Fᵢ` with the table's moment arms.
//!
//! The in-plane basis is `ex × ey = n`, `ey` the lab's up direction projected on the plane (so `ex`
//! points forward), falling back to the P−E direction when the plane is nearly horizontal.

use nalgebra::Vector2;

use crate::session::Vec3;

/// 2-D vector in the limb plane (m), components along [`LimbPlane::ex`] and [`LimbPlane::ey`].
pub type Vec2 = Vector2<f64>;

/// One frame's limb plane and 2-D chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbPlane {
    /// Unit normal, pointing to the subject's right.
    pub normal: Vec3,
    /// In-plane unit axes (`ex × ey = normal`; `ey` ≈ up, `ex` ≈ forward).
    pub ex: Vec3,
    pub ey: Vec3,
    /// Q − P in the plane (m): the proximal link.
    pub proximal_link: Vec2,
    /// E − Q in the plane (m): the distal link.
    pub distal_link: Vec2,
    /// Out-of-plane residual of E relative to the plane through P and Q (m); 0 by construction
    /// up to rounding, kept as a check.
    pub residual: f64,
}

impl LimbPlane {
    /// Signed angle (rad, counter-clockwise about `normal`) from the proximal link to the distal
    /// link: knee angle in the gait2392 sense (0 straight, negative flexed) for the thigh model,
    /// elbow flexion for the arm, ankle dorsiflexion + 90° for the lower-leg model.
    #[cfg(test)]
    pub fn middle_angle(&self) -> f64 {
        let (a, b) = (self.proximal_link, self.distal_link);
        (a.x * b.y - a.y * b.x).atan2(a.dot(&b))
    }

    /// Angle (rad, counter-clockwise about `normal`) of the proximal link from the downward
    /// direction `-ey`: hip flexion / shoulder elevation relative to the vertical when `ey` is up.
    #[cfg(test)]
    pub fn proximal_link_angle(&self) -> f64 {
        let a = self.proximal_link;
        // Angle from (0, −1) to a.
        a.x.atan2(-a.y)
    }

    /// The sagittal component `M · n` of a 3-D moment (N·m).
    pub fn project(&self, moment: Vec3) -> f64 {
        moment.dot(&self.normal)
    }
}

/// The limb plane of one frame from joint centres `p`, `q`, `e` (m, lab), a direction pointing to
/// the subject's right and the lab's up direction. `None` when a point is not finite, a link has
/// zero length, or the three points are collinear to rounding (no plane: the limb is straight;
/// the hexagon's singularity test catches nearly straight limbs before this).
pub fn limb_plane(p: Vec3, q: Vec3, e: Vec3, reference_right: Vec3, up: Vec3) -> Option<LimbPlane> {
    if !(p.iter().chain(q.iter()).chain(e.iter()).chain(reference_right.iter()).all(|v| v.is_finite())) {
        return None;
    }
    let (a, b) = (q - p, e - q);
    let scale = a.norm() * b.norm();
    if scale <= 0.0 {
        return None;
    }
    let cross = a.cross(&b);
    if cross.norm() <= 1e-12 * scale {
        return None;
    }
    let mut normal = cross.normalize();
    if normal.dot(&reference_right) < 0.0 {
        normal = -normal;
    }
    let project = |v: Vec3| v - normal * v.dot(&normal);
    let up_in_plane = project(up);
    let ey = if up_in_plane.norm() > 0.1 * up.norm() {
        up_in_plane.normalize()
    } else {
        let pe = project(p - e);
        if pe.norm() <= 0.0 {
            return None;
        }
        pe.normalize()
    };
    let ex = ey.cross(&normal);
    let to_plane = |v: Vec3| Vec2::new(v.dot(&ex), v.dot(&ey));
    Some(LimbPlane {
        normal,
        ex,
        ey,
        proximal_link: to_plane(a),
        distal_link: to_plane(b),
        residual: (e - p).dot(&normal),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const RIGHT: Vec3 = Vec3::new(0.0, -1.0, 0.0); // lab x forward, y left, z up
    const UP: Vec3 = Vec3::new(0.0, 0.0, 1.0);

    #[test]
    fn flexed_knee_has_negative_knee_angle_and_right_normal() {
        // Hip at 1 m, thigh vertical, shank 30° behind the vertical (knee flexed 30°).
        let p = Vec3::new(0.0, 0.1, 1.0);
        let q = Vec3::new(0.0, 0.1, 0.55);
        let t = 30f64.to_radians();
        let e = q + Vec3::new(-0.4 * t.sin(), 0.0, -0.4 * t.cos());
        let plane = limb_plane(p, q, e, RIGHT, UP).unwrap();
        assert!((plane.normal - RIGHT).norm() < 1e-12);
        assert!((plane.ex - Vec3::new(1.0, 0.0, 0.0)).norm() < 1e-12, "ex forward");
        assert!((plane.middle_angle() + t).abs() < 1e-12, "knee angle −30°: {}", plane.middle_angle());
        assert!(plane.proximal_link_angle().abs() < 1e-12);
        assert!(plane.residual.abs() < 1e-15);
        // A net extensor moment about the knee (rotating the shank forward) is +n.
        assert!((plane.project(Vec3::new(0.0, -10.0, 0.0)) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn hip_flexion_is_positive_and_hyperextension_keeps_the_normal() {
        let t = 20f64.to_radians();
        let p = Vec3::new(0.0, 0.0, 1.0);
        let q = p + 0.45 * Vec3::new(t.sin(), 0.0, -t.cos()); // thigh 20° forward
        let h = 25f64.to_radians();
        let e = q + 0.4 * Vec3::new(h.sin(), 0.0, -h.cos()); // shank ahead of the thigh: hyperextended 5°
        let plane = limb_plane(p, q, e, RIGHT, UP).unwrap();
        assert!((plane.normal - RIGHT).norm() < 1e-12);
        assert!((plane.proximal_link_angle() - t).abs() < 1e-12);
        assert!((plane.middle_angle() - 5f64.to_radians()).abs() < 1e-12, "{}", plane.middle_angle());
    }

    #[test]
    fn straight_or_broken_input_has_no_plane() {
        let p = Vec3::new(0.0, 0.0, 1.0);
        let q = Vec3::new(0.0, 0.0, 0.5);
        let e = Vec3::new(0.0, 0.0, 0.1);
        assert!(limb_plane(p, q, e, RIGHT, UP).is_none());
        assert!(limb_plane(p, p, e, RIGHT, UP).is_none());
        assert!(limb_plane(p, q, Vec3::new(f64::NAN, 0.0, 0.0), RIGHT, UP).is_none());
    }
}
