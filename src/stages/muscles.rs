//! Stage `muscles`: muscle forces of the three two-link limb models (thigh, lower leg, arm; both
//! sides) by the coordination-control hexagon model and by static optimisation (METHODS.md §4).
//!
//! Per frame and limb: the limb plane through the joint centres P, Q, E (the proximal segment's
//! proximal and distal points and the distal segment's distal point: hip–knee–ankle, knee–ankle–toe,
//! shoulder–elbow–wrist) ([`crate::muscle::limb_plane`]); the sagittal net moments `τ = M · n` of
//! `Derived::joint_loads`; then
//! - coordination control: `f = J⁻ᵀ τ` and the hexagon's activation levels
//!   ([`crate::muscle::hexagon`]), forces = level × F_max; invalid where the limb is nearly
//!   straight (`muscles.singular_threshold`); levels above 1 (force beyond the hexagon) are kept and
//!   counted in the notes. A calibration file (`muscles.calibration_file`) replaces the PCSA pair
//!   strengths of its limb and side(s) ([`crate::muscle::calibration`]);
//! - static optimisation: [`crate::muscle::static_opt`] on τ with the table's moment arms;
//!   infeasible frames are invalid and counted. It does not need J, so it stays valid on a
//!   straight limb.
//!
//! BFSH and VAS appear in both leg models, keyed `…/thigh/…` and `…/lower_leg/…`; the lower-leg
//! values are the ones to report (METHODS.md §4), the thigh ones are a diagnostic.

use crate::body::marker_model::SegmentFrames;
use crate::body::segments::Side;
use crate::muscle::calibration;
use crate::muscle::coordinates::{ModelCoordinates, model_coordinates};
use crate::muscle::heads::ModelGeometry;
use crate::muscle::heads::ScaledHead;
use crate::muscle::hexagon::{Hexagon, Jacobian, LimbPairs, limb_pairs, pairs_from_arms};
use crate::muscle::limb_arms::{ArmSource, LimbArms, limb_arms};
use crate::muscle::limb_plane::{Vec2, limb_plane};
use crate::muscle::musculotendon::ankle_neutrals;
use crate::muscle::params::{MuscleTable, limb_muscles};
use crate::muscle::static_opt::{SoFrame, SoMuscle, StaticOptimiser};
use crate::muscle::{LimbModel, MuscleForces, MuscleId, MuscleSet, MuscleTrace, SharingModel};
use crate::pipeline::config::MusculotendonGeometry;
use crate::pipeline::products::JointLoadSeries;
use crate::pipeline::{Config, Derived, Product, Section, Stage, StageError, StageInputs, StageOutput};
use crate::session::{Session, TimeBase, Vec3};

pub struct Muscles;

const NAME: &str = "muscles";

fn failed(what: String) -> StageError {
    StageError::Failed { stage: NAME, what }
}

/// The segments and joints that make up one limb model on one side.
struct LimbGeometry<'a> {
    proximal: &'a SegmentFrames,
    distal: &'a SegmentFrames,
    joints: [usize; 2],
}

fn side_suffix(side: Side) -> &'static str {
    match side {
        Side::Left => "l",
        Side::Right => "r",
    }
}

/// Segment short names (proximal, distal) and joint short names (P, Q) of a limb.
fn limb_names(limb: LimbModel, side: Side) -> ([String; 2], [String; 2]) {
    let s = side_suffix(side);
    let (a, b, p, q) = match limb {
        LimbModel::Thigh => ("thigh", "shank", "hip", "knee"),
        LimbModel::LowerLeg => ("shank", "foot", "knee", "ankle"),
        LimbModel::Arm => ("upper_arm", "forearm", "shoulder", "elbow"),
    };
    ([format!("{a}_{s}"), format!("{b}_{s}")], [format!("{p}_{s}"), format!("{q}_{s}")])
}

