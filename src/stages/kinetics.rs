//! Stage `kinetics`: 3-D inverse dynamics (METHODS.md §2), bottom-up from the feet, the free
//! ends (hands, head) down to the lumbar joint.
//!
//! - Segment masses, centres of mass and cylinder inertias (2.3) from the body mass and each
//!   segment's measured length (median over the trial) with the configured table.
//! - The ground reaction on each foot (`kinetics.grf_source`): the measured plates
//!   ([`crate::dynamics::plate_feet`]: plate-to-foot assignment, doubtful frames unknown), the
//!   kinematic estimate of stage `grf_estimate` (METHODS.md §3), or, by default, the plates where
//!   a foot is on one and the estimate where it is on the floor off the plates (or the session
//!   has none). Each leg joint's load says which it used ([`GroundSource`]); a foot with neither
//!   is unknown at that frame, never zero, so its leg's loads are invalid there.
//! - A held object (`session.held_object`, e.g. a lifted box) is an external load on the holding
//!   segments: −(m/n)(a − g) on each of the n, at its centre of mass ([`held_object_loads`]).
//! - Untracked segments (e.g. arms in a lower-body set) make the loads that depend on them
//!   unknown; they get nominal inertias only so the solver's inputs are complete.

use crate::body::marker_model::SegmentFrames;
use crate::body::segments::SegmentId;
use crate::dynamics::body_model::{BodyModel, body_model, segment_by_id};
use crate::dynamics::chain::{BodyMotion, ExternalLoad, ExternalLoads, JointLoads, bottom_up, top_down};
use crate::dynamics::plate_feet::{AssignOptions, PlateFeet, assign_session_plates};
use crate::dynamics::{JointId, Side, Wrench, gravity};
use crate::gait::estimate::EstimatedGrf;
use crate::pipeline::config::GrfSource;
use crate::pipeline::products::{GroundSource, JointLoadSeries};
use crate::pipeline::{Config, Derived, Product, Section, Stage, StageError, StageInputs, StageOutput};
use crate::session::{Axis, HeldObject, Session, TimeBase, Vec3, nan3};

pub struct Kinetics;

const NAME: &str = "kinetics";
/// Fewest marker frames the segment kinematics can be differentiated over (central differences
/// need a neighbour on each side).
const MIN_FRAMES: usize = 3;

fn failed(what: String) -> StageError {
    StageError::Failed { stage: NAME, what }
}

/// The body model ([`crate::dynamics::body_model`]) with `[kinetics]`' segment table and masses.
fn configured_body_model(
    mass: f64,
    segments: &[SegmentFrames],
    config: &Config,
    lump_untracked: bool,
) -> Result<BodyModel, String> {
    body_model(mass, segments, config.kinetics.segment_table.table(), &config.kinetics.segment_mass_kg, lump_untracked)
}

/// The plate-to-foot settings of `[kinetics]` ([`crate::dynamics::plate_feet`]).
fn assign_options(config: &Config, session: &Session) -> AssignOptions {
    AssignOptions {
        max_distance_m: config.kinetics.plate_foot_max_distance_m,
        max_contact_s: config.kinetics.max_plate_contact_s,
        vertical: session.meta.lab.vertical,
    }
}

/// The ground reaction on each foot per frame, and where it came from (`kinetics.grf_source`):
/// the plates' load ([`assign_session_plates`]), the kinematic estimate, or the plates where a foot is on
/// one and the estimate elsewhere; frames the plates make doubtful stay unknown.
pub(crate) struct FootGround {
    pub wrenches: [Vec<Option<Wrench>>; 2],
    pub source: [Vec<GroundSource>; 2],
    /// Doubtful plate spans (stage warnings).
    pub faults: Vec<String>,
}

