//! Estimated against measured ground reactions (METHODS.md §3 "Validation", thesis Tables
//! 2.1–2.6): per foot stance on a plate, per phase (D1: this foot leading in double support, S:
//! single support on it, D2: this foot trailing) and over the whole stance, per axis
//! (anteroposterior, mediolateral, vertical from the detected walking direction; on a curved walk
//! from each stride's progression, [`EstimatedGrf::directions_at`], so that a turn's ML force is
//! not scored on a diagonal axis that mixes in the AP force): Pearson r, RMS (N), RMS as % of the
//! estimated signal's range over the stance, RMS as % body weight.

use std::fmt::Write;

use serde::Serialize;

use crate::dynamics::{Side, Wrench};
use crate::gait::split::Phase;
use crate::stages::grf_estimate::EstimatedGrf;

/// g (m/s²) for body weight.
pub const G: f64 = 9.80665;

/// Agreement on one axis over one set of frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisStats {
    pub r: f64,
    pub rms_n: f64,
    pub rms_pct_range: f64,
    pub rms_pct_bw: f64,
    pub frames: usize,
}

/// The validation's phase rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum StancePhase {
    D1,
    S,
    D2,
    Stance,
}

/// One phase row: [AP, ML, vertical].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseRow {
    pub phase: StancePhase,
    pub axes: [AxisStats; 3],
}

/// One foot's stance on a plate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FootStance {
    pub side: String,
    pub start_s: f64,
    pub end_s: f64,
    pub rows: Vec<PhaseRow>,
    /// The stance touches frames where the plate-to-foot assignment is doubtful (two feet on a
    /// plate, one foot on two plates, a contact longer than a stance): its figures are suspect.
    #[serde(default)]
    pub doubtful: bool,
    /// Per frame of the stance: time (s), estimated and measured [AP, ML, V] (N).
    #[serde(skip)]
    pub series: Vec<(f64, [f64; 3], [f64; 3])>,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GrfValidation {
    pub walking: String,
    pub body_weight_n: f64,
    pub split: String,
    /// Low-pass applied to the measured plates before the comparison (Hz); 0 = raw plates, `None`
    /// when the caller did not say.
    pub plate_cutoff_hz: Option<f64>,
    pub stances: Vec<FootStance>,
    /// Spans of plate frames left out as doubtful ([`flag_doubtful`]), one line each.
    #[serde(default)]
    pub plate_faults: Vec<String>,
}

/// Pearson correlation; NaN for fewer than 3 samples or a constant signal.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 3 {
        return f64::NAN;
    }
    let (ma, mb) = (a[..n].iter().sum::<f64>() / n as f64, b[..n].iter().sum::<f64>() / n as f64);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

fn stats(est: &[f64], meas: &[f64], range: f64, bw: f64) -> AxisStats {
    let n = est.len().min(meas.len());
    let rms = if n == 0 {
        f64::NAN
    } else {
        (est.iter().zip(meas).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / n as f64).sqrt()
    };
    AxisStats {
        r: pearson(est, meas),
        rms_n: rms,
        rms_pct_range: 100.0 * rms / range,
        rms_pct_bw: 100.0 * rms / bw,
        frames: n,
    }
}