fn geometry<'a>(
    segments: &'a [SegmentFrames],
    loads: &JointLoadSeries,
    limb: LimbModel,
    side: Side,
) -> Result<LimbGeometry<'a>, String> {
    let ([a, b], [p, q]) = limb_names(limb, side);
    let seg = |n: &str| segments.iter().find(|s| s.name == n).ok_or_else(|| format!("no segment {n}"));
    let joint = |n: &str| loads.names.iter().position(|j| j == n).ok_or_else(|| format!("no joint moment {n}"));
    Ok(LimbGeometry { proximal: seg(&a)?, distal: seg(&b)?, joints: [joint(&p)?, joint(&q)?] })
}

/// What happened on one limb and side, for the notes.
#[derive(Debug, Default, Clone, Copy)]
pub struct LimbCounts {
    pub frames: usize,
    /// Frames with a plane and both moments.
    pub with_moments: usize,
    pub cc_valid: usize,
    pub cc_singular: usize,
    pub cc_beyond_capacity: usize,
    pub so_valid: usize,
    pub so_infeasible: usize,
    pub so_failed: usize,
    /// Frames the active-set solver handed to clarabel.
    pub so_fallbacks: usize,
    /// Frames with plane and moments but no model moment arms (coordinate unknown or outside a
    /// fitted range): invalid in both models.
    pub no_arms: usize,
    /// Frames whose model arms make no hexagon (a pair's muscles not acting along it).
    pub cc_no_pairs: usize,
}

/// Per frame: the sagittal moments (N·m) at P and Q and the Jacobian, `None` where unknown.
pub fn limb_frames(
    geometry_proximal: &SegmentFrames,
    geometry_distal: &SegmentFrames,
    loads: &JointLoadSeries,
    joints: [usize; 2],
    up: Vec3,
) -> Vec<Option<([f64; 2], Jacobian)>> {
    let nj = loads.names.len();
    let n = loads.time.len.min(geometry_proximal.valid.len()).min(geometry_distal.valid.len());
    (0..n)
        .map(|f| {
            let (a, b) = (geometry_proximal, geometry_distal);
            if !(a.valid.get(f).copied()? && b.valid.get(f).copied()?) {
                return None;
            }
            let right = a.rotation.get(f)?.column(2).into_owned();
            let plane = limb_plane(*a.proximal.get(f)?, *a.distal.get(f)?, *b.distal.get(f)?, right, up)?;
            let mut tau = [0.0; 2];
            for (t, &j) in tau.iter_mut().zip(&joints) {
                let i = f * nj + j;
                if !loads.valid.get(i).copied().unwrap_or(false) {
                    return None;
                }
                *t = plane.project(*loads.moment.get(i)?);
                if !t.is_finite() {
                    return None;
                }
            }
            Some((tau, Jacobian::from_plane(&plane)))
        })
        .collect()
}

/// Moment arms of one limb's six muscles at each frame (from [`crate::muscle::limb_arms`]); `None`
/// where the frame has none.
pub type FrameArms = [Option<[[f64; 2]; 6]>];

/// Coordination-control forces (N) of one limb: six traces (f1, e1, …, e3) of `len` samples.
/// Without `arms` the pairs of `pairs` hold for every frame; with them the pairs are rebuilt per
/// frame ([`pairs_from_arms`]) with the F_max of `pairs`, and a frame without arms is invalid.
pub fn coordination_forces(
    frames: &[Option<([f64; 2], Jacobian)>],
    arms: Option<&FrameArms>,
    pairs: &LimbPairs,
    singular: f64,
    len: usize,
    counts: &mut LimbCounts,
) -> [Vec<f64>; 6] {
    let mut out: [Vec<f64>; 6] = std::array::from_fn(|_| vec![f64::NAN; len]);
    for (f, frame) in frames.iter().enumerate().take(len) {
        let Some((tau, j)) = frame else { continue };
        let frame_arms = match arms {
            Some(arms) => match arms.get(f).copied().flatten() {
                Some(a) => Some(a),
                None => continue,
            },
            None => None,
        };
        let Some(jit) = j.inverse_transpose(singular) else {
            counts.cc_singular += 1;
            continue;
        };
        let rebuilt;
        let frame_pairs = match frame_arms {
            Some(a) => match pairs_from_arms(pairs.limb, pairs.f_max, &a.map(|r| Vec2::new(r[0], r[1]))) {
                Some(p) => {
                    rebuilt = p;
                    &rebuilt
                }
                None => {
                    counts.cc_no_pairs += 1;
                    continue;
                }
            },
            None => pairs,
        };
        let force = jit * Vec2::new(tau[0], tau[1]);
        let Some(share) = Hexagon::new(&jit, frame_pairs.pairs).and_then(|h| h.share(force)) else { continue };
        counts.cc_valid += 1;
        if share.beyond_capacity {
            counts.cc_beyond_capacity += 1;
        }
        for (trace, v) in out.iter_mut().zip(frame_pairs.forces(&share.levels)) {
            trace[f] = v;
        }
    }
    out
}

