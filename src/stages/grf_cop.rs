//! Where each foot's estimated ground reaction acts (`grf_estimate.cop` other than `dynamics`),
//! for [`crate::stages::grf_estimate`]: the CoP on the floor between a heel and a toe point of the
//! foot ([`crate::gait::foot_cop`]) and, with `foot_contact_pivot`, the force's line turned through
//! the virtual pivot above the centre of mass.
//!
//! - `grf_estimate.foot_points` ([`FootPoints`]): the two points, fixed on the foot's ankle-to-toe
//!   axis (`fixed`: 0.2 of its length behind the ankle, and the toe point) or the foot's own heel
//!   and forefoot rockers from its motion (`rockers`, [`rocker_points`]).
//! - `grf_estimate.roll_over` ([`RollOver`]): the CoP's place between them, by the points' lifts
//!   (`lifts`, [`roll_over_fraction`]) or by the three rockers of stance (`three_rockers`,
//!   [`three_rocker_fractions`]).

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::Wrench;
use crate::gait::events::Directions;
use crate::gait::foot_cop::{
    FIXED_HEEL, LIFT_SOFTNESS_M, low_percentile, rocker_points, roll_over_fraction, three_rocker_fractions,
    through_pivot,
};
use crate::gait::split::Phase;
use crate::pipeline::config::{CopModel, FootPoints, GrfEstimateConfig, RollOver, SingleSupportLateral};
use crate::session::Vec3;

/// Share of each contact's frames at its start (heel rocker) and its end (forefoot rocker) over
/// which [`rocker_points`] looks for the foot's centre of rotation: a quarter, the span of the
/// first and last rocker in the normal gait cycle's stance (Perry).
const ROCKER_WINDOW: f64 = 0.25;

/// What the placement needs of the estimate: its configuration, the trial's walking directions
/// and the progression per frame on a curved walk (`forward`, [`Directions::at`]; empty on a
/// straight one), phases and the virtual pivot per frame (NaN where the centre of mass is unknown).
pub(crate) struct CopPlacement<'a> {
    pub config: &'a GrfEstimateConfig,
    pub directions: &'a Directions,
    pub forward: &'a [Vec3],
    pub phase: &'a [Phase],
    pub pivot: &'a [Vec3],
}

