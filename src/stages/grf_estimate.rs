//! Stages `gait_events` and `grf_estimate`: contact events from the kinematics, then ground
//! reactions from the kinematics alone (METHODS.md §3).
//!
//! `grf_estimate`: the body model of the kinetics stage (untracked arms carried by the upper
//! trunk), [`top_down`] to the net load the pelvis exerts on both thighs, then per frame:
//! - single support: the swing leg's hip load from [`bottom_up`] with that foot free; the stance
//!   leg takes the rest, and [`leg_down_series`]-style descent gives its foot's ground reaction;
//!   the swing foot gets zero;
//! - double support: the split of [`crate::gait::split`] (`pivot`, the default; 2.20–2.21; Ren
//!   2008 on the hip load; `transition` on the ground force; `cop_lever`), each share taken down
//!   its own leg (each leg's own dynamics added). `pivot` and `transition` fix the trailing
//!   foot's ground force: the hip force handed to the trailing leg is its own dynamics' ground
//!   force (hip load zero) minus that target, the hip moment goes by the trailing vertical
//!   share, and the leading leg takes the rest of the pelvis's load, so the two feet always sum
//!   to the whole body's ground reaction;
//! - flight: both zero; unknown contact: unknown.
//!
//! Then where each foot's force acts (`grf_estimate.cop`): `foot_contact_pivot` (the default)
//! moves it to the CoP of [`crate::gait::foot_cop`] (between heel and toe by their lift) and
//! turns the force's line through the virtual pivot [`PIVOT_ABOVE_COM_M`] above the centre of
//! mass, the vertical force kept (in double support the lateral force stays the split's; in
//! single support `grf_estimate.single_support_lateral` takes the pivot line's, the dynamics'
//! m·a_ML less the swing leg's, or by default their mean);
//! the heel and toe points and the CoP's place between them are [`crate::stages::grf_cop`]'s
//! (`grf_estimate.foot_points`, `grf_estimate.roll_over`);
//! `foot_contact` moves it only; `dynamics` keeps the point where the wrench's horizontal
//! moment vanishes. Measured on the 7 walks of issue 16 (`tests/internal/kinetics_grf_source.rs`,
//! `tests/internal/grf_estimate.rs`): the CoP's AP error against the plates' drops from 35–154 mm
//! RMS (`dynamics`) to 16–38 mm, and the sagittal moments solved from the estimate follow the
//! plate-based ones much closer at the hip and ankle (see those tests for the figures).
//!
//! The whole-body centre of mass for 2.20–2.21 is the mass-weighted mean of the segments'.
//!
//! Anteroposterior and mediolateral are the trial's walking direction and its left; on a curved
//! walk (a turn: [`crate::gait::events::stride_directions`]) they follow the progression of each
//! stride, frame by frame (`EstimatedGrf::forward`), so the split's and the pivot line's lateral
//! force is the walker's own after the turn; a straight walk keeps the one direction (its
//! estimate is bit-identical to the one-direction estimate, `tests/internal/grf_turns.rs`).

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::body_model::{BodyModel, body_model, segment_by_id};
use crate::dynamics::chain::{ExternalLoad, ExternalLoads, bottom_up, leg_down, top_down};
use crate::dynamics::{JointId, SegmentId, Side, Wrench};
use crate::gait::end_contact::{EndRule, fill_ends};
use crate::gait::estimate::as_plate;
use crate::gait::events::{
    Directions, EventMethod, GaitEvents, curved_walk_note, detect_events, side_index, stride_directions_of,
};
use crate::gait::split::{
    Phase, SplitMethod, TransitionRules, com_leading_share, lever_share, phases, pivot_trailing_force, remainder,
    ren_trailing, split_double,
};
use crate::pipeline::config::{CopModel, EndContact, EventDetection};
use crate::pipeline::{Config, Derived, Product, Section, Stage, StageError, StageInputs, StageOutput};
use crate::session::{Session, Vec3, nan3};
use crate::stages::grf_cop::CopPlacement;

pub use crate::gait::estimate::EstimatedGrf;

/// The body model of `[kinetics]`' table and masses, untracked upper-body segments lumped on
/// their proximal neighbour ([`crate::dynamics::body_model`]).
fn configured_body_model(mass: f64, segments: &[SegmentFrames], config: &Config) -> Result<BodyModel, StageError> {
    body_model(mass, segments, config.kinetics.segment_table.table(), &config.kinetics.segment_mass_kg, true)
        .map_err(|e| failed(NAME, e))
}

pub struct GaitEventsStage;
pub struct GrfEstimate;

