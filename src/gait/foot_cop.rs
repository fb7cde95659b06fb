//! The centre of pressure under a foot from its kinematics (`grf_estimate.cop = "foot_contact"`):
//! two contact points per foot, a heel point behind the ankle centre and the toe, each weighted
//! by how little it is lifted above its own lowest height in the trial's contacts. At touch-down
//! (toe up) the CoP sits at the heel, with the foot flat half-way, at push-off (heel up) under the
//! toe: the roll-over of the foot, from the markers alone, without the second derivatives of
//! every segment that the whole-body moment balance needs. [`through_pivot`] then points the
//! force from that CoP at the virtual pivot above the centre of mass (`foot_contact_pivot`).

use crate::session::Vec3;

/// The fixed heel point (`grf_estimate.foot_points = "fixed"`, and the `pivot` split's leading
/// support point): 0.2 of the ankle-to-toe length behind the ankle centre, on that axis.
pub const FIXED_HEEL: f64 = -0.2;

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

/// The three rockers of stance (Perry): over one contact's frames, from the heel and toe points'
/// lifts (m) in order. Until the toe point first comes down (lift below `on`, m: foot flat) and
/// after the heel point last leaves the floor (heel off), the CoP's fraction from heel to toe is
/// [`roll_over_fraction`]'s (the heel and the forefoot rockers); in between (the ankle rocker,
/// the shank turning over the flat foot) it moves on at least linearly in time from its place at
/// foot flat to the toe point at heel off, so that it reaches the forefoot as the heel rises.
/// Without a foot flat before a heel off, [`roll_over_fraction`] throughout.
pub fn three_rocker_fractions(heel_lift_m: &[f64], toe_lift_m: &[f64], on_m: f64, end: f64) -> Vec<Option<f64>> {
    let n = heel_lift_m.len().min(toe_lift_m.len());
    let mut s: Vec<Option<f64>> = (0..n).map(|i| roll_over_fraction(heel_lift_m[i], toe_lift_m[i])).collect();
    let flat = (0..n).find(|&i| toe_lift_m[i] < on_m);
    let off = (0..n).rev().find(|&i| heel_lift_m[i] < on_m);
    if let (Some(a), Some(b)) = (flat, off)
        && a < b
        && let Some(s0) = s[a]
    {
        for (i, si) in s.iter_mut().enumerate().skip(a) {
            let lin = if i <= b { s0 + (end - s0) * (i - a) as f64 / (b - a) as f64 } else { end };
            *si = si.map(|x| x.max(lin));
        }
    }
    s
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

/// The foot's two rocker points along its ankle-to-toe axis (0 at the ankle centre, 1 at the
/// distal point, negative behind the ankle): where the foot rotates about the floor early in its
/// contacts (the heel rocker) and late in them (the forefoot rocker, the metatarsal heads), from
/// the foot's own motion. Per frame in the sagittal plane (`forward`, `up`) the foot's
/// instantaneous centre of rotation is `a + (−v_a·up, v_a·forward)/ω` (ankle `a` moving at `v_a`,
/// the foot's pitch rate ω); its place along the axis is taken over the first and the last
/// `window` share of every contact (`contact`: runs of `true`), weighted by ω² over the frames where
/// |ω| ≥ [`ROCKER_MIN_RATE`], and the weighted median kept. So the roll-over's ends do not depend
/// on where a lab puts its toe marker (PiG: the 2nd metatarsal head; OpenSim's: the toe tip) or
/// how far behind the ankle the heel is. `None` for a rocker with fewer than 3 such frames.
#[allow(clippy::too_many_arguments)]
pub fn rocker_points(
    ankle: &[Vec3],
    distal: &[Vec3],
    valid: &[bool],
    contact: &[bool],
    rate_hz: f64,
    forward: Vec3,
    up: Vec3,
    window: f64,
) -> [Option<f64>; 2] {
    let n = ankle.len().min(distal.len()).min(valid.len()).min(contact.len());
    let pitch = |f: usize| {
        let u = distal[f] - ankle[f];
        u.dot(&up).atan2(u.dot(&forward))
    };
    let mut picks: [Vec<(f64, f64)>; 2] = [Vec::new(), Vec::new()];
    let mut f = 0;
    while f < n {
        if !contact[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < n && contact[f] {
            f += 1;
        }
        let len = f - start;
        let edge = ((len as f64) * window).ceil() as usize;
        for g in start.max(1)..f.min(n - 1) {
            if !(valid[g - 1] && valid[g] && valid[g + 1]) {
                continue;
            }
            let which = if g < start + edge {
                0
            } else if g + edge >= f {
                1
            } else {
                continue;
            };
            let dt = 2.0 / rate_hz;
            let mut w = pitch(g + 1) - pitch(g - 1);
            if w > std::f64::consts::PI {
                w -= 2.0 * std::f64::consts::PI;
            } else if w < -std::f64::consts::PI {
                w += 2.0 * std::f64::consts::PI;
            }
            let omega = w / dt;
            if !omega.is_finite() || omega.abs() < ROCKER_MIN_RATE {
                continue;
            }
            let v = (ankle[g + 1] - ankle[g - 1]) / dt;
            let r = forward * (-v.dot(&up) / omega) + up * (v.dot(&forward) / omega);
            let u = distal[g] - ankle[g];
            let u = forward * u.dot(&forward) + up * u.dot(&up);
            let x = r.dot(&u) / u.norm_squared();
            if x.is_finite() {
                picks[which].push((x, omega * omega));
            }
        }
    }
    picks.map(|mut v| {
        if v.len() < 3 {
            return None;
        }
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = v.iter().map(|p| p.1).sum();
        let mut acc = 0.0;
        v.iter()
            .find(|p| {
                acc += p.1;
                acc >= 0.5 * total
            })
            .map(|p| p.0)
    })
}

/// The least pitch rate (rad/s) at which a frame's centre of rotation counts for
/// [`rocker_points`]: below it the foot is flat and the centre of rotation ill-defined.
pub const ROCKER_MIN_RATE: f64 = 1.0;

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
        assert_eq!(low_percentile([3.0, f64::NAN, 1.0, 2.0].into_iter()), Some(1.0));
        assert_eq!(low_percentile(std::iter::empty()), None);
    }

    #[test]
    fn rocker_points_find_where_the_foot_turns() {
        // A foot 0.2 m from ankle to toe, walking along +X at 100 Hz. Contact 0..40: frames 0-9
        // it turns toe-down about a heel point 0.05 m behind the ankle (on the axis, x = -0.25),
        // frames 10-29 flat and still, frames 30-39 heel-up about a point 0.24 m ahead (x = 1.2).
        let (fwd, up) = (Vec3::x(), Vec3::z());
        let (mut ankle, mut toe) = (Vec::new(), Vec::new());
        let about = |pivot: Vec3, x_ankle: f64, angle: f64| {
            // The foot's axis through `pivot` at `angle` (rad, positive toe-up), the ankle at
            // `x_ankle` axis lengths from it.
            let u = Vec3::new(angle.cos(), 0.0, angle.sin()) * 0.2;
            (pivot - u * x_ankle, pivot - u * x_ankle + u)
        };
        for f in 0..40 {
            let (a, t) = if f < 10 {
                about(Vec3::new(0.0, 0.0, 0.0), -0.25, 0.3 * (1.0 - f as f64 / 10.0))
            } else if f < 30 {
                about(Vec3::new(0.0, 0.0, 0.0), -0.25, 0.0)
            } else {
                about(Vec3::new(0.05 + 0.24, 0.0, 0.0), 1.2, -0.4 * (f - 30) as f64 / 10.0)
            };
            ankle.push(a);
            toe.push(t);
        }
        let valid = vec![true; 40];
        let mut contact = vec![true; 40];
        contact[0] = false;
        contact[39] = false;
        let [heel, fore] = rocker_points(&ankle, &toe, &valid, &contact, 100.0, fwd, up, 0.25);
        let (heel, fore) = (heel.unwrap(), fore.unwrap());
        println!("rockers: heel {heel:.4}, forefoot {fore:.4} (want -0.25, 1.2)");
        assert!((heel + 0.25).abs() < 0.02 && (fore - 1.2).abs() < 0.02, "{heel} {fore}");
        // A foot that never turns: no rocker.
        let still = vec![ankle[15]; 40];
        let still_toe = vec![toe[15]; 40];
        assert_eq!(rocker_points(&still, &still_toe, &valid, &contact, 100.0, fwd, up, 0.25), [None, None]);
    }

    #[test]
    fn three_rockers_reach_the_toe_at_heel_off() {
        // Toe down at frame 2, heel up from frame 7 (lift >= 1 cm), 10 frames.
        let heel = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.005, 0.01, 0.03, 0.06];
        let toe = [0.05, 0.02, 0.005, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let s: Vec<f64> = three_rocker_fractions(&heel, &toe, 0.01, 1.0).into_iter().map(Option::unwrap).collect();
        let lifts: Vec<f64> = (0..10).map(|i| roll_over_fraction(heel[i], toe[i]).unwrap()).collect();
        // Heel rocker: the lifts' fraction; from foot flat (2) to heel off (6) linear to 1; after,
        // at the toe point (the lifts' fraction is below 1 there).
        assert_eq!(s[0..3], lifts[0..3]);
        for i in 2..=6 {
            let lin = lifts[2] + (1.0 - lifts[2]) * (i - 2) as f64 / 4.0;
            assert!((s[i] - lin.max(lifts[i])).abs() < 1e-12, "{i}: {}", s[i]);
        }
        assert!(s[7..].iter().all(|x| *x == 1.0), "{s:?}");
        // No foot flat: the lifts' fraction throughout.
        let up = [0.05; 10];
        let plain: Vec<Option<f64>> = (0..10).map(|i| roll_over_fraction(heel[i], up[i])).collect();
        assert_eq!(three_rocker_fractions(&heel, &up, 0.01, 1.0), plain);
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
