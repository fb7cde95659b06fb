//! Stage `kinematics`: marker conditioning (METHODS.md §1) — short gaps filled with a cubic
//! spline, longer gaps left invalid, then a zero-lag 2nd-order Butterworth low-pass with the
//! dual-pass correction (2.10–2.15) and reflected end padding — and, through a marker model
//! (`kinematics.marker_model`, chosen from the marker names when `auto`), joint centres and
//! segment frames from the filtered markers (METHODS.md §2).
//!
//! A session whose markers fit no model, or whose model needs a static calibration trial, still
//! gets its filtered markers; the stage says why it produced no joint centres.

use std::collections::BTreeMap;
use std::collections::btree_map::Entry;

use crate::body::cast;
use crate::body::joint_angles::{cardan_zxy, relative};
use crate::body::marker_model::evaluate::Calibration;
use crate::body::marker_model::{self, BodyKinematics, MarkerModel, ModelError, SegmentFrames};
use crate::body::segments::SegmentId;
use crate::dynamics::JointId;
use crate::pipeline::config::CutoffMethod;
use crate::pipeline::{Config, Derived, Product, Section, Stage, StageError, StageInputs, StageOutput};
use crate::session::PointKind;
use crate::session::{PointSeries, Session, Vec3};
use crate::signal::butterworth::Vec3LowPass;
use crate::signal::gap_fill::{GapFillOptions, fill_gaps_vec3};
use crate::signal::residual::{ResidualAnalysis, ResidualGrid};
use crate::units::{Hz, Seconds};

pub struct Kinematics;

const NAME: &str = "kinematics";

fn failed(what: String) -> StageError {
    StageError::Failed { stage: NAME, what }
}

/// Gap-fills and low-passes every marker of `m` at one cut-off. Returns the filtered series and
/// the notes (what was filled, what stayed missing).
#[cfg(test)]
pub fn condition_markers(
    m: &PointSeries,
    gap_fill_max: Seconds,
    cutoff: Hz,
) -> Result<(PointSeries, Vec<String>), StageError> {
    condition_markers_by(m, gap_fill_max, cutoff, CutoffMethod::Fixed)
}

/// Gap-fills every marker of `m` and low-passes it at the cut-off `method` chooses: `cutoff`
/// ([`CutoffMethod::Fixed`]), or by Winter's residual analysis on the gap-filled trajectory
/// ([`crate::signal::residual`]) per marker or once for the trial (the median of the markers'),
/// `cutoff` then only for markers too short to analyse. The notes say what was filled and which
/// cut-offs were used.
#[cfg(test)]
pub fn condition_markers_by(
    m: &PointSeries,
    gap_fill_max: Seconds,
    cutoff: Hz,
    method: CutoffMethod,
) -> Result<(PointSeries, Vec<String>), StageError> {
    condition_markers_also(m, gap_fill_max, cutoff, method, None).map(|(out, _, notes)| (out, notes))
}

