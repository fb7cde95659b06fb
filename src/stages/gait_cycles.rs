//! Stage `gait_cycles`: every stride cut from the gait events (`gait_cycles.events`: by default
//! the file's own when they make at least one complete stride, else ours from `gait_events` with
//! a warning saying so, and each stance on a force plate timed by the plate,
//! [`crate::gait::plate_events`]), its spatio-temporal parameters, and the joint angles and
//! moments resampled to 0–100 % of the cycle ([`crate::gait::cycles`]). Each stride records
//! where its three events came from.

use crate::body::SegmentId;
use crate::dynamics::Side;
use crate::dynamics::body_model::segment_by_id;
use crate::dynamics::plate_feet::{AssignOptions, assign_plates};
use crate::gait::cycles::{
    CycleInputs, EventOrigin, EventSource, GaitCycles, MeanSd, Signal, file_events, gait_cycles_sourced,
};
use crate::gait::events::{GaitEvent, local_forward, walks_in_place};
use crate::gait::plate_events::{plate_events, with_plate_events};
use crate::pipeline::products::JointLoadSeries;
use crate::pipeline::{Config, Derived, Product, Section, Stage, StageError, StageInputs, StageOutput};
use crate::session::{PointSeries, Session};

const NAME: &str = "gait_cycles";

/// The stage (module doc).
pub struct GaitCyclesStage;

/// Side of a joint named `<joint>_l` / `<joint>_r`; `None` for midline joints.
fn side_of(name: &str) -> Option<Side> {
    if name.ends_with("_l") {
        Some(Side::Left)
    } else if name.ends_with("_r") {
        Some(Side::Right)
    } else {
        None
    }
}

const AXES: [&str; 3] = ["flexion", "abduction", "rotation"];

/// Joint angles as per-axis signals (`knee_r.flexion`, rad; NaN where invalid).
fn angle_signals(a: &PointSeries) -> Vec<Signal> {
    let mut out = Vec::new();
    for (p, name) in a.names.iter().enumerate() {
        for (k, axis) in AXES.iter().enumerate() {
            out.push(Signal {
                name: format!("{name}.{axis}"),
                unit: a.unit.clone(),
                side: side_of(name),
                values: (0..a.time.len).map(|f| a.get(f, p).map_or(f64::NAN, |v| v[k])).collect(),
                time: a.time,
            });
        }
    }
    out
}

/// Net joint moments in the distal segment's frame (`knee_r.moment.flexion`, N·m; NaN where
/// invalid).
fn moment_signals(j: &JointLoadSeries) -> Vec<Signal> {
    let m = j.names.len();
    let mut out = Vec::new();
    for (p, name) in j.names.iter().enumerate() {
        for (k, axis) in AXES.iter().enumerate() {
            out.push(Signal {
                name: format!("{name}.moment.{axis}"),
                unit: "N.m".into(),
                side: side_of(name),
                values: (0..j.time.len)
                    .map(|f| {
                        let i = f * m + p;
                        if j.valid.get(i).copied().unwrap_or(false) { j.moment_local[i][k] } else { f64::NAN }
                    })
                    .collect(),
                time: j.time,
            });
        }
    }
    out
}

/// The cycles of the session (module doc), with the default configuration.
#[cfg(test)]
pub fn cycles(session: &Session, derived: &Derived) -> Result<GaitCycles, StageError> {
    cycles_with(session, derived, &Config::default()).map(|(c, _)| c)
}