/// `pivot`: the virtual pivot's height above the whole-body centre of mass (m), the weight of
/// the transition-curve prior, and the leading foot's support point (heel) as a fraction of the
/// ankle-to-toe length behind the ankle centre. Chosen on the 4 biomechZoo walks (pivot 0.1 or
/// 0.2 m, weight 0.05 or 0.2, heel 0 or −0.2, toe 0.8 or 1), checked on the 3 OpenSim walks
/// (`tests/internal/grf_estimate.rs`).
pub(crate) const PIVOT_ABOVE_COM_M: f64 = 0.2;
const PIVOT_PRIOR_WEIGHT: f64 = 0.05;
const PIVOT_HEEL: f64 = crate::gait::foot_cop::FIXED_HEEL;

const EVENTS: &str = "gait_events";
const NAME: &str = "grf_estimate";

fn other_side(s: Side) -> Side {
    if s == Side::Left { Side::Right } else { Side::Left }
}

fn failed(stage: &'static str, what: String) -> StageError {
    StageError::Failed { stage, what }
}

/// The pelvis centre track ([`crate::gait::events::pelvis_track`]).
fn pelvis_track(segments: &[SegmentFrames]) -> Option<(Vec<Vec3>, Vec<bool>)> {
    crate::gait::events::pelvis_track(segments)
}

/// Kinematic events from the segment frames (both feet and the pelvis needed).
pub fn gait_events(session: &Session, segments: &[SegmentFrames], config: &Config) -> Result<GaitEvents, StageError> {
    let missing = |what: &str| StageError::MissingInput { stage: EVENTS, what: what.into() };
    let left = segment_by_id(segments, SegmentId::Foot(Side::Left)).ok_or_else(|| missing("no left foot segment"))?;
    let right =
        segment_by_id(segments, SegmentId::Foot(Side::Right)).ok_or_else(|| missing("no right foot segment"))?;
    let (pelvis, valid) = pelvis_track(segments).ok_or_else(|| missing("no pelvis segment"))?;
    let vertical = session.meta.lab.vertical;
    let directions = Directions::detect(&pelvis, &valid, vertical, session.meta.lab.walking)
        .or_else(|| Directions::from_feet([left, right], vertical))
        .ok_or_else(|| missing("no walking direction: the pelvis travels less than 0.5 m and the feet have no pose"))?;
    let speed_m_s = config.grf_estimate.foot_speed_threshold_m_s;
    let method = match config.grf_estimate.event_method {
        EventDetection::Zeni => EventMethod::Zeni,
        EventDetection::Velocity => EventMethod::Velocity { speed_m_s },
        EventDetection::Hybrid => EventMethod::Hybrid { speed_m_s },
    };
    Ok(detect_events([left, right], &pelvis, &valid, directions, method))
}

/// Ground reactions from kinematics alone (module doc). `mass`: body mass (kg).
pub fn estimate_grf(
    session: &Session,
    segments: &[SegmentFrames],
    events: &GaitEvents,
    config: &Config,
    mass: f64,
) -> Result<EstimatedGrf, StageError> {
    estimate_grf_counted(session, segments, events, config, mass).map(|(grf, _)| grf)
}

/// [`estimate_grf`], with the number of double-support frames where the chosen split was
/// undefined (`pivot`, `transition`, `cop_lever`: a point or force missing or degenerate) and the
/// time-fraction share was used instead; the stage turns a non-zero count into a warning.
pub fn estimate_grf_counted(
    session: &Session,
    segments: &[SegmentFrames],
    events: &GaitEvents,
    config: &Config,
    mass: f64,
) -> Result<(EstimatedGrf, usize), StageError> {
    // On a curved walk the anteroposterior and mediolateral axes follow each stride.
    let forward = stride_directions_of(segments, &events.time, &events.directions);
    estimate_along(session, segments, events, config, mass, forward)
}