/// Validates `estimated` against `measured` ([left, right] ground-on-foot wrenches per frame,
/// `None` off the plates). A stance is a run of frames with measured vertical force ≥
/// `threshold_n`, at least `min_stance_s` long, not touching the trial's ends.
pub fn validate(
    estimated: &EstimatedGrf,
    measured: &[Vec<Option<Wrench>>; 2],
    body_mass_kg: f64,
    threshold_n: f64,
    min_stance_s: f64,
) -> GrfValidation {
    let bw = body_mass_kg * G;
    let n = estimated.time.len;
    let mut stances = Vec::new();
    for (k, side) in [(0, Side::Left), (1, Side::Right)] {
        let up = |f: usize| -> Option<[f64; 3]> {
            let w = measured[k].get(f).copied().flatten()?;
            let c = estimated.directions_at(f).components(&w.force);
            (c[2] >= threshold_n).then_some(c)
        };
        let mut f = 0;
        while f < n {
            if up(f).is_none() {
                f += 1;
                continue;
            }
            let start = f;
            while f < n && up(f).is_some() {
                f += 1;
            }
            let end = f; // exclusive
            let long = (end - start) as f64 / estimated.time.rate.0 >= min_stance_s;
            if start == 0 || end >= n || !long {
                continue;
            }
            let mut series = Vec::new();
            let mut by_phase: Vec<(StancePhase, usize)> = Vec::new();
            for i in start..end {
                let (Some(m), Some(e)) = (up(i), estimated.feet[k].get(i).copied().flatten()) else {
                    continue;
                };
                let e = estimated.directions_at(i).components(&e.force);
                let phase = match estimated.phase.get(i) {
                    Some(Phase::Double { leading, .. }) if *leading == side => Some(StancePhase::D1),
                    Some(Phase::Double { .. }) => Some(StancePhase::D2),
                    Some(Phase::Single(s)) if *s == side => Some(StancePhase::S),
                    _ => None,
                };
                if let Some(p) = phase {
                    by_phase.push((p, series.len()));
                }
                series.push((estimated.time.time(i).0, e, m));
            }
            if series.len() < 3 {
                continue;
            }
            let ranges: [f64; 3] = std::array::from_fn(|a| {
                let (lo, hi) = series
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| (lo.min(s.1[a]), hi.max(s.1[a])));
                hi - lo
            });
            let row = |phase: StancePhase, idx: &[usize]| -> PhaseRow {
                PhaseRow {
                    phase,
                    axes: std::array::from_fn(|a| {
                        let est: Vec<f64> = idx.iter().map(|&i| series[i].1[a]).collect();
                        let meas: Vec<f64> = idx.iter().map(|&i| series[i].2[a]).collect();
                        stats(&est, &meas, ranges[a], bw)
                    }),
                }
            };
            let mut rows = Vec::new();
            for p in [StancePhase::D1, StancePhase::S, StancePhase::D2] {
                let idx: Vec<usize> = by_phase.iter().filter(|(q, _)| *q == p).map(|(_, i)| *i).collect();
                if !idx.is_empty() {
                    rows.push(row(p, &idx));
                }
            }
            let all: Vec<usize> = (0..series.len()).collect();
            rows.push(row(StancePhase::Stance, &all));
            stances.push(FootStance {
                side: if side == Side::Left { "left".into() } else { "right".into() },
                start_s: estimated.time.time(start).0,
                end_s: estimated.time.time(end - 1).0,
                doubtful: false,
                rows,
                series,
            });
        }
    }
    stances.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    GrfValidation {
        walking: walking_label(estimated),
        body_weight_n: bw,
        split: estimated.split.as_str().into(),
        plate_cutoff_hz: None,
        stances,
        plate_faults: Vec::new(),
    }
}

/// The walking direction for the table's title: the trial's lab axis (`+Y`); on a curved walk
/// the axes it starts and ends along, the anteroposterior and mediolateral axes following each
/// stride.
fn walking_label(estimated: &EstimatedGrf) -> String {
    match (estimated.forward.first(), estimated.forward.last()) {
        (Some(first), Some(last)) => {
            let d = estimated.directions;
            format!(
                "{} turning to {} (axes per stride)",
                d.turned_to(first).forward_axis_name(),
                d.turned_to(last).forward_axis_name()
            )
        }
        _ => estimated.directions.forward_axis_name(),
    }
}

