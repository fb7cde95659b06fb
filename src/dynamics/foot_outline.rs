//! A foot's outline on the floor, and whether it stands wholly on a force plate (issue 16 item 3):
//! a plate under only part of a foot (the heel landing behind its edge, the forefoot beyond it,
//! the foot's side over its side edge) measures only part of that foot's load, so its readings
//! are no ground reaction of the foot.
//!
//! - **Outline.** The points of the foot that bear load, from the session's markers where they
//!   are named ([`crate::body::landmark_names`]): the heel (`HEE`, `FCC`, `CAL`), the toe
//!   (`TOE`, `FM2`), and the medial and lateral forefoot (`FM1`, `FM5`) when the set has them.
//!   Without a heel marker the heel is the point [`HEEL_BEHIND_ANKLE`] of the ankle-to-toe
//!   length behind the foot segment's proximal point (ankle centre); without a toe marker, the
//!   segment's distal point. The toe marker sits over the metatarsal heads, and the toes, which
//!   bear load through push-off, reach beyond it: the toe tips are the toe point moved on along
//!   the heel-to-toe line by [`TOE_TIPS_BEYOND_TOE`] of the heel-to-toe distance.
//! - **Over the plate.** Each point's horizontal distance outside the plate's outline (its four
//!   corners, a convex quadrilateral) at every frame of the contact. The foot stands partly off
//!   the plate when a point is more than the tolerance (`kinetics.plate_edge_tolerance_m`)
//!   outside on at least [`MIN_FRAMES_OUTSIDE`] frames of the contact (a lone marker glitch is
//!   no evidence). Any frame counts: a foot over the plate only at heel strike or only at
//!   push-off is off it the rest of the contact. A lifted point's projection lies inside the
//!   foot-flat footprint (the heel rises about the metatarsal heads, the forefoot drops about
//!   the heel), so points in the air do not make a contact partial.
//! - **Tolerance.** Markers stand a marker radius plus a base off the skin, and the heel
//!   marker sits on the back of the calcaneus, behind the heel's floor contact: a point a little
//!   outside the edge may still load the plate only. `plate_edge_tolerance_m` (default 0.02 m)
//!   is what the marker's standoff and placement allow.

use crate::body::landmark_names::{Landmark, parse};
use crate::body::marker_model::SegmentFrames;
use crate::dynamics::Side;
use crate::session::{PointSeries, Vec3};

/// Without a heel marker, the heel point lies this fraction of the ankle-to-toe length behind
/// the ankle centre (the posterior calcaneus of an adult foot, ~4 cm behind the ankle for a
/// 17 cm ankle-to-toe length).
pub const HEEL_BEHIND_ANKLE: f64 = 0.25;

/// The toe tips lie this fraction of the heel-to-toe-marker distance beyond the toe marker: the
/// second metatarsal head is at about 73 % of the foot's length from the heel, so the tips lie
/// ~0.37 of the heel-to-head distance beyond it; 0.3 allows for toe markers placed distal to the
/// heads. Along the foot's line in 3-D, so with the heel up (push-off) or the toe up (heel
/// strike) the point's projection falls short of the flat foot's: never beyond the real toes.
pub const TOE_TIPS_BEYOND_TOE: f64 = 0.3;

/// Frames a point must be outside the plate (beyond the tolerance) for the contact to count as
/// partial: one or two frames may be a marker's reconstruction glitch.
pub const MIN_FRAMES_OUTSIDE: usize = 3;

/// One point of a foot's outline, per marker frame of the foot segment (`None` where unknown).
#[derive(Debug, Clone, PartialEq)]
pub struct OutlinePoint {
    /// What the point is: a marker's name, or how it was placed without one.
    pub name: String,
    pub at: Vec<Option<Vec3>>,
}

/// The load-bearing points of one foot (module doc).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FootOutline {
    pub points: Vec<OutlinePoint>,
}

/// How far a foot stands off a plate over a contact: its point furthest outside.
#[derive(Debug, Clone, PartialEq)]
pub struct OffPlate {
    /// The outline point ([`OutlinePoint::name`]).
    pub point: String,
    /// Its distance outside the plate's edge (m): the [`MIN_FRAMES_OUTSIDE`]-th largest over
    /// the contact's frames.
    pub outside_m: f64,
    /// Frames of the contact where it is beyond the tolerance.
    pub frames: usize,
}

/// The marker of `side` naming `landmark`, when exactly one does.
fn marker_of(markers: &PointSeries, side: Side, landmark: Landmark) -> Option<usize> {
    let mut found = markers.names.iter().enumerate().filter(|(_, n)| parse(n) == Some((Some(side), landmark)));
    match (found.next(), found.next()) {
        (Some((i, _)), None) => Some(i),
        _ => None,
    }
}