/// [`condition_markers_by`], and with `also` the same gap-filled markers low-passed at that one
/// fixed cut-off too (what `condition_markers_by(m, gap_fill_max, also, Fixed)` gives, without
/// filling every gap a second time).
fn condition_markers_also(
    m: &PointSeries,
    gap_fill_max: Seconds,
    cutoff: Hz,
    method: CutoffMethod,
    also: Option<Hz>,
) -> Result<(PointSeries, Option<PointSeries>, Vec<String>), StageError> {
    let n = m.names.len();
    let frames = m.frames();
    let rate = m.time.rate;
    let mut out = PointSeries::new_invalid(m.kind, m.time, m.names.clone(), &m.unit);
    let mut second = also.map(|_| out.clone());
    let opts = GapFillOptions { max_gap: gap_fill_max, ..GapFillOptions::default() };
    let (mut filled_gaps, mut filled_samples, mut left_gaps) = (0usize, 0usize, 0usize);
    let mut values: Vec<Vec3> = Vec::with_capacity(frames);
    let mut valid: Vec<bool> = Vec::with_capacity(frames);
    // Gap-filled trajectories (marker index, values, mask) and, with residual analysis, each
    // marker's cut-off.
    let mut filled: Vec<(usize, Vec<Vec3>, Vec<bool>)> = Vec::with_capacity(n);
    // Per filled marker, whether its `also` series was kept from residual analysis.
    let mut also_done: Vec<bool> = Vec::with_capacity(n);
    let mut chosen: Vec<Option<f64>> = Vec::with_capacity(n);
    let grid = ResidualGrid::for_rate(rate);
    let mut analysis = ResidualAnalysis::new(&grid, rate);
    // The fixed cut-off `also`, when it is a point of the residual grid, is one of the filters
    // residual analysis runs anyway: its output is kept there instead of filtering again.
    let keep = match method {
        CutoffMethod::Fixed => None,
        CutoffMethod::Residual | CutoffMethod::ResidualTrial => also.and_then(|hz| analysis.grid_index(hz)),
    };
    let mut low_pass = Vec3LowPass::default();
    let (mut at_top, mut fallback) = (0usize, 0usize);
    let mut noise: Vec<f64> = Vec::new();
    for p in 0..n {
        values.clear();
        valid.clear();
        for f in 0..frames {
            values.push(m.values[f * n + p]);
            valid.push(m.valid[f * n + p]);
        }
        if !valid.iter().any(|&v| v) {
            continue;
        }
        let (v, ok, report) = fill_gaps_vec3(&values, &valid, rate, &opts)
            .map_err(|e| failed(format!("marker {}: gap filling: {e}", m.names[p])))?;
        filled_gaps += report.gaps_filled;
        filled_samples += report.samples_filled;
        left_gaps += report.gaps_left.len();
        let mut kept_also = false;
        let own = match method {
            CutoffMethod::Fixed => None,
            CutoffMethod::Residual | CutoffMethod::ResidualTrial => {
                let r = analysis
                    .cutoff(&v, &ok, keep)
                    .map_err(|e| failed(format!("marker {}: residual analysis: {e}", m.names[p])))?;
                let (kept, kept_ok) = analysis.kept();
                if let Some(series) = second.as_mut().filter(|_| kept.len() == frames) {
                    for f in 0..frames {
                        series.values[f * n + p] = kept[f];
                        series.valid[f * n + p] = kept_ok[f];
                    }
                    kept_also = true;
                }
                match r {
                    Some(r) => {
                        at_top += usize::from(r.at_grid_top);
                        noise.push(r.noise_rms);
                        Some(r.cutoff.0)
                    }
                    None => {
                        fallback += 1;
                        None
                    }
                }
            }
        };
        chosen.push(own);
        filled.push((p, v, ok));
        also_done.push(kept_also);
    }
    let scored: Vec<f64> = chosen.iter().flatten().copied().collect();
    let trial = crate::signal::finite_median(scored.clone());
    let mut notes = Vec::new();
    for (((p, v, ok), own), done) in filled.iter().zip(&chosen).zip(&also_done) {
        let fc = match method {
            CutoffMethod::Fixed => cutoff,
            CutoffMethod::Residual => Hz(own.unwrap_or(cutoff.0)),
            CutoffMethod::ResidualTrial => Hz(trial.unwrap_or(cutoff.0)),
        };
        let also = also.filter(|_| !done);
        for (fc, series) in std::iter::once((fc, &mut out)).chain(also.zip(second.as_mut())) {
            let (v, ok) = low_pass
                .filter(v, ok, fc, rate)
                .map_err(|e| failed(format!("marker {}: low-pass at {} Hz: {e}", m.names[*p], fc.0)))?;
            for f in 0..frames {
                series.values[f * n + p] = v[f];
                series.valid[f * n + p] = ok[f];
            }
        }
    }
    let low_pass = match method {
        CutoffMethod::Fixed => format!("low-pass {} Hz", cutoff.0),
        _ => {
            let mut sorted = scored.clone();
            sorted.sort_by(f64::total_cmp);
            let range = match (sorted.first(), sorted.last(), trial) {
                (Some(lo), Some(hi), Some(mid)) => format!(
                    "{lo:.2}–{hi:.2} Hz over {} markers, median {mid:.2} Hz ({at_top} at the grid top {} Hz), median noise line {:.2e} {}",
                    sorted.len(),
                    grid.max.0,
                    crate::signal::finite_median(noise.clone()).unwrap_or(f64::NAN),
                    m.unit
                ),
                _ => "no marker long enough to analyse".to_string(),
            };
            let applied = match (method, trial) {
                (CutoffMethod::ResidualTrial, Some(t)) => format!("every marker at the trial's {t:.2} Hz"),
                (CutoffMethod::ResidualTrial, None) => format!("every marker at {} Hz", cutoff.0),
                _ => "each marker at its own".to_string(),
            };
            let fell_back =
                if fallback > 0 { format!("; {fallback} markers too short: {} Hz", cutoff.0) } else { String::new() };
            format!("low-pass by residual analysis ({}): cut-offs {range}; {applied}{fell_back}", method.as_str())
        }
    };
    notes.insert(
        0,
        format!(
            "filled {filled_gaps} marker gaps ({filled_samples} samples, up to {} s); {left_gaps} longer or edge gaps left invalid; {low_pass}",
            gap_fill_max.0
        ),
    );
    Ok((out, second, notes))
}