/// The report as a text table, one block per stance (like the thesis's Tables 2.1–2.6).
pub fn format_table(v: &GrfValidation) -> String {
    let mut s = String::new();
    let plates = match v.plate_cutoff_hz {
        Some(c) if c > 0.0 => format!(", against plates low-passed at {c} Hz (zero-lag Butterworth)"),
        Some(_) => ", against the raw plates".into(),
        None => String::new(),
    };
    let _ = writeln!(s, "walking along {}, body weight {:.0} N, split {}{plates}", v.walking, v.body_weight_n, v.split);
    for fault in &v.plate_faults {
        let _ = writeln!(s, "doubtful plate frames: {fault}");
    }
    for st in &v.stances {
        let flag = if st.doubtful { " (DOUBTFUL: next to doubtful plate frames)" } else { "" };
        let _ = writeln!(s, "\n{} foot, stance {:.3}–{:.3} s{flag}", st.side, st.start_s, st.end_s);
        let _ = writeln!(
            s,
            "{:<7} {:<4} {:>7} {:>9} {:>9} {:>8} {:>6}",
            "phase", "axis", "r", "RMS N", "RMS %rng", "RMS %BW", "n"
        );
        for row in &st.rows {
            for (name, a) in ["AP", "ML", "V"].iter().zip(&row.axes) {
                let _ = writeln!(
                    s,
                    "{:<7} {:<4} {:>7.3} {:>9.1} {:>9.1} {:>8.1} {:>6}",
                    format!("{:?}", row.phase),
                    name,
                    a.r,
                    a.rms_n,
                    a.rms_pct_range,
                    a.rms_pct_bw,
                    a.frames
                );
            }
        }
    }
    s
}

/// The measured ground reaction on each foot ([left, right]) at each frame of `segments`, with the
/// kinetics stage's plate-to-foot assignment: the raw plates by default, low-passed at
/// `grf_estimate.plate_cutoff_hz` when that is above 0 (a comparison made easier on purpose:
/// the table says so). Errors: no segments, or a plate that cannot be filtered (the message
/// names it).
pub fn measured_feet(
    session: &crate::session::Session,
    segments: &[crate::body::marker_model::SegmentFrames],
    config: &crate::pipeline::Config,
) -> Result<[Vec<Option<Wrench>>; 2], String> {
    measured_feet_checked(session, segments, config).map(|p| p.wrenches)
}

/// [`measured_feet`] with the doubtful frames and their spans ([`crate::dynamics::plate_feet`]):
/// doubtful frames are `None` in `wrenches`, so no figure comes from them; a stance next to them
/// is flagged by [`flag_doubtful`].
pub fn measured_feet_checked(
    session: &crate::session::Session,
    segments: &[crate::body::marker_model::SegmentFrames],
    config: &crate::pipeline::Config,
) -> Result<crate::dynamics::plate_feet::PlateFeet, String> {
    use crate::body::segments::SegmentId;
    use crate::dynamics::body_model::segment_by_id;
    use crate::dynamics::plate_feet::{AssignOptions, assign_session_plates};
    let time = segments.first().ok_or("no segments")?.time;
    let feet =
        [segment_by_id(segments, SegmentId::Foot(Side::Left)), segment_by_id(segments, SegmentId::Foot(Side::Right))];
    let options = AssignOptions {
        max_distance_m: config.kinetics.plate_foot_max_distance_m,
        max_contact_s: config.kinetics.max_plate_contact_s,
        vertical: session.meta.lab.vertical,
    };
    assign_session_plates(session, &time, feet, options, config.grf_estimate.plate_cutoff_hz, &mut Vec::new())
}

/// Marks the stances of `v` that touch a doubtful frame of their foot (or the frame just before
/// or after it: a stance cut short by one) and keeps the doubtful spans in `v.plate_faults`.
pub fn flag_doubtful(
    v: &mut GrfValidation,
    plates: &crate::dynamics::plate_feet::PlateFeet,
    time: &crate::session::TimeBase,
) {
    v.plate_faults = plates.faults.iter().map(|f| f.to_string()).collect();
    let dt = 1.0 / time.rate.0;
    for st in &mut v.stances {
        let k = usize::from(st.side == "right");
        st.doubtful = (0..time.len).any(|f| {
            let t = time.time(f).0;
            plates.doubtful[k][f] && t >= st.start_s - 1.5 * dt && t <= st.end_s + 1.5 * dt
        });
    }
}