fn foot_ground(
    session: &Session,
    time: &TimeBase,
    feet: [Option<&SegmentFrames>; 2],
    config: &Config,
    estimate: Option<&EstimatedGrf>,
    notes: &mut Vec<String>,
) -> Result<FootGround, StageError> {
    let n = time.len;
    let source = config.kinetics.grf_source;
    let estimate = match estimate {
        Some(e) if e.time.len == n && e.feet.iter().all(|f| f.len() == n) => Some(e),
        Some(e) => {
            return Err(failed(format!("the GRF estimate has {} frames, the segments {n}", e.time.len)));
        }
        None => None,
    };
    let plates = match source {
        GrfSource::Estimated => PlateFeet::none(n),
        GrfSource::Plates | GrfSource::PlatesThenEstimated => {
            let options = assign_options(config, session);
            let p = assign_session_plates(session, time, feet, options, config.kinetics.force_cutoff_hz, notes)
                .map_err(failed)?;
            if !session.force_plates.is_empty() && config.kinetics.force_cutoff_hz > 0.0 {
                notes.push(format!("force plates low-passed at {} Hz", config.kinetics.force_cutoff_hz));
            }
            p
        }
    };
    let fallback = match (source, estimate) {
        (GrfSource::Plates, _) => None,
        (_, Some(e)) => Some(e),
        (GrfSource::Estimated, None) => {
            return Err(StageError::MissingInput {
                stage: NAME,
                what: "kinetics.grf_source = \"estimated\" needs the GRF estimate: enable stages gait_events and grf_estimate (they need a walk)".into(),
            });
        }
        (GrfSource::PlatesThenEstimated, None) if session.force_plates.is_empty() => {
            return Err(StageError::MissingInput {
                stage: NAME,
                what: "no ground reaction: the session has no force plates and no GRF estimate (stages gait_events, grf_estimate)".into(),
            });
        }
        (GrfSource::PlatesThenEstimated, None) => {
            notes.push("no GRF estimate in this run: ground reactions from the plates only".into());
            None
        }
    };
    let mut wrenches = [vec![None; n], vec![None; n]];
    let mut from = [vec![GroundSource::None; n], vec![GroundSource::None; n]];
    for k in 0..2 {
        for f in 0..n {
            if let Some(w) = plates.wrenches[k][f] {
                wrenches[k][f] = Some(w);
                from[k][f] = GroundSource::Plates;
            } else if !plates.doubtful[k][f]
                && let Some(w) = fallback.and_then(|e| e.feet[k][f])
            {
                wrenches[k][f] = Some(w);
                from[k][f] = GroundSource::Estimated;
            }
        }
        let count = |s: GroundSource| from[k].iter().filter(|x| **x == s).count();
        let doubtful = plates.doubtful[k].iter().filter(|d| **d).count();
        notes.push(format!(
            "{} foot ground reaction ({}): plates {} frames, estimate {} frames, doubtful plate frames {doubtful}, unknown {} of {n}",
            if k == 0 { "left" } else { "right" },
            source.as_str(),
            count(GroundSource::Plates),
            count(GroundSource::Estimated),
            count(GroundSource::None),
        ));
    }
    Ok(FootGround { wrenches, source: from, faults: plates.faults.iter().map(|f| f.to_string()).collect() })
}

/// Name of the combined hip load in the top-down series ([`inverse_dynamics_both`]).
pub const HIPS: &str = "hips";

/// Copies the loads of `joints` into a frame-major series (all other slots invalid).
/// `ground`: each foot's ground-reaction source per frame, for the leg joints (bottom-up); `None`
/// for a solution that uses no ground reaction.
fn load_series(
    time: TimeBase,
    solution: &str,
    names: Vec<String>,
    loads: &JointLoads,
    motion: &BodyMotion,
    ground: Option<&[Vec<GroundSource>; 2]>,
) -> JointLoadSeries {
    let nj = names.len();
    let mut series = JointLoadSeries {
        time,
        solution: solution.into(),
        names,
        force: vec![nan3(); time.len * nj],
        moment: vec![nan3(); time.len * nj],
        moment_local: vec![nan3(); time.len * nj],
        valid: vec![false; time.len * nj],
        source: vec![GroundSource::None; time.len * nj],
    };
    for (k, j) in JointId::ALL.iter().enumerate() {
        let joint_loads = loads.get(*j);
        let local = loads.anatomical_moments(*j, motion);
        let leg = match j {
            JointId::Ankle(s) | JointId::Knee(s) | JointId::Hip(s) => {
                ground.map(|g| &g[usize::from(*s == Side::Right)])
            }
            _ => None,
        };
        for f in 0..time.len {
            let i = f * nj + k;
            if let Some(l) = joint_loads.get(f).filter(|l| l.valid) {
                series.force[i] = l.force;
                series.moment[i] = l.moment;
                series.valid[i] = true;
                series.source[i] = leg.and_then(|g| g.get(f).copied()).unwrap_or_default();
                if let Some(Some(a)) = local.get(f) {
                    series.moment_local[i] = Vec3::new(a.flexion_extension, a.abduction_adduction, a.axial_rotation);
                }
            }
        }
    }
    series
}