impl CopPlacement<'_> {
    /// The foot's heel and toe points as fractions of its ankle-to-toe axis (module doc).
    fn points(&self, foot: &SegmentFrames, contact: &[Option<bool>], rate_hz: f64) -> (f64, f64) {
        let fixed = (FIXED_HEEL, 1.0);
        match self.config.foot_points {
            FootPoints::Fixed => fixed,
            FootPoints::Rockers => {
                let on: Vec<bool> = contact.iter().map(|c| c.unwrap_or(false)).collect();
                let d = self.directions;
                let [heel, fore] = rocker_points(
                    &foot.proximal,
                    &foot.distal,
                    &foot.valid,
                    &on,
                    rate_hz,
                    d.forward,
                    d.up,
                    ROCKER_WINDOW,
                );
                // A rocker not seen (too few rotating frames) keeps the fixed point.
                (heel.unwrap_or(fixed.0), fore.unwrap_or(fixed.1))
            }
        }
    }

    /// Moves each loaded frame's wrench of `feet` (at the dynamics' CoP where `at_cop`) to the
    /// foot-contact CoP and, with `foot_contact_pivot`, turns its force through the pivot; the
    /// moment about the new point keeps its vertical part only. A frame without the foot's points
    /// or the pivot becomes unknown rather than mixing two models.
    pub fn apply(
        &self,
        feet_segments: [Option<&SegmentFrames>; 2],
        contact: &[Vec<Option<bool>>; 2],
        rate_hz: f64,
        feet: &mut [Vec<Option<Wrench>>; 2],
        at_cop: &mut [Vec<bool>; 2],
    ) {
        let dirs = self.directions;
        let up = dirs.up;
        let floor = self.config.floor_height_m;
        let pivot = self.config.cop == CopModel::FootContactPivot;
        for k in 0..2 {
            let n = feet[k].len();
            let Some(foot) = feet_segments[k] else {
                feet[k].iter_mut().zip(at_cop[k].iter_mut()).filter(|(_, a)| **a).for_each(|(w, a)| {
                    *w = None;
                    *a = false;
                });
                continue;
            };
            let (heel_at, toe_at) = self.points(foot, &contact[k], rate_hz);
            let along = |f: usize, x: f64| -> Option<Vec3> {
                foot.valid
                    .get(f)
                    .copied()
                    .unwrap_or(false)
                    .then(|| foot.proximal[f] + (foot.distal[f] - foot.proximal[f]) * x)
            };
            let height = |p: Option<Vec3>| p.map_or(f64::NAN, |p| p.dot(&up));
            let loaded: Vec<usize> = (0..n).filter(|f| at_cop[k][*f]).collect();
            // Each point's lowest height over the foot's loaded frames: its lift is measured from
            // there, so marker placement and the floor's height do not matter.
            let low_heel = low_percentile(loaded.iter().map(|f| height(along(*f, heel_at))));
            let low_toe = low_percentile(loaded.iter().map(|f| height(along(*f, toe_at))));
            let (Some(lh), Some(lt)) = (low_heel, low_toe) else {
                for &f in &loaded {
                    feet[k][f] = None;
                    at_cop[k][f] = false;
                }
                continue;
            };
            let lifts = |f: usize| (height(along(f, heel_at)) - lh, height(along(f, toe_at)) - lt);
            // The CoP's fraction from the heel point to the toe point per loaded frame.
            let mut fraction: Vec<Option<f64>> = vec![None; n];
            match self.config.roll_over {
                RollOver::Lifts => {
                    for &f in &loaded {
                        let (h, t) = lifts(f);
                        fraction[f] = roll_over_fraction(h, t);
                    }
                }
                RollOver::ThreeRockers => {
                    // Per run of consecutive loaded frames (a contact).
                    for run in loaded.chunk_by(|a, b| b == &(a + 1)) {
                        let (h, t): (Vec<f64>, Vec<f64>) = run.iter().map(|f| lifts(*f)).unzip();
                        for (f, s) in run.iter().zip(three_rocker_fractions(&h, &t, LIFT_SOFTNESS_M, 1.0)) {
                            fraction[*f] = s;
                        }
                    }
                }
            }
            let keep = match self.config.single_support_lateral {
                SingleSupportLateral::Pivot => 0.0,
                SingleSupportLateral::Dynamics => 1.0,
                SingleSupportLateral::Mean => 0.5,
            };
            for &f in &loaded {
                let point = match (feet[k][f], along(f, heel_at), along(f, toe_at), fraction[f]) {
                    (Some(w), Some(h), Some(t), Some(s)) => {
                        let p = h + (t - h) * s;
                        let p = p - up * (p.dot(&up) - floor);
                        p.iter().all(|x| x.is_finite()).then_some((w, p))
                    }
                    _ => None,
                };
                let force = point.and_then(|(w, c)| {
                    if !pivot {
                        return Some(w.force);
                    }
                    let double = matches!(self.phase.get(f), Some(Phase::Double { .. }));
                    let p = self.pivot.get(f).copied()?;
                    let lateral = dirs.at(self.forward, f).lateral;
                    through_pivot(w.force, c, p, up, lateral, double).map(|mut g| {
                        if !double {
                            let l = lateral;
                            g += l * (keep * (w.force.dot(&l) - g.dot(&l)));
                        }
                        g
                    })
                });
                feet[k][f] = point.zip(force).map(|((w, c), force)| {
                    let m = w.about(c).moment;
                    Wrench::new(force, up * m.dot(&up), c)
                });
                at_cop[k][f] = feet[k][f].is_some();
            }
        }
    }
}