/// Body mass from the plates when the session has none: the vertical impulse of one complete
/// stance of each foot over the stride time, `(J_left + J_right) / (g T)` (each foot's stance
/// impulse is what it contributes per stride in steady walking). `None` without one complete
/// stance per foot.
pub fn body_mass_from_plates(
    measured: &[Vec<Option<Wrench>>; 2],
    estimated: &EstimatedGrf,
    stride_s: f64,
) -> Option<f64> {
    let d = estimated.directions;
    let dt = 1.0 / estimated.time.rate.0;
    let mut total = 0.0;
    for foot in measured {
        let vz: Vec<f64> =
            foot.iter().map(|w| w.map(|w| d.components(&w.force)[2]).filter(|v| *v > 20.0).unwrap_or(0.0)).collect();
        // The first complete stance: a run of force not touching the trial's ends.
        let n = vz.len();
        let start = (1..n).find(|&f| vz[f] > 0.0 && vz[f - 1] == 0.0)?;
        let end = (start..n).find(|&f| vz[f] == 0.0)?;
        total += vz[start..end].iter().sum::<f64>() * dt;
    }
    (stride_s > 0.0).then(|| total / (G * stride_s))
}

/// Writes one SVG per axis (`{stem}_{side}_{start}_{axis}.svg`): estimated against measured.
pub fn write_svgs(v: &GrfValidation, dir: &std::path::Path, stem: &str) -> std::io::Result<Vec<std::path::PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (name, svg) in svg_files(v, stem) {
        let path = dir.join(name);
        // Temporary file and rename: a symbolic link at the path is replaced, not written through.
        crate::mcap_io::writer::write_bytes_atomically(&path, svg.as_bytes())?;
        out.push(path);
    }
    Ok(out)
}

/// The plots of [`write_svgs`] as `(file name, SVG)` pairs, for a caller that checks each
/// output before writing.
pub fn svg_files(v: &GrfValidation, stem: &str) -> Vec<(String, String)> {
    use crate::plot::{Series, line_plot};
    let mut out = Vec::new();
    for st in &v.stances {
        for (a, axis) in ["anteroposterior", "mediolateral", "vertical"].iter().enumerate() {
            let est: Vec<(f64, f64)> = st.series.iter().map(|s| (s.0, s.1[a])).collect();
            let meas: Vec<(f64, f64)> = st.series.iter().map(|s| (s.0, s.2[a])).collect();
            let series = [
                Series { name: format!("estimated ({})", v.split), points: est },
                Series { name: "measured".into(), points: meas },
            ];
            let title = format!("{stem} {} foot, {axis} ground reaction", st.side);
            let svg = line_plot(&title, "time (s)", "force (N)", &series);
            out.push((format!("{stem}_{}_{}_{}_{axis}.svg", v.split, st.side, (st.start_s * 1000.0).round()), svg));
        }
    }
    out
}