impl Stage for Kinematics {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "gap filling and zero-lag low-pass of the markers"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::Markers]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::FilteredMarkers, Product::JointCentres, Product::Segments, Product::JointAngles]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::Kinematics, Section::Subject, Section::GrfEstimate]
    }
    fn run(
        &self,
        session: &Session,
        _derived: &Derived,
        inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let m = session.markers().ok_or_else(|| failed("the session has no markers".into()))?;
        let k = &config.kinematics;
        let estimate_hz = estimate_cutoff(config);
        let (filtered, at_estimate_cutoff, mut notes) = condition_markers_also(
            m,
            Seconds(k.gap_fill_max_s),
            Hz(k.cutoff_hz),
            k.cutoff_method,
            estimate_hz.map(Hz),
        )?;
        let mut warnings = Vec::new();
        let mut derived = Derived::default();
        // What does not depend on the cut-off is found once for both marker sets: the candidate
        // models (from the marker names, which both sets share) and each model's static-trial
        // calibration.
        let candidates = candidate_models(config, inputs, &filtered.names)?;
        let mut calibrations = BTreeMap::new();
        match body_kinematics(&filtered, &candidates, &mut calibrations, session, config, inputs, &mut warnings)? {
            Ok(body) => {
                notes.push(format!(
                    "marker model {}: {} joint centres, {} segments",
                    body.model,
                    body.joint_centres.names.len(),
                    body.segments.len()
                ));
                derived.marker_model = Some(body.model);
                derived.joint_angles = Some(joint_angles(&body.segments));
                derived.joint_centres = Some(body.joint_centres);
                derived.segments = Some(body.segments);
            }
            Err(why) => warnings.push(format!("no joint centres: {why}")),
        }
        if derived.segments.is_some()
            && let (Some(hz), Some(at)) = (estimate_hz, at_estimate_cutoff)
        {
            // The same model and calibration as above: its warnings would repeat those already given.
            match body_kinematics(&at, &candidates, &mut calibrations, session, config, inputs, &mut Vec::new())? {
                Ok(body) => {
                    notes.push(format!(
                        "segments for gait_events and grf_estimate from the markers low-passed at {hz} Hz \
                         (grf_estimate.marker_cutoff_hz)"
                    ));
                    derived.segments_for_estimate = Some(body.segments);
                }
                Err(why) => warnings.push(format!(
                    "no segments at grf_estimate.marker_cutoff_hz = {hz} Hz ({why}): gait_events and grf_estimate \
                     use the kinematics' segments"
                )),
            }
        }
        derived.filtered_markers = Some(filtered);
        Ok(StageOutput { derived, warnings, notes })
    }
}