/// [`estimate_grf_counted`] with the progression direction per frame `forward`
/// ([`stride_directions_of`]); empty: the trial's one direction everywhere, also on a curved
/// walk (how the estimate was made before the axes followed each stride).
pub fn estimate_along(
    session: &Session,
    segments: &[SegmentFrames],
    events: &GaitEvents,
    config: &Config,
    mass: f64,
    forward: Vec<Vec3>,
) -> Result<(EstimatedGrf, usize), StageError> {
    let split = config.grf_estimate.split;
    let vertical = session.meta.lab.vertical;
    let model = configured_body_model(mass, segments, config)?;
    let (motion, inertia) = (&model.motion, &model.inertia);
    let n = motion.frames();
    if events.time.len != n {
        return Err(failed(NAME, format!("gait events have {} frames, the segments {n}", events.time.len)));
    }
    let td =
        top_down(motion, inertia, &ExternalLoads::unknown_feet(), vertical).map_err(|e| failed(NAME, e.to_string()))?;
    let free_feet = ExternalLoads::unknown_feet()
        .with(SegmentId::Foot(Side::Left), ExternalLoad::Free)
        .with(SegmentId::Foot(Side::Right), ExternalLoad::Free);
    let swing = bottom_up(motion, inertia, &free_feet, vertical).map_err(|e| failed(NAME, e.to_string()))?;
    let swing_hip = |side: Side, f: usize| -> Option<Wrench> {
        let c = motion.centre(JointId::Hip(side), f)?;
        swing.loads.get(JointId::Hip(side)).get(f)?.to_wrench(c)
    };

    // Whole-body centre of mass.
    let total: f64 = model.poses.iter().filter(|(_, p)| p.is_some()).map(|(id, _)| inertia[id].mass).sum();
    let com: Vec<Vec3> = (0..n)
        .map(|f| {
            let mut sum = Vec3::zeros();
            for (id, p) in model.poses.iter() {
                let Some(p) = p else { continue };
                if !p.valid.get(f).copied().unwrap_or(false) {
                    return nan3();
                }
                sum += p.com[f] * inertia[id].mass;
            }
            sum / total
        })
        .collect();

    let contact = match config.grf_estimate.contact_at_ends {
        EndContact::Unknown => events.contact.clone(),
        rule => contact_with_ends(segments, events, config.grf_estimate.foot_speed_threshold_m_s, rule),
    };
    let phase = phases(&contact);
    let trial = events.directions;
    let down = |side: Side, f: usize, hip: &Wrench| -> Option<Wrench> {
        leg_down(motion, inertia, side, f, hip, vertical).ok().flatten().map(|l| l.ground)
    };
    let foot_zero = |side: Side, f: usize| motion.centre(JointId::Ankle(side), f).map(Wrench::zero_at);
    let floor = config.grf_estimate.floor_height_m;
    // A point along the foot from the ankle centre (0) to the toe (1); negative: behind the ankle.
    let along_foot = |side: Side, f: usize, k: f64| -> Option<Vec3> {
        let foot = segment_by_id(segments, SegmentId::Foot(side))?;
        foot.valid.get(f).copied().unwrap_or(false).then(|| foot.proximal[f] + (foot.distal[f] - foot.proximal[f]) * k)
    };
    // Points of support for the lever rule: ankle (heel strike) and toe (push-off) per foot.
    let feet_support = |side: Side, f: usize, leading: bool| -> Option<Vec3> {
        if leading {
            return motion.centre(JointId::Ankle(side), f);
        }
        along_foot(side, f, 1.0)
    };
    let rules = TransitionRules::default();
    let on_floor = |p: Vec3| p - trial.up * (p.dot(&trial.up) - floor);
    let mut feet: [Vec<Option<Wrench>>; 2] = [vec![None; n], vec![None; n]];
    let mut fallbacks = 0usize;
    for f in 0..n {
        let Some(hips) = td.hips.get(f).copied().flatten() else {
            continue;
        };
        let dirs = trial.at(&forward, f);
        let result: [Option<Wrench>; 2] = match phase[f] {
            Phase::Single(stance) => {
                let other = other_side(stance);
                let stance_w = swing_hip(other, f).and_then(|sw| down(stance, f, &remainder(&hips, &sw)));
                let mut r = [None, None];
                r[side_index(stance)] = stance_w;
                r[side_index(other)] = foot_zero(other, f);
                r
            }
            Phase::Double { leading, start, end } => {
                let trailing = other_side(leading);
                let tau = (f - start) as f64 / (end - start).max(1) as f64;
                let (lead_hip, trail_hip) = match (split, td.hips.get(start).copied().flatten()) {
                    (SplitMethod::Ren2008, Some(h0)) => {
                        let t = ren_trailing(&h0, &hips, tau, &dirs);
                        (remainder(&hips, &t), t)
                    }
                    (SplitMethod::Pivot, _) => {
                        let z = Wrench::zero_at(hips.point);
                        let now = down(leading, f, &hips).zip(down(trailing, f, &z)).map(|(a, b)| a.plus(&b));
                        let supports = (along_foot(leading, f, PIVOT_HEEL), along_foot(trailing, f, 1.0));
                        let target = match (now, supports) {
                            (Some(now), (Some(pl), Some(pt))) if com[f].iter().all(|x| x.is_finite()) => {
                                pivot_trailing_force(
                                    &now.force,
                                    &(com[f] + dirs.up * PIVOT_ABOVE_COM_M),
                                    &on_floor(pl),
                                    &on_floor(pt),
                                    rules.vertical_share(tau),
                                    PIVOT_PRIOR_WEIGHT,
                                    Some(0.0),
                                    &dirs,
                                )
                            }
                            _ => None,
                        };
                        match (target, down(trailing, f, &z)) {
                            (Some(target), Some(g0)) => {
                                let share =
                                    (target.dot(&dirs.up) / now.map_or(1.0, |w| w.force.dot(&dirs.up))).clamp(0.0, 1.0);
                                let trail = Wrench::new(g0.force - target, hips.moment * share, hips.point);
                                (remainder(&hips, &trail), trail)
                            }
                            _ => {
                                fallbacks += 1;
                                split_double(&hips, tau)
                            }
                        }
                    }
                    (SplitMethod::Transition, Some(h0)) => {
                        let total = |g: usize, h: &Wrench| -> Option<Wrench> {
                            let z = Wrench::zero_at(h.point);
                            Some(down(leading, g, h)?.plus(&down(trailing, g, &z)?))
                        };
                        let zero = Wrench::zero_at(hips.point);
                        match (total(f, &hips), total(start, &h0), down(trailing, f, &zero)) {
                            (Some(now), Some(first), Some(g0)) => {
                                let target = rules.trailing_force(&now.force, &first.force, tau, &dirs);
                                // The leg's ground force is its own dynamics minus the hip force.
                                let trail =
                                    Wrench::new(g0.force - target, hips.moment * rules.vertical_share(tau), hips.point);
                                (remainder(&hips, &trail), trail)
                            }
                            _ => {
                                fallbacks += 1;
                                split_double(&hips, tau)
                            }
                        }
                    }
                    (SplitMethod::CopLever, _) => {
                        let share = lever_hip_share(&down, &feet_support, leading, f, &hips, &dirs, vertical, floor)
                            .unwrap_or_else(|| {
                                fallbacks += 1;
                                tau
                            });
                        split_double(&hips, share)
                    }
                    _ => {
                        let towards = match (
                            motion.centre(JointId::Ankle(leading), start),
                            motion.centre(JointId::Ankle(trailing), start),
                        ) {
                            (Some(a), Some(b)) if (a - b).dot(&dirs.lateral) < 0.0 => -1.0,
                            _ => 1.0,
                        };
                        let share = com_leading_share(&com[start], &com[f], &com[end], &dirs, towards, tau);
                        split_double(&hips, share)
                    }
                };
                let mut r = [None, None];
                r[side_index(leading)] = down(leading, f, &lead_hip);
                r[side_index(trailing)] = down(trailing, f, &trail_hip);
                r
            }
            Phase::Flight => [foot_zero(Side::Left, f), foot_zero(Side::Right, f)],
            Phase::Unknown => [None, None],
        };
        feet[0][f] = result[0];
        feet[1][f] = result[1];
    }
    let mut at_cop = [vec![false; n], vec![false; n]];
    for k in 0..2 {
        for f in 0..n {
            if let Some(w) = feet[k][f]
                && let Some(c) = w.at_centre_of_pressure(vertical, floor, config.grf_estimate.cop_min_force_n)
            {
                feet[k][f] = Some(c);
                at_cop[k][f] = true;
            }
        }
    }
    if config.grf_estimate.cop != CopModel::Dynamics {
        let foot = |side: Side| segment_by_id(segments, SegmentId::Foot(side));
        let feet_segments = [foot(Side::Left), foot(Side::Right)];
        let pivot = com.iter().map(|c| c + trial.up * PIVOT_ABOVE_COM_M).collect::<Vec<_>>();
        let place = CopPlacement {
            config: &config.grf_estimate,
            directions: &trial,
            forward: &forward,
            phase: &phase,
            pivot: &pivot,
        };
        place.apply(feet_segments, &contact, events.time.rate.0, &mut feet, &mut at_cop);
    }
    let plates =
        [as_plate("left", events.time, &feet[0], &at_cop[0]), as_plate("right", events.time, &feet[1], &at_cop[1])];
    Ok((
        EstimatedGrf { time: events.time, split, directions: trial, forward, feet, at_cop, phase, com, plates },
        fallbacks,
    ))
}