/// Static-optimisation forces (N) of one limb. With `arms` the optimiser takes each frame's moment
/// arms before solving it, and a frame without arms is invalid; without, it keeps the arms it has.
pub fn optimised_forces(
    frames: &[Option<([f64; 2], Jacobian)>],
    arms: Option<&FrameArms>,
    optimiser: &mut StaticOptimiser,
    len: usize,
    counts: &mut LimbCounts,
) -> [Vec<f64>; 6] {
    let mut out: [Vec<f64>; 6] = std::array::from_fn(|_| vec![f64::NAN; len]);
    let before = optimiser.stats().fallbacks;
    for (f, frame) in frames.iter().enumerate().take(len) {
        let Some((tau, _)) = frame else { continue };
        if let Some(arms) = arms {
            let Some(a) = arms.get(f).copied().flatten() else { continue };
            if optimiser.set_arms(&a).is_err() {
                counts.so_failed += 1;
                continue;
            }
        }
        match optimiser.solve(*tau) {
            SoFrame::Solved(forces) => {
                counts.so_valid += 1;
                for (trace, v) in out.iter_mut().zip(forces) {
                    trace[f] = v;
                }
            }
            SoFrame::Infeasible => counts.so_infeasible += 1,
            SoFrame::Failed(_) => counts.so_failed += 1,
        }
    }
    counts.so_fallbacks += optimiser.stats().fallbacks - before;
    out
}

/// The model coordinates of the session for the moment arms (`muscles.geometry = opensim`), or
/// why there are none.
fn session_coordinates(session: &Session, derived: &Derived) -> Result<ModelCoordinates, String> {
    let segments = derived.segments.as_deref().ok_or("no segments")?;
    let angles = derived.joint_angles.as_ref().ok_or("no joint angles")?;
    let (neutral, _) = ankle_neutrals(Some(segments), session);
    Ok(model_coordinates(segments, derived.filtered_markers.as_ref(), angles, neutral))
}

/// The per-frame arms of one limb and side from the model geometry; `Err` (why) when the
/// session lacks a coordinate the limb needs, so the limb keeps the constant arms.
fn model_arms(
    geometry: &ModelGeometry,
    coordinates: &ModelCoordinates,
    table: &MuscleTable,
    limb: LimbModel,
    side: Side,
    time: TimeBase,
) -> Result<LimbArms, String> {
    let spec = limb_muscles(limb);
    let names = spec.names();
    let mut heads: Vec<Option<Vec<ScaledHead>>> = Vec::with_capacity(6);
    for name in names {
        heads.push(geometry.heads(name, side).transpose().map_err(|e| e.to_string())?);
    }
    let mut sources = [ArmSource::Constant([0.0; 2]); 6];
    for (k, (source, h)) in sources.iter_mut().zip(&heads).enumerate() {
        *source = match h {
            Some(h) => ArmSource::Model(h),
            None => {
                let m = table.muscle(names[k]).ok_or_else(|| format!("muscle {} not in the table", names[k]))?;
                ArmSource::Constant([m.moment_arm(spec.proximal), m.moment_arm(spec.middle)])
            }
        };
    }
    let arms = limb_arms(&sources, [spec.proximal, spec.middle], side, coordinates, time)
        .map_err(|e| format!("model coordinates: {e}"))?;
    if !arms.missing.is_empty() {
        return Err(format!("no model coordinate {}", arms.missing.join(", ")));
    }
    Ok(arms)
}