/// Inverse dynamics of `segments` with the session's plates (no estimate: `grf_source =
/// "estimated"` is refused, `plates_then_estimated` uses the plates only): the bottom-up series
/// and the notes (doubtful plate spans among them).
#[cfg(test)]
pub fn inverse_dynamics(
    session: &Session,
    segments: &[SegmentFrames],
    config: &Config,
) -> Result<(JointLoadSeries, Vec<String>), StageError> {
    inverse_dynamics_both(session, segments, config, None).map(|(b, _, mut notes, faults)| {
        notes.extend(faults);
        (b, notes)
    })
}

/// Both solutions of the same body model, with the ground reactions of `kinetics.grf_source`
/// (`estimate`: stage `grf_estimate`'s, when it ran), the notes and the doubtful plate spans
/// (warnings):
/// - `bottom_up` (`/kinetics/joints`): the legs from the plates up, the upper body from the free
///   ends down (see the module doc);
/// - `top_down` (`/kinetics/joints_top_down`): everything from the free ends (hands, head) down
///   to the pelvis, no plate used ([`top_down`]), with untracked upper-body segments lumped on
///   their proximal neighbour (see [`body_model`]). With every upper-body segment tracked, its
///   wrists, elbows, shoulders, neck and lumbar are the same as bottom-up's (same solver, same
///   order); with a lower-body set they are known here only; the per-side hips, knees and ankles
///   are invalid (from above, the load on the two thighs cannot be split without a model of the
///   ground contact); an extra joint [`HIPS`] holds the combined load the pelvis exerts on both
///   thighs (the sum of the two hip loads), about the midpoint of the hip joint centres, lab
///   frame (`moment_local` NaN). Compare it with the sum of bottom-up's `hip_l` and `hip_r`
///   moved to that point: the gap is the pelvis residual.
pub fn inverse_dynamics_both(
    session: &Session,
    segments: &[SegmentFrames],
    config: &Config,
    estimate: Option<&EstimatedGrf>,
) -> Result<(JointLoadSeries, JointLoadSeries, Vec<String>, Vec<String>), StageError> {
    let mass = session.meta.subject.body_mass.ok_or(StageError::MissingInput {
        stage: NAME,
        what: "needs the subject's body mass: the session has none; set subject.body_mass_kg in the configuration"
            .into(),
    })?;
    let first = segments.first().ok_or_else(|| failed("no segments".into()))?;
    let time = first.time;
    let by_id = |id: SegmentId| segment_by_id(segments, id);
    let mut notes = Vec::new();
    let BodyModel { inertia, motion, .. } = configured_body_model(mass, segments, config, false).map_err(failed)?;

    let feet = [by_id(SegmentId::Foot(Side::Left)), by_id(SegmentId::Foot(Side::Right))];
    let FootGround { wrenches: [left, right], source, faults } =
        foot_ground(session, &time, feet, config, estimate, &mut notes)?;
    let mut external = ExternalLoads::feet(left, right);
    if let Some(object) = &session.meta.held_object {
        external = held_object_loads(external, object, &motion, session.meta.lab.vertical, &mut notes)?;
    }
    let solved =
        bottom_up(&motion, &inertia, &external, session.meta.lab.vertical).map_err(|e| failed(e.to_string()))?;

    let names: Vec<String> = JointId::ALL.iter().map(|j| j.short_name()).collect();
    let series = load_series(time, "bottom_up", names.clone(), &solved.loads, &motion, Some(&source));

    // From above, untracked upper-body segments ride on their proximal neighbour (as in stage
    // grf_estimate), so a lower-body marker set still gives the hips.
    let lumped = configured_body_model(mass, segments, config, true).map_err(failed)?;
    let td = top_down(&lumped.motion, &lumped.inertia, &external, session.meta.lab.vertical)
        .map_err(|e| failed(e.to_string()))?;
    let mut td_names = names;
    td_names.push(HIPS.into());
    let mut top = load_series(time, "top_down", td_names, &td.loads, &lumped.motion, None);
    let nj = top.names.len();
    let k = nj - 1;
    for (f, hips) in td.hips.iter().enumerate() {
        let (Some(w), Some(mid)) = (hips, lumped.motion.mid_hip(f)) else { continue };
        let about = w.about(mid);
        let i = f * nj + k;
        top.force[i] = about.force;
        top.moment[i] = about.moment;
        top.valid[i] = true;
    }
    Ok((series, top, notes, faults))
}