/// The cut-off of the segments the gait events and the GRF estimate are built from
/// (`grf_estimate.marker_cutoff_hz`), when either stage runs and the kinematics' own low-pass
/// is not already that one fixed cut-off; `None`: they use the kinematics' segments.
///
/// Why a separate, fixed cut-off: the estimate is the body's equation of motion (METHODS.md §3,
/// 2.20–2.21), every segment's centre-of-mass acceleration and angular acceleration, second
/// derivatives whose noise grows with the square of frequency. Residual analysis
/// (`kinematics.cutoff_method`) picks each marker's cut-off for its position (8.5–9.6 Hz median
/// on the Plug-in Gait walks, distal markers higher), which the joint angles and moments need,
/// but it leaves that noise in the whole-body acceleration. The kinematics-only estimates build
/// the body's motion from markers low-passed at a fixed 6 Hz (the long-standing default for gait
/// markers, METHODS.md §1), and the estimate's constants (`pivot`) were chosen on that; the
/// whole-body centre of mass of walking moves at the stride's first few harmonics, below it.
/// Filtering the markers (rather than the centre of mass afterwards) keeps every segment's
/// motion, and so the per-leg dynamics of the split, on the same bandwidth.
fn estimate_cutoff(config: &Config) -> Option<f64> {
    let (k, hz) = (&config.kinematics, config.grf_estimate.marker_cutoff_hz);
    let needed =
        config.runs(crate::pipeline::StageName::GaitEvents) || config.runs(crate::pipeline::StageName::GrfEstimate);
    let same = k.cutoff_method == CutoffMethod::Fixed && k.cutoff_hz == hz;
    (needed && !same).then_some(hz)
}

/// The marker models to try, best first: those that fit the marker names (`auto`), else the one
/// the configuration names (a shipped model, or the model file `process` read into
/// [`StageInputs::marker_model`]). The inner error says why there are none.
fn candidate_models(
    config: &Config,
    inputs: &StageInputs,
    names: &[String],
) -> Result<Result<Vec<MarkerModel>, String>, StageError> {
    let wanted = config.kinematics.marker_model.as_str();
    let models = marker_model::builtin_models_ref().map_err(|e| failed(format!("shipped marker models: {e}")))?;
    if wanted == "auto" {
        let ranked: Vec<MarkerModel> = marker_model::ranked_models(models, names).into_iter().cloned().collect();
        if ranked.is_empty() {
            return Ok(Err(format!(
                "the markers fit none of the shipped marker models (set kinematics.marker_model); closest: {}",
                marker_model::explain_no_fit(models, names)
            )));
        }
        return Ok(Ok(ranked));
    }
    if let Some(m) = models.iter().find(|m| m.name == wanted) {
        return Ok(Ok(vec![m.clone()]));
    }
    // A path to a model file, read before the run.
    inputs.marker_model.clone().map(|m| Ok(vec![m])).ok_or_else(|| {
        failed(format!("kinematics.marker_model {wanted:?}: not a shipped model, and no model file was loaded for it"))
    })
}