/// The static-optimisation muscles of `limb` from the table (order f1, e1, …, e3).
pub fn so_muscles(table: &MuscleTable, limb: LimbModel) -> Option<Vec<SoMuscle>> {
    let spec = limb_muscles(limb);
    spec.names()
        .iter()
        .map(|n| {
            let m = table.muscle(n)?;
            Some(SoMuscle { f_max: m.f_max.0, arms: [m.moment_arm(spec.proximal), m.moment_arm(spec.middle)] })
        })
        .collect()
}

impl Stage for Muscles {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "muscle forces: coordination-control hexagon model and static optimisation"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::JointCentres, Product::Segments, Product::JointLoads]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::MuscleForces]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::Muscles]
    }
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let segments = derived.segments.as_deref().ok_or(StageError::not_provided(NAME, Product::Segments))?;
        let loads = derived.joint_loads.as_ref().ok_or(StageError::not_provided(NAME, Product::JointLoads))?;
        let c = &config.muscles;
        let table = MuscleTable::new(c.sigma_n_per_cm2).map_err(|e| failed(e.to_string()))?;
        let models: &[SharingModel] = &c.models;
        let limbs: &[LimbModel] = &c.limbs;
        let mut notes = Vec::new();
        let mut warnings = Vec::new();
        // The file of `muscles.calibration_file`, read before the run.
        let calibrated = if c.calibration_file.is_empty() {
            None
        } else {
            let file = inputs.calibration.as_ref().ok_or_else(|| {
                failed(format!("muscles.calibration_file {}: not loaded before the run", c.calibration_file))
            })?;
            let prior = limb_pairs(&table, file.limb)
                .ok_or_else(|| failed(format!("no pair model for limb {}", file.limb.as_str())))?;
            let cal = calibration::fit(&prior, &file.posture, &file.maxima, &c.calibration_file)
                .map_err(|e| failed(e.to_string()))?;
            notes.push(format!(
                "hexagon calibration {}: {} maxima, {} of 5 degrees of freedom determined, RMS residual {:.1} N; pair torques (F, E) N·m: {:?}",
                c.calibration_file,
                file.maxima.len(),
                cal.rank,
                cal.rms_residual_n,
                cal.strengths
            ));
            Some((file, prior.with_strengths(cal.strengths)))
        };
        let time: TimeBase = loads.time;
        let len = time.len;
        let up = session.meta.lab.vertical.unit();
        // The model paths at each frame's posture (`muscles.geometry = opensim`).
        let model = match c.geometry {
            MusculotendonGeometry::ConstantArms => {
                notes.push("moment arms: constant (muscle table), muscles.geometry = constant_arms".into());
                None
            }
            MusculotendonGeometry::Opensim => match session_coordinates(session, derived) {
                Ok(mc) => {
                    let g = ModelGeometry::new(Some(segments), session.meta.subject.body_mass)
                        .map_err(|e| failed(e.to_string()))?;
                    notes.push(format!(
                            "moment arms: the model paths at each frame's posture ({} and {}, OpenSim {}; Da, Dp, E5 constant); F_max-weighted over a muscle's heads, scaled with the segment lengths",
                            g.leg.model, g.arm.model, g.leg.opensim_version
                        ));
                    Some((g, mc))
                }
                Err(why) => {
                    warnings.push(format!(
                            "moment arms: muscles.geometry = opensim but {why}: every limb uses the constant arms of the muscle table"
                        ));
                    None
                }
            },
        };
        let mut sets: Vec<MuscleSet> =
            models.iter().map(|&model| MuscleSet { time, model, traces: Vec::new() }).collect();
        for &limb in limbs {
            let pcsa_pairs =
                limb_pairs(&table, limb).ok_or_else(|| failed(format!("no pair model for {}", limb.as_str())))?;
            let mut optimiser = if models.contains(&SharingModel::StaticOptimisation) {
                let muscles = so_muscles(&table, limb).ok_or_else(|| failed("muscle table incomplete".into()))?;
                Some(StaticOptimiser::new(&muscles, c.so_exponent).map_err(|e| failed(e.to_string()))?)
            } else {
                None
            };
            let table_arms: Vec<[f64; 2]> =
                so_muscles(&table, limb).map(|m| m.iter().map(|m| m.arms).collect()).unwrap_or_default();
            let names = limb_muscles(limb).names();
            for side in Side::BOTH {
                let g = match geometry(segments, loads, limb, side) {
                    Ok(g) => g,
                    Err(why) => {
                        warnings.push(format!("{} {}: skipped: {why}", side.name(), limb.as_str()));
                        continue;
                    }
                };
                let frames = limb_frames(g.proximal, g.distal, loads, g.joints, up);
                let mut counts = LimbCounts { frames: len, ..LimbCounts::default() };
                counts.with_moments = frames.iter().filter(|f| f.is_some()).count();
                let calibrated_here =
                    matches!(&calibrated, Some((file, _)) if file.limb == limb && file.sides.contains(&side));
                let pairs = match &calibrated {
                    Some((_, p)) if calibrated_here => p,
                    _ => &pcsa_pairs,
                };
                let arms = match &model {
                    Some((g, mc)) => match model_arms(g, mc, &table, limb, side, time) {
                        Ok(a) => {
                            counts.no_arms =
                                frames.iter().zip(&a.arms).filter(|(f, r)| f.is_some() && r.is_none()).count();
                            if a.unknown + a.out_of_range > 0 {
                                warnings.push(format!(
                                    "{} {}: no model moment arms on {} of {} frames ({} with a coordinate unknown, {} outside a path's fitted range): forces invalid there, never extrapolated",
                                    side.name(),
                                    limb.as_str(),
                                    a.unknown + a.out_of_range,
                                    len,
                                    a.unknown,
                                    a.out_of_range
                                ));
                            }
                            Some(a.arms)
                        }
                        Err(why) => {
                            warnings.push(format!(
                                "{} {}: {why}: constant moment arms of the muscle table",
                                side.name(),
                                limb.as_str()
                            ));
                            None
                        }
                    },
                    None => None,
                };
                for set in sets.iter_mut() {
                    let traces = match (set.model, &arms) {
                        // A calibrated hexagon's pair strengths were measured: kept as they are.
                        (SharingModel::CoordinationControl, Some(a)) if !calibrated_here => {
                            coordination_forces(&frames, Some(a), pairs, c.singular_threshold, len, &mut counts)
                        }
                        (SharingModel::CoordinationControl, _) => {
                            coordination_forces(&frames, None, pairs, c.singular_threshold, len, &mut counts)
                        }
                        (SharingModel::StaticOptimisation, a) => match (optimiser.as_mut(), a) {
                            (Some(o), Some(a)) => optimised_forces(&frames, Some(a), o, len, &mut counts),
                            (Some(o), None) => {
                                // The optimiser may carry another side's model arms.
                                o.set_arms(&table_arms).map_err(|e| failed(e.to_string()))?;
                                optimised_forces(&frames, None, o, len, &mut counts)
                            }
                            (None, _) => continue,
                        },
                    };
                    for (name, values) in names.iter().zip(traces) {
                        let muscle = MuscleId { name: (*name).to_string(), side, limb };
                        set.traces.push(MuscleTrace { muscle, values });
                    }
                }
                notes.push(format!(
                    "{} {}: {} of {} frames with plane and moments ({} of them without model moment arms); coordination control valid {} (singular {}, no hexagon from the arms {}, beyond capacity {}); static optimisation valid {} (infeasible {}, failed {}, clarabel fallbacks {})",
                    side.name(),
                    limb.as_str(),
                    counts.with_moments,
                    counts.frames,
                    counts.no_arms,
                    counts.cc_valid,
                    counts.cc_singular,
                    counts.cc_no_pairs,
                    counts.cc_beyond_capacity,
                    counts.so_valid,
                    counts.so_infeasible,
                    counts.so_failed,
                    counts.so_fallbacks
                ));
            }
        }
        if sets.iter().all(|s| s.traces.is_empty()) {
            return Err(StageError::MissingInput {
                stage: NAME,
                what: format!("no limb model could be built: {}", warnings.join("; ")),
            });
        }
        Ok(StageOutput {
            derived: Derived { muscle_forces: Some(MuscleForces { sets }), ..Derived::default() },
            warnings,
            notes,
        })
    }
}