/// The cycles of the session (module doc) with `config`'s `gait_cycles.events`, and the notes on
/// the events (how many came from the plates, contacts that gave none and why).
pub fn cycles_with(
    session: &Session,
    derived: &Derived,
    config: &Config,
) -> Result<(GaitCycles, Vec<String>), StageError> {
    let missing = |what: &str| StageError::MissingInput { stage: NAME, what: what.into() };
    let segments = derived.segments.as_deref().ok_or_else(|| missing("no segment poses"))?;
    let ours = derived.gait_events.as_ref().ok_or_else(|| missing("no gait events"))?;
    let left = segment_by_id(segments, SegmentId::Foot(Side::Left)).ok_or_else(|| missing("no left foot segment"))?;
    let right =
        segment_by_id(segments, SegmentId::Foot(Side::Right)).ok_or_else(|| missing("no right foot segment"))?;
    let pelvis = segment_by_id(segments, SegmentId::LowerTrunk).ok_or_else(|| missing("no pelvis segment"))?;
    let track: Vec<_> = (0..pelvis.time.len).map(|f| (pelvis.proximal[f] + pelvis.distal[f]) / 2.0).collect();
    let up = ours.directions.up;
    let forward = local_forward(&track, &pelvis.valid, &left.time, &ours.directions);
    let mut signals = Vec::new();
    if let Some(a) = &derived.joint_angles {
        signals.extend(angle_signals(a));
    }
    if let Some(j) = &derived.joint_loads {
        signals.extend(moment_signals(j));
    }
    let inputs = CycleInputs {
        feet: [left, right],
        forward: &forward,
        up,
        in_place: walks_in_place(&track, &pelvis.valid, &up),
        signals: &signals,
    };
    let choice = config.gait_cycles.events;
    let sourced = |events: &[GaitEvent], source: EventSource| -> Vec<(GaitEvent, EventOrigin)> {
        events.iter().map(|e| (*e, source.origin())).collect()
    };
    let mut notes = Vec::new();
    // The plates' events (empty unless asked for), laid over a base's.
    let mut plates = Vec::new();
    if choice.uses_plates() && !session.force_plates.is_empty() {
        let options = AssignOptions {
            max_distance_m: config.kinetics.plate_foot_max_distance_m,
            max_contact_s: config.kinetics.max_plate_contact_s,
            vertical: session.meta.lab.vertical,
        };
        let assigned =
            assign_plates(&session.force_plates, &left.time, [Some(left), Some(right)], options, &mut Vec::new());
        let (events, why) = plate_events(
            &session.force_plates,
            &assigned.contacts,
            [left, right],
            &left.time,
            session.meta.lab.vertical,
            config.grf_estimate.plate_threshold_n,
        );
        plates = events;
        notes.extend(why);
    }
    let threshold = config.grf_estimate.plate_threshold_n;
    // A base's events with the plates' laid over them, and the note saying how many moved.
    let on_plates = |base: Vec<(GaitEvent, EventOrigin)>| -> (Vec<(GaitEvent, EventOrigin)>, Option<String>) {
        if !choice.uses_plates() {
            return (base, None);
        }
        let (merged, replaced) = with_plate_events(&base, &plates);
        let note = format!(
            "{replaced} of {} events from the force plates' {threshold} N crossings ({} plate events)",
            base.len(),
            plates.len()
        );
        (merged, Some(note))
    };
    let kinematic = || {
        let (events, note) = on_plates(sourced(&ours.events, EventSource::Kinematic));
        (gait_cycles_sourced(&events, EventSource::Kinematic, &inputs), note)
    };
    if choice.uses_file()
        && let Some(events) = file_events(&session.events)
    {
        let (merged, note) = on_plates(sourced(&events, EventSource::File));
        let from_file = gait_cycles_sourced(&merged, EventSource::File, &inputs);
        if !from_file.strides.is_empty() {
            notes.extend(note);
            return Ok((from_file, notes));
        }
        let (mut c, note) = kinematic();
        notes.extend(note);
        c.warnings.push(format!(
            "the file's {} gait events give no complete stride (two touch-downs of one foot with its toe-off between): cycles from the kinematic events",
            events.len()
        ));
        return Ok((c, notes));
    }
    let (c, note) = kinematic();
    notes.extend(note);
    Ok((c, notes))
}

/// One side's spatio-temporal note: speed, cadence, stride length and stance as mean ± SD over
/// its strides; a side with one stride has no SD, so it gets the value and "1 stride" (not
/// "± NaN"). `None` without a stride. `s` is [`GaitCycles::summary`]'s order.
fn side_note(side: Side, s: &[MeanSd]) -> Option<String> {
    let n = s.first()?.n;
    if n == 0 || s.len() < 7 {
        return None;
    }
    let f = |m: &MeanSd, digits: usize| {
        if m.n >= 2 && m.sd.is_finite() {
            format!("{:.digits$} ± {:.digits$}", m.mean, m.sd)
        } else {
            format!("{:.digits$}", m.mean)
        }
    };
    let label = if n == 1 { format!("{side:?} (1 stride)") } else { format!("{side:?}") };
    Some(format!(
        "{label}: speed {} m/s, cadence {} steps/min, stride {} m, stance {} %",
        f(&s[0], 2),
        f(&s[1], 1),
        f(&s[2], 3),
        f(&s[6], 1)
    ))
}

impl Stage for GaitCyclesStage {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "gait cycles: strides, spatio-temporal parameters, curves over 0-100 % of the cycle"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::Segments, Product::GaitEvents]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::GaitCycles]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::GaitCycles, Section::GrfEstimate, Section::Kinetics]
    }
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        _inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let (c, event_notes) = cycles_with(session, derived, config)?;
        let count = |s: Side| c.strides.iter().filter(|x| x.side == s).count();
        let mut notes = vec![format!(
            "{} left and {} right strides from the {} events{}",
            count(Side::Left),
            count(Side::Right),
            c.source.name(),
            if c.in_place { ", walking in place (lengths on the belt)" } else { "" }
        )];
        notes.extend(event_notes);
        for side in [Side::Left, Side::Right] {
            if let Some(note) = side_note(side, &c.summary(side)) {
                notes.push(note);
            }
        }
        let warnings = c.warnings.clone();
        Ok(StageOutput { derived: Derived { gait_cycles: Some(c), ..Derived::default() }, warnings, notes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(values: &[f64]) -> [MeanSd; 8] {
        std::array::from_fn(|k| MeanSd::of(values.iter().map(|v| v * (k + 1) as f64)))
    }

    /// One stride: the mean and "1 stride", never "± NaN"; two or more: mean ± SD.
    #[test]
    fn side_notes_without_an_sd_for_one_stride() {
        let one = side_note(Side::Left, &summary(&[1.2])).unwrap();
        assert_eq!(one, "Left (1 stride): speed 1.20 m/s, cadence 2.4 steps/min, stride 3.600 m, stance 8.4 %");
        let two = side_note(Side::Right, &summary(&[1.0, 1.2])).unwrap();
        assert!(!two.contains("NaN") && !two.contains("stride)"), "{two}");
        assert!(two.starts_with("Right: speed 1.10 ± 0.14 m/s, cadence 2.2 ± 0.3 steps/min"), "{two}");
        assert_eq!(side_note(Side::Left, &summary(&[])), None);
    }
}