/// Joint centres and segment frames from the filtered markers; the inner error says why there
/// are none. A missing subject measurement is an error naming it, unless (`auto`) a model further
/// down the ranking fits the markers without it (a warning then says which model was passed
/// over and why); other model failures (a model needing a static calibration trial) are errors
/// only when the user named the model. With the static markers (`kinematics.static_trial`) the
/// model is calibrated on them first, and a calibration that fails is an error. Markers that
/// fit no model (`auto`) with a static trial take the cluster route ([`cast::reconstruct`]):
/// the static trial's landmarks the walk lacks are carried in by the segments' clusters, the
/// models are tried again, and a warning says what was carried by which markers.
///
/// `candidates` are [`candidate_models`] of `filtered`'s marker names; `calibrations` keeps each
/// model's static-trial calibration (by model name) from one call to the next, since it depends
/// on the static trial alone.
fn body_kinematics(
    filtered: &PointSeries,
    candidates: &Result<Vec<MarkerModel>, String>,
    calibrations: &mut BTreeMap<String, Calibration>,
    session: &Session,
    config: &Config,
    inputs: &StageInputs,
    warnings: &mut Vec<String>,
) -> Result<Result<BodyKinematics, String>, StageError> {
    let static_markers = inputs.static_markers.as_ref();
    let auto = config.kinematics.marker_model == "auto";
    // The cluster route (CAST): a walk that fits no model by itself, with a static trial, gets
    // the static trial's landmarks carried in by its segments' clusters, and is tried again.
    let (carried, carried_models);
    let (filtered, models) = match candidates {
        Ok(m) => (filtered, m),
        Err(why) => match static_markers.filter(|_| auto).map(|s| cast::reconstruct(s, filtered)) {
            Some(rec) if rec.added_any() => {
                let summary = rec.summary();
                carried = rec.markers;
                match candidate_models(config, inputs, &carried.names)? {
                    Ok(m) => {
                        warnings.push(summary);
                        carried_models = m;
                        (&carried, &carried_models)
                    }
                    Err(still) => return Ok(Err(format!("{why}; {summary}; with them: {still}"))),
                }
            }
            _ => return Ok(Err(why.clone())),
        },
    };
    let overrides = config.subject.other.clone();
    let mut passed_over: Vec<String> = vec![];
    let mut first_missing: Option<ModelError> = None;
    for model in models {
        // Calibrations that failed are not kept: the call that met the failure returned it.
        let calibration = match static_markers {
            None => Ok(None),
            Some(s) => match calibrations.entry(model.name.clone()) {
                Entry::Occupied(e) => Ok(Some(&*e.into_mut())),
                Entry::Vacant(e) => {
                    marker_model::calibrate(model, s, &session.meta.subject, &overrides).map(|c| Some(&*e.insert(c)))
                }
            },
        };
        let result = calibration.map_err(|e| (true, e)).and_then(|c| {
            marker_model::compute(model, filtered, &session.meta.subject, &overrides, c).map_err(|e| (false, e))
        });
        match result {
            Ok(body) => {
                if !passed_over.is_empty() {
                    warnings.push(format!("{}; used marker model {} instead", passed_over.join("; "), body.model));
                }
                if !body.defaulted.is_empty() {
                    warnings.push(format!(
                        "marker model {}: the subject has no {}: used the model's population defaults (set them under [subject])",
                        body.model,
                        body.defaulted.join(", ")
                    ));
                }
                return Ok(Ok(body));
            }
            Err((_, e @ ModelError::MissingMeasurement { .. })) if auto => {
                passed_over.push(e.to_string());
                first_missing.get_or_insert(e);
            }
            Err((true, e)) => {
                return Err(failed(format!("kinematics.static_trial: calibrating {}: {e}", model.name)));
            }
            Err((false, e @ ModelError::MissingMeasurement { .. })) => return Err(failed(e.to_string())),
            Err((false, e @ ModelError::NeedsCalibration { .. })) => return Ok(Err(e.to_string())),
            Err((false, e)) if auto => return Ok(Err(e.to_string())),
            Err((false, e)) => return Err(failed(e.to_string())),
        }
    }
    match first_missing {
        Some(e) => Err(failed(e.to_string())),
        None => Ok(Err("no marker model could be applied".into())),
    }
}

/// Angles (rad) of every joint whose two segments are tracked, as a point series: x = flexion,
/// y = ab/adduction, z = axial rotation ([`crate::body::joint_angles`]).
pub fn joint_angles(segments: &[SegmentFrames]) -> PointSeries {
    let by_id = |id: SegmentId| segments.iter().find(|s| SegmentId::from_short_name(&s.name) == Some(id));
    let joints: Vec<(JointId, &SegmentFrames, &SegmentFrames)> =
        JointId::ALL.iter().filter_map(|j| Some((*j, by_id(j.proximal())?, by_id(j.distal())?))).collect();
    let time = segments.first().map_or(crate::session::TimeBase::new(Hz(0.0), Seconds(0.0), 0), |s| s.time);
    let names = joints.iter().map(|(j, _, _)| j.short_name()).collect();
    let mut out = PointSeries::new_invalid(PointKind::Scalars, time, names, "rad");
    let n = joints.len();
    for f in 0..time.len {
        for (k, (_, p, d)) in joints.iter().enumerate() {
            if !(p.valid[f] && d.valid[f]) {
                continue;
            }
            if let Some((a, b, c)) = cardan_zxy(&relative(&p.rotation[f], &d.rotation[f])) {
                out.values[f * n + k] = Vec3::new(a, b, c);
                out.valid[f * n + k] = true;
            }
        }
    }
    out
}