/// Why a session could not be validated.
#[derive(Debug, thiserror::Error)]
pub enum GrfValidationError {
    #[error(transparent)]
    Pipeline(#[from] crate::pipeline::PipelineError),
    #[error(transparent)]
    Stage(#[from] crate::pipeline::StageError),
    #[error("{0}")]
    Missing(String),
}

/// [`body_mass_from_plates`] over a walk: the stride time is the mean of every side's
/// touch-down to touch-down interval; the estimate's directions come from a probe estimate at
/// 70 kg (the mass does not change them). `None` without a complete stance per foot or a stride.
fn walk_mass(
    session: &crate::session::Session,
    segments: &[crate::body::marker_model::SegmentFrames],
    events: &crate::gait::events::GaitEvents,
    measured: &[Vec<Option<Wrench>>; 2],
    config: &crate::pipeline::Config,
) -> Result<Option<f64>, crate::pipeline::StageError> {
    let probe = crate::stages::grf_estimate::estimate_grf(session, segments, events, config, 70.0)?;
    Ok(body_mass_from_plates(measured, &probe, mean_stride(events)).filter(|m| m.is_finite() && *m > 0.0))
}

/// The mean of every side's touch-down to touch-down interval (s); NaN without one.
fn mean_stride(events: &crate::gait::events::GaitEvents) -> f64 {
    use crate::gait::events::EventKind;
    let mut strides = Vec::new();
    for side in [Side::Left, Side::Right] {
        let td: Vec<f64> =
            events.events.iter().filter(|e| e.side == side && e.kind == EventKind::TouchDown).map(|e| e.time).collect();
        strides.extend(td.windows(2).map(|w| w[1] - w[0]));
    }
    strides.iter().sum::<f64>() / strides.len().max(1) as f64
}

/// Body mass from a walk's plates (one complete stance impulse per foot over the stride time,
/// [`body_mass_from_plates`]), for a session without one: `segments` from the `kinematics`
/// stage. `Ok(None)` when the plates hold no complete stance per foot; an error when the gait
/// events or the plates' feet cannot be found.
pub fn body_mass_from_walk(
    session: &crate::session::Session,
    segments: &[crate::body::marker_model::SegmentFrames],
    config: &crate::pipeline::Config,
) -> Result<Option<f64>, String> {
    let events = crate::stages::grf_estimate::gait_events(session, segments, config).map_err(|e| e.to_string())?;
    let measured = measured_feet(session, segments, config)?;
    walk_mass(session, segments, &events, &measured, config).map_err(|e| e.to_string())
}

/// Runs kinematics, gait events and the estimate over `session` with `config`, and validates
/// against its plates. Body mass: the session's, else from the plates
/// ([`body_mass_from_plates`], returned as the second value `true`).
pub fn validate_session(
    session: &crate::session::Session,
    config: &crate::pipeline::Config,
) -> Result<(GrfValidation, bool), GrfValidationError> {
    use crate::stages::grf_estimate::{estimate_grf, gait_events};
    let mut c = config.clone();
    // With `gait_events` named, `kinematics` also makes the segments at
    // `grf_estimate.marker_cutoff_hz` when its own low-pass differs.
    c.stages = Some(vec![crate::pipeline::StageName::Kinematics, crate::pipeline::StageName::GaitEvents]);
    let registry = crate::stages::registry();
    let run = crate::pipeline::run(session, &c, &registry)?;
    let missing = || GrfValidationError::Missing("no segment frames: no marker model fitted".into());
    let kinematics = run.derived.segments.as_deref().ok_or_else(missing)?;
    let checked = plate_feet_to_score(session, kinematics, config)?;
    // The events and the estimate from the segments at `grf_estimate.marker_cutoff_hz`, as the
    // stages make them.
    let segments = run.derived.estimate_segments().ok_or_else(missing)?.to_vec();
    let events = gait_events(session, &segments, config)?;
    let measured = &checked.wrenches;
    let (mass, from_plates) = match session.meta.subject.body_mass {
        Some(m) => (m, false),
        None => {
            let m = walk_mass(session, &segments, &events, measured, config)?.ok_or_else(|| {
                GrfValidationError::Missing(
                    "no body mass, and the plates hold no complete stance per foot to infer it".into(),
                )
            })?;
            (m, true)
        }
    };
    let est = estimate_grf(session, &segments, &events, config, mass)?;
    Ok((scored(&est, &checked, mass, config), from_plates))
}

/// Validates a processed file's own estimate (`/grf/estimated/left|right`, stage `grf_estimate`)
/// against its plates, with the file's own segment frames and gait events
/// ([`crate::mcap_io::derived::load_derived`]): no stage runs again, so the estimate compared is
/// the one `process` computed. The measured side is [`measured_feet`] with `config`, by default
/// the configuration the file was processed with (its provenance). Body mass: the session
/// record's (the one the run used), else from the plates ([`body_mass_from_plates`] over the
/// file's gait events; the second value `true`).
pub fn validate_derived(
    loaded: &crate::mcap_io::LoadedFile,
    d: &crate::pipeline::Derived,
    config: Option<&crate::pipeline::Config>,
) -> Result<(GrfValidation, bool), GrfValidationError> {
    let missing = |what: &str| GrfValidationError::Missing(what.to_string());
    let owned;
    let config = match config {
        Some(c) => c,
        None => {
            owned = crate::mcap_io::derived::provenance_config(loaded)
                .map_err(|e| GrfValidationError::Missing(e.to_string()))?
                .unwrap_or_default();
            &owned
        }
    };
    let session = &loaded.session;
    let est = d.estimated_grf.as_ref().ok_or_else(|| {
        missing("no /grf/estimated/left and /grf/estimated/right with gait events: process with stage grf_estimate")
    })?;
    let segments =
        d.segments.as_deref().ok_or_else(|| missing("no /kinematics/segments: process with stage kinematics"))?;
    let checked = plate_feet_to_score(session, segments, config)?;
    let measured = &checked.wrenches;
    if measured[0].len() != est.time.len {
        return Err(GrfValidationError::Missing(format!(
            "/grf/estimated has {} samples, /kinematics/segments {} frames",
            est.time.len,
            measured[0].len()
        )));
    }
    let (mass, from_plates) = match session.meta.subject.body_mass.filter(|m| m.is_finite() && *m > 0.0) {
        Some(m) => (m, false),
        None => {
            let events = d.gait_events.as_ref().ok_or_else(|| missing("no /gait/events"))?;
            let m = body_mass_from_plates(measured, est, mean_stride(events))
                .filter(|m| m.is_finite() && *m > 0.0)
                .ok_or_else(|| missing("no body mass, and the plates hold no complete stance per foot to infer it"))?;
            (m, true)
        }
    };
    Ok((scored(est, &checked, mass, config), from_plates))
}

/// The plates' load on each foot to score an estimate against, with its doubtful frames
/// ([`measured_feet_checked`]); an error for a session without plates.
fn plate_feet_to_score(
    session: &crate::session::Session,
    segments: &[crate::body::marker_model::SegmentFrames],
    config: &crate::pipeline::Config,
) -> Result<crate::dynamics::plate_feet::PlateFeet, GrfValidationError> {
    if session.force_plates.is_empty() {
        return Err(GrfValidationError::Missing("the session has no force plates to validate against".into()));
    }
    measured_feet_checked(session, segments, config).map_err(GrfValidationError::Missing)
}

/// `est` scored against the plates' load `checked` ([`validate`], stances of at least 0.3 s),
/// with the plates' cut-off and the stances next to a doubtful frame flagged.
fn scored(
    est: &EstimatedGrf,
    checked: &crate::dynamics::plate_feet::PlateFeet,
    mass: f64,
    config: &crate::pipeline::Config,
) -> GrfValidation {
    let mut v = validate(est, &checked.wrenches, mass, config.grf_estimate.plate_threshold_n, 0.3);
    v.plate_cutoff_hz = Some(config.grf_estimate.plate_cutoff_hz);
    flag_doubtful(&mut v, checked, &est.time);
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(cutoff: Option<f64>) -> GrfValidation {
        GrfValidation {
            walking: "+X".into(),
            body_weight_n: 700.0,
            split: "pivot".into(),
            plate_cutoff_hz: cutoff,
            plate_faults: Vec::new(),
            stances: Vec::new(),
        }
    }

    #[test]
    fn the_title_says_what_the_estimate_was_scored_against() {
        assert!(format_table(&report(Some(0.0))).lines().next().unwrap().ends_with("against the raw plates"));
        let low = format_table(&report(Some(6.0)));
        assert!(low.lines().next().unwrap().contains("against plates low-passed at 6 Hz"), "{low}");
        assert_eq!(crate::pipeline::Config::default().grf_estimate.plate_cutoff_hz, 0.0, "raw by default");
    }
}