/// Each foot's contact of `events` with the frames at the record's ends filled by `rule`
/// ([`crate::gait::end_contact`]); `Unknown` leaves them unknown.
fn contact_with_ends(
    segments: &[SegmentFrames],
    events: &GaitEvents,
    speed_m_s: f64,
    rule: EndContact,
) -> [Vec<Option<bool>>; 2] {
    let feet =
        [segment_by_id(segments, SegmentId::Foot(Side::Left)), segment_by_id(segments, SegmentId::Foot(Side::Right))];
    let (Some(left), Some(right)) = (feet[0], feet[1]) else {
        return events.contact.clone();
    };
    let rule = match rule {
        EndContact::Unknown => return events.contact.clone(),
        EndContact::FootSpeed => EndRule::FootSpeed,
        EndContact::NearestEvent => EndRule::NearestEvent,
        EndContact::StrideTiming => EndRule::StrideTiming,
    };
    fill_ends(events, [left, right], pelvis_track(segments), speed_m_s, rule)
}

/// The hip-load share of the leading leg for the `cop_lever` split (see [`crate::gait::split`]):
/// the whole body's ground reaction is the same for any split, so it is taken down both legs
/// with the hip load on the leading one; its centre of pressure gives the leading foot's vertical
/// share by [`lever_share`], and the hip share is chosen so that the leading foot's vertical
/// reaction (affine in the share) meets it.
#[allow(clippy::too_many_arguments)]
fn lever_hip_share(
    down: &dyn Fn(Side, usize, &Wrench) -> Option<Wrench>,
    support: &dyn Fn(Side, usize, bool) -> Option<Vec3>,
    leading: Side,
    f: usize,
    hips: &Wrench,
    dirs: &Directions,
    vertical: crate::session::Axis,
    floor: f64,
) -> Option<f64> {
    let trailing = other_side(leading);
    let none = Wrench::zero_at(hips.point);
    let lead_all = down(leading, f, hips)?;
    let lead_none = down(leading, f, &none)?;
    let trail_none = down(trailing, f, &none)?;
    let total = lead_all.plus(&trail_none);
    let cop = total.at_centre_of_pressure(vertical, floor, 50.0)?;
    let share_v = lever_share(&cop.point, &support(leading, f, true)?, &support(trailing, f, false)?, dirs)?;
    let up = dirs.up;
    let (v_all, v_none) = (lead_all.force.dot(&up), lead_none.force.dot(&up));
    let slope = v_all - v_none;
    if !slope.is_finite() || slope.abs() < 1.0 {
        return None;
    }
    let s = (share_v * total.force.dot(&up) - v_none) / slope;
    s.is_finite().then(|| s.clamp(0.0, 1.0))
}

