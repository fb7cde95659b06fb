//! The centre of pressure under a foot from its kinematics (`grf_estimate.cop = "foot_contact"`):
//! two contact points per foot, a heel point behind the ankle centre and the toe, each weighted
//! by how little it is lifted above its own lowest height in the trial's contacts. At touch-down
//! (toe up) the CoP sits at the heel, with the foot flat half-way, at push-off (heel up) under the
//! toe: the roll-over of the foot, from the markers alone, without the second derivatives of
//! every segment that the whole-body moment balance needs. [`through_pivot`] then points the
//! force from that CoP at the virtual pivot above the centre of mass (`foot_contact_pivot`).

use crate::session::Vec3;

/// Lift (m) at which a contact point's weight is half of a point on its lowest height: the
/// softness of the roll-over. Chosen as 1 cm (heel and toe markers rise 5–10 cm in the roll-over).
pub const LIFT_SOFTNESS_M: f64 = 0.01;

/// The fraction of the way from the heel point to the toe point where the CoP lies, from the two
/// points' lifts above their lowest heights (m, ≥ 0): `(h + e) / (h + t + 2e)` with `h`, `t` the
/// heel and toe lifts (a negative lift counts as 0) and `e` = [`LIFT_SOFTNESS_M`]. `None` when a
/// lift is not finite.
pub fn roll_over_fraction(heel_lift_m: f64, toe_lift_m: f64) -> Option<f64> {
    if !heel_lift_m.is_finite() || !toe_lift_m.is_finite() {
        return None;
    }
    let (h, t) = (heel_lift_m.max(0.0), toe_lift_m.max(0.0));
    let e = LIFT_SOFTNESS_M;
    let s = (h + e) / (h + t + 2.0 * e);
    s.is_finite().then_some(s)
}

/// A robust lowest value: the 5th percentile of the finite values (`None` without any).
pub fn low_percentile(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[(v.len() - 1) * 5 / 100])
}

/// The CoP on the floor (height `floor` along `up`) between `heel` and `toe` for the lifts of
/// [`roll_over_fraction`].
pub fn foot_contact_cop(
    heel: Vec3,
    toe: Vec3,
    heel_lift_m: f64,
    toe_lift_m: f64,
    up: Vec3,
    floor: f64,
) -> Option<Vec3> {
    let s = roll_over_fraction(heel_lift_m, toe_lift_m)?;
    let p = heel + (toe - heel) * s;
    let p = p - up * (p.dot(&up) - floor);
    p.iter().all(|x| x.is_finite()).then_some(p)
}

/// The ground force with its line of action through `pivot` (the virtual pivot above the
/// centre of mass) from the CoP `cop`: the vertical component `force · up` kept, the horizontal
/// one along `pivot − cop` (Maus et al. 2010's virtual pivot point). With `keep_lateral`, the
/// component along `lateral` stays `force`'s (used in double support, where the split already
/// shares the lateral force). `None` when the pivot is less than 0.1 m above the CoP or a value is
/// not finite.
pub fn through_pivot(force: Vec3, cop: Vec3, pivot: Vec3, up: Vec3, lateral: Vec3, keep_lateral: bool) -> Option<Vec3> {
    let d = pivot - cop;
    let height = d.dot(&up);
    if height.is_nan() || height < 0.1 {
        return None;
    }
    let mut f = d * (force.dot(&up) / height);
    if keep_lateral {
        f += lateral * (force.dot(&lateral) - f.dot(&lateral));
    }
    f.iter().all(|x| x.is_finite()).then_some(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_over_goes_from_heel_to_toe() {
        // Toe up 8 cm, heel down: near the heel; flat: half-way; heel up 6 cm: near the toe.
        assert!((roll_over_fraction(0.0, 0.08).unwrap() - 0.1).abs() < 1e-12);
        assert!((roll_over_fraction(0.0, 0.0).unwrap() - 0.5).abs() < 1e-12);
        assert!((roll_over_fraction(0.06, 0.0).unwrap() - 0.875).abs() < 1e-12);
        assert_eq!(roll_over_fraction(f64::NAN, 0.0), None);
        let up = Vec3::z();
        let c = foot_contact_cop(Vec3::new(0.0, 0.0, 0.05), Vec3::new(0.2, 0.0, 0.03), 0.0, 0.0, up, 0.0).unwrap();
        assert!((c - Vec3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(low_percentile([3.0, f64::NAN, 1.0, 2.0].into_iter()), Some(1.0));
        assert_eq!(low_percentile(std::iter::empty()), None);
    }

    #[test]
    fn force_through_the_pivot_keeps_the_vertical() {
        let (up, lateral) = (Vec3::z(), Vec3::y());
        let (cop, pivot) = (Vec3::new(0.1, 0.05, 0.0), Vec3::new(0.3, 0.0, 1.0));
        let f = through_pivot(Vec3::new(-30.0, 12.0, 700.0), cop, pivot, up, lateral, false).unwrap();
        assert!((f - Vec3::new(140.0, -35.0, 700.0)).norm() < 1e-9, "{f}");
        let f = through_pivot(Vec3::new(-30.0, 12.0, 700.0), cop, pivot, up, lateral, true).unwrap();
        assert!((f - Vec3::new(140.0, 12.0, 700.0)).norm() < 1e-9, "{f}");
        assert_eq!(through_pivot(Vec3::z(), cop, Vec3::new(0.3, 0.0, 0.05), up, lateral, false), None);
    }
}