/// The outline of `foot` (the foot segment of `side`) from `markers` where they name the heel,
/// toe and forefoot sides, else from the segment's ankle and toe points (module doc). Markers
/// are taken at the time of each segment frame (nearest sample).
pub fn foot_outline(markers: Option<&PointSeries>, foot: &SegmentFrames, side: Side) -> FootOutline {
    let n = foot.time.len;
    let valid = |f: usize| foot.valid.get(f).copied().unwrap_or(false);
    let from_marker = |landmark: Landmark| -> Option<OutlinePoint> {
        let m = markers?;
        let p = marker_of(m, side, landmark)?;
        let at = (0..n)
            .map(|f| {
                let k = ((foot.time.time(f).0 - m.time.start.0) * m.time.rate.0).round();
                if !(k >= 0.0 && (k as usize) < m.time.len) {
                    return None;
                }
                m.get(k as usize, p).filter(|v| v.iter().all(|x| x.is_finite()))
            })
            .collect();
        Some(OutlinePoint { name: m.names[p].clone(), at })
    };
    let heel = from_marker(Landmark::Heel).unwrap_or_else(|| OutlinePoint {
        name: format!("heel ({HEEL_BEHIND_ANKLE} of ankle-to-toe behind the ankle)"),
        at: (0..n)
            .map(|f| valid(f).then(|| foot.proximal[f] - (foot.distal[f] - foot.proximal[f]) * HEEL_BEHIND_ANKLE))
            .collect(),
    });
    let toe = from_marker(Landmark::Metatarsal2).unwrap_or_else(|| OutlinePoint {
        name: format!("{} (foot segment's distal point)", foot.distal_name),
        at: (0..n).map(|f| valid(f).then(|| foot.distal[f])).collect(),
    });
    let tips = OutlinePoint {
        name: format!("toe tips ({TOE_TIPS_BEYOND_TOE} of heel-to-toe beyond {})", toe.name),
        at: heel
            .at
            .iter()
            .zip(&toe.at)
            .map(|(h, t)| Some(*t.as_ref()? + (*t.as_ref()? - *h.as_ref()?) * TOE_TIPS_BEYOND_TOE))
            .collect(),
    };
    let mut points = vec![heel, toe, tips];
    points.extend([Landmark::Metatarsal1, Landmark::Metatarsal5].into_iter().filter_map(from_marker));
    FootOutline { points }
}

/// Horizontal distance (m) of `q` outside the convex outline `corners` (either winding): the
/// largest signed distance beyond an edge's line, negative inside (minus the distance to the
/// nearest edge). Beyond a corner it is the larger of the two edges' distances, a little less
/// than the true distance.
pub fn outside_distance(corners: &[Vec3; 4], q: Vec3, up: Vec3) -> f64 {
    let h = |v: Vec3| v - up * v.dot(&up);
    let c: [Vec3; 4] = corners.map(h);
    let centre = c.iter().sum::<Vec3>() / 4.0;
    let q = h(q);
    let mut out = f64::NEG_INFINITY;
    for i in 0..4 {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        let edge = b - a;
        let mut normal = edge.cross(&up);
        let len = normal.norm();
        if len < 1e-9 {
            continue;
        }
        normal /= len;
        if normal.dot(&(centre - a)) > 0.0 {
            normal = -normal;
        }
        out = out.max(normal.dot(&(q - a)));
    }
    out
}

/// The outline's point furthest off the plate `corners` over `frames` (module doc), when one is
/// beyond `tolerance_m` on at least [`MIN_FRAMES_OUTSIDE`] of them; `None` when the foot stands
/// on the plate (or too few of its frames are known to tell).
pub fn off_plate(
    outline: &FootOutline,
    corners: &[Vec3; 4],
    up: Vec3,
    frames: std::ops::Range<usize>,
    tolerance_m: f64,
) -> Option<OffPlate> {
    let mut worst: Option<OffPlate> = None;
    for p in &outline.points {
        let mut d: Vec<f64> = frames
            .clone()
            .filter_map(|f| p.at.get(f).copied().flatten())
            .map(|q| outside_distance(corners, q, up))
            .filter(|x| x.is_finite())
            .collect();
        let beyond = d.iter().filter(|x| **x > tolerance_m).count();
        if beyond < MIN_FRAMES_OUTSIDE {
            continue;
        }
        d.sort_by(|a, b| b.total_cmp(a));
        let outside_m = d[MIN_FRAMES_OUTSIDE - 1];
        if worst.as_ref().is_none_or(|w| outside_m > w.outside_m) {
            worst = Some(OffPlate { point: p.name.clone(), outside_m, frames: beyond });
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> [Vec3; 4] {
        let c = |x: f64, y: f64| Vec3::new(x, y, 0.0);
        [c(0.25, 0.25), c(-0.25, 0.25), c(-0.25, -0.25), c(0.25, -0.25)]
    }

    #[test]
    fn distance_outside_a_plate_is_signed_and_winding_free() {
        let up = Vec3::z();
        let mut reversed = square();
        reversed.reverse();
        for c in [square(), reversed] {
            assert!((outside_distance(&c, Vec3::new(0.3, 0.0, 0.1), up) - 0.05).abs() < 1e-12);
            assert!((outside_distance(&c, Vec3::new(0.0, 0.0, 0.0), up) + 0.25).abs() < 1e-12);
            assert!((outside_distance(&c, Vec3::new(0.2, -0.24, 0.0), up) + 0.01).abs() < 1e-12);
        }
    }

    #[test]
    fn a_point_outside_on_enough_frames_makes_the_contact_partial() {
        let up = Vec3::z();
        // Heel 4 cm behind the plate's back edge over frames 0..10, then on it; toe on it.
        let heel: Vec<Option<Vec3>> =
            (0..30).map(|f| Some(Vec3::new(if f < 10 { -0.29 } else { -0.2 }, 0.0, 0.05))).collect();
        let toe = vec![Some(Vec3::new(0.0, 0.0, 0.05)); 30];
        let outline = FootOutline {
            points: vec![OutlinePoint { name: "LHEE".into(), at: heel }, OutlinePoint { name: "LTOE".into(), at: toe }],
        };
        let off = off_plate(&outline, &square(), up, 0..30, 0.02).unwrap();
        assert_eq!((off.point.as_str(), off.frames), ("LHEE", 10));
        assert!((off.outside_m - 0.04).abs() < 1e-12);
        // Within the tolerance, or outside on too few frames: on the plate.
        assert!(off_plate(&outline, &square(), up, 0..30, 0.05).is_none());
        assert!(off_plate(&outline, &square(), up, 8..30, 0.02).is_none());
    }
}