/// The segment poses a stage declares it needs (the runner checked they were made): those at
/// `grf_estimate.marker_cutoff_hz` ([`Derived::estimate_segments`]), so that the events and the
/// estimate do not move with `kinematics.cutoff_method` and `cutoff_hz`.
fn segments_of<'a>(derived: &'a Derived, stage: &'static str) -> Result<&'a [SegmentFrames], StageError> {
    derived.estimate_segments().ok_or(StageError::not_provided(stage, Product::Segments))
}

impl Stage for GaitEventsStage {
    fn name(&self) -> &'static str {
        EVENTS
    }
    fn about(&self) -> &'static str {
        "touch-down and toe-off per foot from the kinematics"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::Segments]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::GaitEvents]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::GrfEstimate]
    }
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        _inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let segments = segments_of(derived, EVENTS)?;
        let events = gait_events(session, segments, config)?;
        let mut notes =
            vec![format!("{} events, walking along {}", events.events.len(), events.directions.forward_axis_name())];
        let forward = stride_directions_of(segments, &events.time, &events.directions);
        notes.extend(curved_walk_note(&forward, &events.directions));
        Ok(StageOutput {
            derived: Derived { gait_events: Some(events), ..Derived::default() },
            warnings: Vec::new(),
            notes,
        })
    }
}