/// Adds a held object's load to the holding segments: a point mass at each holding segment's
/// centre of mass, moving with it, so each of the `n` segments carries −(m/n)(a − g), with `a`
/// the segment's centre-of-mass acceleration (a static hold: m·g/n downwards on each).
pub(crate) fn held_object_loads(
    external: ExternalLoads,
    object: &HeldObject,
    motion: &BodyMotion,
    vertical: Axis,
    notes: &mut Vec<String>,
) -> Result<ExternalLoads, StageError> {
    if !(object.mass.is_finite() && object.mass >= 0.0) {
        return Err(failed(format!("held object mass {} kg is not a non-negative number", object.mass)));
    }
    let mut ids = Vec::new();
    for name in &object.segments {
        let id = SegmentId::from_short_name(name)
            .ok_or_else(|| failed(format!("held object: unknown segment {name:?} (expected e.g. hand_l, hand_r)")))?;
        ids.push(id);
    }
    if ids.is_empty() {
        return Err(failed("held object: no holding segment".into()));
    }
    let share = object.mass / ids.len() as f64;
    let g = gravity(vertical);
    let mut external = external;
    for id in &ids {
        let loads: Vec<Option<Wrench>> = (0..motion.frames())
            .map(|f| {
                let state = motion.state(*id, f)?;
                let w = Wrench::new(-share * (state.com_acceleration - g), Vec3::zeros(), state.com);
                w.is_finite().then_some(w)
            })
            .collect();
        external = external.with(*id, ExternalLoad::Measured(loads));
    }
    notes.push(format!("held object {} kg shared by {}", object.mass, object.segments.join(", ")));
    Ok(external)
}

impl Stage for Kinetics {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "3-D Newton–Euler inverse dynamics with the force plates and, off them, the GRF estimate"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::Segments, Product::BodyMass]
    }
    fn uses(&self) -> &'static [Product] {
        &[Product::ForcePlates, Product::EstimatedGrf]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::JointLoads]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::Kinetics]
    }
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        _inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let segments = derived.segments.as_deref().ok_or(StageError::not_provided(NAME, Product::Segments))?;
        // Velocities and accelerations need neighbours: a one-frame calibration trial has none.
        let frames = segments.first().map_or(0, |s| s.time.len);
        if frames < MIN_FRAMES {
            return Err(StageError::MissingInput {
                stage: NAME,
                what: format!(
                    "the markers hold {frames} frame(s); inverse dynamics needs at least {MIN_FRAMES} to differentiate"
                ),
            });
        }
        if config.kinetics.grf_source == GrfSource::Plates && session.force_plates.is_empty() {
            return Err(StageError::MissingInput {
                stage: NAME,
                what: "kinetics.grf_source = \"plates\" and the session has no force plates".into(),
            });
        }
        let (series, top, notes, warnings) =
            inverse_dynamics_both(session, segments, config, derived.estimated_grf.as_ref())?;
        Ok(StageOutput {
            derived: Derived { joint_loads: Some(series), joint_loads_top_down: Some(top), ..Derived::default() },
            warnings,
            notes,
        })
    }
}