impl Stage for GrfEstimate {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "ground reaction forces from kinematics alone (top-down, double-support split)"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::Segments, Product::GaitEvents, Product::BodyMass]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::EstimatedGrf]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::GrfEstimate, Section::Kinetics]
    }
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        _inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let segments = segments_of(derived, NAME)?;
        let events = derived.gait_events.as_ref().ok_or(StageError::not_provided(NAME, Product::GaitEvents))?;
        let mass = session.meta.subject.body_mass.ok_or(StageError::not_provided(NAME, Product::BodyMass))?;
        let (grf, fallbacks) = estimate_grf_counted(session, segments, events, config, mass)?;
        let warnings = if fallbacks > 0 {
            vec![format!(
                "split {}: on {fallbacks} double-support frames the split was undefined (a support point, the \
                 centre of mass or the vertical force missing or degenerate); those frames share the hip load by \
                 the time fraction of double support instead",
                grf.split.as_str()
            )]
        } else {
            Vec::new()
        };
        Ok(StageOutput {
            derived: Derived { estimated_grf: Some(grf), ..Derived::default() },
            warnings,
            notes: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::events::GaitEvents;
    use crate::pipeline::config::SingleSupportLateral;
    use crate::session::TimeBase;
    use crate::units::{Hz, Seconds};
    use nalgebra::Matrix3;

    const N: usize = 60;
    const MASS: f64 = 70.0;
    const G: f64 = 9.80665;

    /// A body gliding rigidly at 1 m/s along +X (no acceleration: the ground carries exactly the
    /// body weight), left foot down over frames 0–39, right foot over 20–59.
    fn gliding_body() -> (Session, Vec<SegmentFrames>, GaitEvents) {
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), N);
        let seg = |id: SegmentId, p: [f64; 3], d: [f64; 3]| {
            let at =
                |q: [f64; 3]| -> Vec<Vec3> { (0..N).map(|f| Vec3::new(q[0] + f as f64 / 100.0, q[1], q[2])).collect() };
            SegmentFrames {
                name: id.short_name().into(),
                proximal_name: "p".into(),
                distal_name: "d".into(),
                time,
                origin: at(p),
                rotation: vec![Matrix3::identity(); N],
                proximal: at(p),
                distal: at(d),
                valid: vec![true; N],
            }
        };
        let mut segments = vec![
            seg(SegmentId::LowerTrunk, [0.0, 0.0, 1.1], [0.0, 0.0, 0.95]),
            seg(SegmentId::UpperTrunk, [0.0, 0.0, 1.1], [0.0, 0.0, 1.5]),
            seg(SegmentId::Head, [0.0, 0.0, 1.5], [0.0, 0.0, 1.75]),
        ];
        for (side, y) in [(Side::Left, 1.0), (Side::Right, -1.0)] {
            segments.push(seg(SegmentId::UpperArm(side), [0.0, 0.2 * y, 1.45], [0.0, 0.2 * y, 1.15]));
            segments.push(seg(SegmentId::Forearm(side), [0.0, 0.2 * y, 1.15], [0.0, 0.2 * y, 0.9]));
            segments.push(seg(SegmentId::Hand(side), [0.0, 0.2 * y, 0.9], [0.0, 0.2 * y, 0.8]));
            segments.push(seg(SegmentId::Thigh(side), [0.0, 0.1 * y, 0.95], [0.0, 0.1 * y, 0.5]));
            segments.push(seg(SegmentId::Shank(side), [0.0, 0.1 * y, 0.5], [0.0, 0.1 * y, 0.08]));
            segments.push(seg(SegmentId::Foot(side), [0.0, 0.1 * y, 0.08], [0.15, 0.1 * y, 0.0]));
        }
        let contact = [(0..N).map(|f| Some(f < 40)).collect(), (0..N).map(|f| Some(f >= 20)).collect()];
        let directions = Directions::new(Vec3::x(), crate::session::Axis::PosZ).unwrap();
        (Session::default(), segments, GaitEvents { time, directions, events: Vec::new(), contact })
    }

    fn vertical(w: &Option<Wrench>) -> f64 {
        w.map_or(f64::NAN, |w| w.force.z)
    }

    #[test]
    fn split_on_a_gliding_body_is_exact() {
        let (session, segments, events) = gliding_body();
        let mut config = Config::default();
        let model = configured_body_model(MASS, &segments, &config).unwrap();
        let leg = |s: Side| {
            G * [SegmentId::Thigh(s), SegmentId::Shank(s), SegmentId::Foot(s)]
                .iter()
                .map(|id| model.inertia[*id].mass)
                .sum::<f64>()
        };
        let total: f64 = SegmentId::ALL.iter().map(|id| model.inertia[*id].mass).sum::<f64>() * G;
        assert!((total - MASS * G).abs() < 1e-6 * total, "table masses sum to the body mass");
        let above = total - leg(Side::Left) - leg(Side::Right);

        config.grf_estimate.split = SplitMethod::Com;
        let grf = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        for f in 0..N {
            let (l, r) = (vertical(&grf.feet[0][f]), vertical(&grf.feet[1][f]));
            assert!((l + r - total).abs() < 1e-6, "frame {f}: {l} + {r} ≠ {total}");
            if f < 20 {
                assert_eq!(grf.phase[f], Phase::Single(Side::Left));
                assert!(r.abs() < 1e-9, "swing foot carries nothing");
            } else if f < 40 {
                // 2.20–2.21: the CoM travels uniformly along X, so the leading (right) share is
                // the time fraction; the right leg adds its own weight.
                let share = (f - 20) as f64 / 19.0;
                assert!((r - (share * above + leg(Side::Right))).abs() < 1e-6, "frame {f}: {r}");
            } else {
                assert!(l.abs() < 1e-9 && (r - total).abs() < 1e-6);
            }
        }
        config.grf_estimate.split = SplitMethod::Ren2008;
        let ren = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        for f in 20..40 {
            let tau = (f - 20) as f64 / 19.0;
            let trailing = 1.0 - 3.0 * tau * tau + 2.0 * tau.powi(3);
            let l = vertical(&ren.feet[0][f]);
            assert!((l - (trailing * above + leg(Side::Left))).abs() < 1e-6, "frame {f}: {l}");
        }
        // cop_lever: gliding uniformly, the whole body's CoP is under its centre of mass; the
        // leading (right) foot's vertical share is where that point lies from the left toe to the
        // right ankle.
        config.grf_estimate.split = SplitMethod::CopLever;
        let lever = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        for f in 20..40 {
            let x = f as f64 / 100.0;
            let (trail, lead) = (Vec3::new(x + 0.15, 0.1, 0.0), Vec3::new(x, -0.1, 0.0));
            let com = Vec3::new(lever.com[f].x, lever.com[f].y, 0.0);
            let share = ((com - trail).dot(&(lead - trail)) / (lead - trail).norm_squared()).clamp(0.0, 1.0);
            let r = vertical(&lever.feet[1][f]);
            assert!((r - share * total).abs() < 1e-6, "frame {f}: {r} vs {}", share * total);
        }
    }

    #[test]
    fn ground_force_splits_on_a_gliding_body() {
        let (session, segments, events) = gliding_body();
        let mut config = Config::default();
        config.grf_estimate.cop = CopModel::Dynamics;
        let total = MASS * G;
        // transition: the trailing (left) foot's vertical force is the cubic share of the whole
        // body's weight; nothing horizontal.
        config.grf_estimate.split = SplitMethod::Transition;
        let t = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        for f in 20..40 {
            let tau = (f - 20) as f64 / 19.0;
            let share = 1.0 - 3.0 * tau * tau + 2.0 * tau.powi(3);
            let (l, r) = (t.feet[0][f].unwrap().force, t.feet[1][f].unwrap().force);
            assert!((l.z - share * total).abs() < 1e-6 && (l.z + r.z - total).abs() < 1e-6, "frame {f}: {l} {r}");
            assert!(l.x.abs() < 1e-6 && l.y.abs() < 1e-6, "frame {f}: {l}");
        }
        // pivot (the default): the two feet carry the whole body's weight, each a non-negative
        // share, and the sagittal forces cancel (the body does not accelerate).
        config.grf_estimate.split = SplitMethod::Pivot;
        let p = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        assert_eq!(p.split, SplitMethod::Pivot);
        for f in 20..40 {
            let (l, r) = (p.feet[0][f].unwrap().force, p.feet[1][f].unwrap().force);
            assert!((l + r - Vec3::new(0.0, 0.0, total)).norm() < 1e-6, "frame {f}: {l} {r}");
            assert!(l.z >= -1e-9 && r.z >= -1e-9, "frame {f}: {l} {r}");
        }
        // foot_contact_pivot (the default): the same vertical forces; the feet never lift, so each
        // CoP is half-way from its heel point to its toe; in single support the force points from
        // there at the pivot 0.2 m above the centre of mass, in double support its lateral part
        // stays the split's.
        config.grf_estimate.cop = CopModel::FootContactPivot;
        config.grf_estimate.single_support_lateral = SingleSupportLateral::Pivot;
        let fc = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        // `single_support_lateral`: gliding, the dynamics' lateral force is zero, so `dynamics`
        // has none in single support and `mean` half the pivot's; the rest of the wrench as
        // `pivot`'s.
        for (choice, k) in [(SingleSupportLateral::Dynamics, 0.0), (SingleSupportLateral::Mean, 0.5)] {
            let mut c = config.clone();
            c.grf_estimate.single_support_lateral = choice;
            let m = estimate_grf(&session, &segments, &events, &c, MASS).unwrap();
            for f in 0..N {
                for side in 0..2 {
                    let (Some(a), Some(b)) = (fc.feet[side][f], m.feet[side][f]) else { continue };
                    let want = if (20..40).contains(&f) { a.force.y } else { k * a.force.y };
                    assert!((b.force.y - want).abs() < 1e-9, "{choice:?} frame {f}: {} vs {want}", b.force.y);
                    assert!((b.force.x - a.force.x).abs() < 1e-9 && (b.force.z - a.force.z).abs() < 1e-9);
                    assert!((b.point - a.point).norm() < 1e-12);
                }
            }
        }
        for f in 0..N {
            for k in 0..2 {
                let (a, b) = (p.feet[k][f].unwrap(), fc.feet[k][f]);
                if a.force.z < config.grf_estimate.cop_min_force_n {
                    continue;
                }
                let b = b.unwrap();
                assert!((a.force.z - b.force.z).abs() < 1e-9, "frame {f}");
                let x = f as f64 / 100.0;
                let y = if k == 0 { 0.1 } else { -0.1 };
                let cop = Vec3::new(x + 0.5 * (0.15 - 0.2 * 0.15), y, 0.0);
                assert!((b.point - cop).norm() < 1e-9, "frame {f}: {} vs {cop}", b.point);
                let d = fc.com[f] + Vec3::z() * PIVOT_ABOVE_COM_M - cop;
                if !(20..40).contains(&f) {
                    assert!((b.force - d * (b.force.z / d.z)).norm() < 1e-9, "frame {f}: {}", b.force);
                } else {
                    assert!((b.force.y - a.force.y).abs() < 1e-9, "frame {f}");
                    assert!((b.force.x - d.x * b.force.z / d.z).abs() < 1e-9, "frame {f}");
                }
                assert!(b.moment.x.abs() < 1e-9 && b.moment.y.abs() < 1e-9, "a free moment only");
            }
        }
    }

    /// `contact_at_ends = "foot_speed"`: the right foot's contact unknown over the first 5 frames
    /// (as before a first event) is taken from its speed (1 m/s, above the 0.8 m/s threshold:
    /// swing), so those frames get the single-support estimate they have with the contact
    /// known; with `unknown` they stay unknown.
    #[test]
    fn contact_at_the_ends_from_the_foot_speed() {
        let (session, segments, mut events) = gliding_body();
        let config = Config::default();
        let known = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        for f in 0..5 {
            events.contact[1][f] = None;
        }
        let unknown = estimate_grf(&session, &segments, &events, &config, MASS).unwrap();
        let mut c = config.clone();
        c.grf_estimate.contact_at_ends = EndContact::FootSpeed;
        let filled = estimate_grf(&session, &segments, &events, &c, MASS).unwrap();
        for f in 0..N {
            if f < 5 {
                assert_eq!(unknown.phase[f], Phase::Unknown);
                assert!(unknown.feet[0][f].is_none() && unknown.feet[1][f].is_none());
            }
            assert_eq!(filled.phase[f], known.phase[f], "frame {f}");
            assert_eq!(filled.feet[0][f], known.feet[0][f], "frame {f}");
            assert_eq!(filled.feet[1][f], known.feet[1][f], "frame {f}");
        }
    }

    /// `contact_at_ends = "nearest_event"` against `foot_speed` on a left foot standing still
    /// until frame 30, then moving at 1 m/s, with one event (touch-down at 0.05 s): before it the
    /// foot is in swing (the event says so; the speed never agrees, so it never flips), after it in
    /// contact until the speed crosses the threshold (frame 31), then in swing; `foot_speed`
    /// follows the speed alone. Frames 50–59 are untracked: unknown with both rules.
    #[test]
    fn contact_at_the_ends_from_the_nearest_event() {
        use crate::gait::events::{EventKind, GaitEvent};
        let (_, mut segments, mut events) = gliding_body();
        let n = events.time.len;
        for s in segments.iter_mut().filter(|s| s.name == SegmentId::Foot(Side::Left).short_name()) {
            for f in 0..n {
                let x = if f < 30 { 0.0 } else { (f - 30) as f64 / 100.0 };
                s.proximal[f] = Vec3::new(x, 0.1, 0.08);
                s.distal[f] = Vec3::new(x + 0.15, 0.1, 0.0);
                s.valid[f] = f < 50;
            }
        }
        events.events = vec![GaitEvent { side: Side::Left, kind: EventKind::TouchDown, time: 0.05 }];
        events.contact[0] = crate::gait::events::contact_from_events(&events.events, Side::Left, &events.time);
        assert!(events.contact[0].iter().all(Option::is_none));
        let near = contact_with_ends(&segments, &events, 0.8, EndContact::NearestEvent);
        let speed = contact_with_ends(&segments, &events, 0.8, EndContact::FootSpeed);
        for f in 0..n {
            let want = match f {
                0..5 => Some(false),
                5..=30 => Some(true),
                31..49 => Some(false),
                _ => None,
            };
            assert_eq!(near[0][f], want, "frame {f}");
            let by_speed = if f < 49 { Some(f <= 30) } else { None };
            assert_eq!(speed[0][f], by_speed, "frame {f}");
        }
        assert_eq!(near[1], events.contact[1], "a foot with its contact known keeps it");
    }

    /// What the stages cannot run without is declared, so the runner skips them (one message
    /// naming the product); run anyway, they fail naming it rather than panic.
    #[test]
    fn stages_declare_their_inputs() {
        assert_eq!(GaitEventsStage.needs(), [Product::Segments]);
        assert_eq!(GrfEstimate.needs(), [Product::Segments, Product::GaitEvents, Product::BodyMass]);
        let (config, inputs) = (Config::default(), StageInputs::default());
        let e = GaitEventsStage.run(&Session::default(), &Derived::default(), &inputs, &config).unwrap_err();
        assert!(e.to_string().contains("segment poses"), "{e}");
        let (session, segments, events) = gliding_body();
        let d = Derived { segments: Some(segments), gait_events: Some(events), ..Derived::default() };
        let e = GrfEstimate.run(&session, &d, &inputs, &config).unwrap_err();
        assert!(e.to_string().contains("body mass"), "{e}");
    }
}
