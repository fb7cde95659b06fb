//! Merging sessions imported from several files of one trial (e.g. a TRC, a GRF MOT and an EMG
//! ANC; or a Nexus markers CSV and devices CSV) onto one time base.
//!
//! Each source keeps its own times (its `t = 0` is its first stored frame, or the file's own
//! clock for OpenSim files), shifted by its offset; by default every offset is 0, which is
//! right for the files of one OpenSim trial (TRC, MOT and ANC share the trial clock) and for
//! Nexus exports of the same frame range.

use crate::session::{Session, Subject};
use crate::units::Seconds;

/// Why sessions cannot be merged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeError {
    #[error("nothing to merge")]
    Empty,
    #[error("{offsets} offsets given for {sessions} sources")]
    OffsetCount { offsets: usize, sessions: usize },
    #[error(
        "time offset {value} s for {source_name} (offset {index}) is not usable: offsets must be finite and within ±{MAX_OFFSET_S} s"
    )]
    Offset { index: usize, source_name: String, value: f64 },
    #[error("{what} present in both {first} and {second}")]
    Conflict { what: String, first: String, second: String },
    #[error("{first} is {first_vertical}-up but {second} is {second_vertical}-up; convert one first")]
    Vertical { first: String, first_vertical: String, second: String, second_vertical: String },
}

fn source_name(s: &Session) -> String {
    let names: Vec<&str> = s.meta.sources.iter().map(|f| f.name.as_str()).collect();
    if names.is_empty() { "(unnamed source)".to_string() } else { names.join("+") }
}

/// Largest time offset `merge` accepts (s): one day, beyond any trial; a larger one would push
/// the session's nanosecond time stamps out of range.
pub const MAX_OFFSET_S: f64 = 86_400.0;

/// Merges `sessions` into one. `offsets` is empty (all 0) or one offset per session, added to
/// every time of that session (its series' start, its events) and recorded as the
/// `time_offset` of its [`SourceFile`](crate::session::SourceFile)s.
///
/// Point series of the same kind, force plates of the same name, analog channels of the same
/// name or two dynamometers conflict: the error names both files. The subject is merged field
/// by field (first value wins; a differing second value is noted in a warning). The first
/// session's `first_frame` and start time are kept; the walking direction is detected again.
pub fn merge(sessions: Vec<Session>, offsets: &[Seconds]) -> Result<Session, MergeError> {
    if sessions.is_empty() {
        return Err(MergeError::Empty);
    }
    if !offsets.is_empty() && offsets.len() != sessions.len() {
        return Err(MergeError::OffsetCount { offsets: offsets.len(), sessions: sessions.len() });
    }
    for (i, (o, s)) in offsets.iter().zip(&sessions).enumerate() {
        if !(o.0.is_finite() && o.0.abs() <= MAX_OFFSET_S) {
            return Err(MergeError::Offset { index: i + 1, source_name: source_name(s), value: o.0 });
        }
    }
    let mut out = Session::default();
    // Which file each entry came from, for the conflict messages.
    let mut point_from: Vec<String> = Vec::new();
    let mut plate_from: Vec<String> = Vec::new();
    let mut analog_from: Vec<String> = Vec::new();
    let mut dyn_from = String::new();
    let mut lab_from: Option<String> = None;
    let mut first_frames: Vec<Option<u64>> = Vec::new();
    for (i, mut s) in sessions.into_iter().enumerate() {
        let off = offsets.get(i).copied().unwrap_or(Seconds(0.0));
        let name = source_name(&s);
        shift(&mut s, off);
        if i == 0 {
            out.meta.start_time_ns = s.meta.start_time_ns;
            out.meta.first_frame = s.meta.first_frame;
        } else if out.meta.first_frame.is_none() {
            out.meta.first_frame = s.meta.first_frame;
        }
        // Lab axes matter only for sources with positions or forces (an ANC has neither).
        if !s.points.is_empty() || !s.force_plates.is_empty() {
            match &lab_from {
                None => {
                    out.meta.lab = s.meta.lab;
                    lab_from = Some(name.clone());
                }
                Some(first) if s.meta.lab.vertical != out.meta.lab.vertical => {
                    return Err(MergeError::Vertical {
                        first: first.clone(),
                        first_vertical: out.meta.lab.vertical.to_string(),
                        second: name,
                        second_vertical: s.meta.lab.vertical.to_string(),
                    });
                }
                Some(_) => {}
            }
        }
        for p in s.points {
            if let Some(j) = out.points.iter().position(|q| q.kind == p.kind) {
                return Err(MergeError::Conflict {
                    what: format!("{:?} series", p.kind),
                    first: point_from.get(j).cloned().unwrap_or_default(),
                    second: name,
                });
            }
            out.points.push(p);
            point_from.push(name.clone());
        }
        for p in s.force_plates {
            if let Some(j) = out.force_plates.iter().position(|q| q.name == p.name) {
                return Err(MergeError::Conflict {
                    what: format!("force plate {:?}", p.name),
                    first: plate_from.get(j).cloned().unwrap_or_default(),
                    second: name,
                });
            }
            out.force_plates.push(p);
            plate_from.push(name.clone());
        }
        for a in s.analogs {
            if let Some(j) = out.analogs.iter().position(|q| q.name == a.name) {
                return Err(MergeError::Conflict {
                    what: format!("analog channel {:?}", a.name),
                    first: analog_from.get(j).cloned().unwrap_or_default(),
                    second: name,
                });
            }
            out.analogs.push(a);
            analog_from.push(name.clone());
        }
        if let Some(d) = s.dynamometer {
            if out.dynamometer.is_some() {
                return Err(MergeError::Conflict { what: "dynamometer".into(), first: dyn_from, second: name });
            }
            out.dynamometer = Some(d);
            dyn_from = name.clone();
        }
        out.events.extend(s.events);
        merge_subject(&mut out.meta.subject, s.meta.subject, &name, &mut out.meta.warnings);
        for p in s.meta.subject_prefixes {
            if !out.meta.subject_prefixes.contains(&p) {
                out.meta.subject_prefixes.push(p);
            }
        }
        first_frames.extend(std::iter::repeat_n(s.meta.first_frame, s.meta.sources.len()));
        out.meta.sources.extend(s.meta.sources);
        out.meta.warnings.extend(s.meta.warnings.into_iter().map(|w| format!("{name}: {w}")));
    }
    let frames: Vec<(String, u64)> = out
        .meta
        .sources
        .iter()
        .zip(first_frames.iter())
        .filter_map(|(f, ff)| ff.map(|ff| (f.name.clone(), ff)))
        .collect();
    if frames.windows(2).any(|w| w[0].1 != w[1].1) {
        out.meta.warnings.push(format!(
            "sources start at different capture frames {frames:?} but were aligned at t = 0; \
             pass offsets if they are crops of one capture"
        ));
    }
    out.events.sort_by(|a, b| a.time.0.total_cmp(&b.time.0));
    out.meta.lab.walking = out.detect_walking_direction();
    Ok(out)
}

/// Adds `off` to every time of the session and records it on its sources.
fn shift(s: &mut Session, off: Seconds) {
    let mv = |t: &mut Seconds| t.0 += off.0;
    s.points.iter_mut().for_each(|p| mv(&mut p.time.start));
    s.force_plates.iter_mut().for_each(|p| mv(&mut p.time.start));
    s.analogs.iter_mut().for_each(|a| mv(&mut a.time.start));
    if let Some(d) = &mut s.dynamometer {
        mv(&mut d.time.start);
    }
    s.events.iter_mut().for_each(|e| mv(&mut e.time));
    s.meta.sources.iter_mut().for_each(|f| mv(&mut f.time_offset));
}

fn merge_subject(into: &mut Subject, from: Subject, source: &str, warnings: &mut Vec<String>) {
    fn field<T: PartialEq + std::fmt::Debug>(
        a: &mut Option<T>,
        b: Option<T>,
        what: &str,
        source: &str,
        warnings: &mut Vec<String>,
    ) {
        match (a.as_ref(), b) {
            (None, b) => *a = b,
            (Some(x), Some(y)) if *x != y => {
                warnings.push(format!("subject {what}: {source} says {y:?}, keeping {x:?}"));
            }
            _ => {}
        }
    }
    field(&mut into.name, from.name, "name", source, warnings);
    field(&mut into.body_mass, from.body_mass, "body mass", source, warnings);
    field(&mut into.height, from.height, "height", source, warnings);
    field(&mut into.leg_length_left, from.leg_length_left, "left leg length", source, warnings);
    field(&mut into.leg_length_right, from.leg_length_right, "right leg length", source, warnings);
    field(&mut into.knee_width_left, from.knee_width_left, "left knee width", source, warnings);
    field(&mut into.knee_width_right, from.knee_width_right, "right knee width", source, warnings);
    field(&mut into.ankle_width_left, from.ankle_width_left, "left ankle width", source, warnings);
    field(&mut into.ankle_width_right, from.ankle_width_right, "right ankle width", source, warnings);
    for (k, v) in from.other {
        let mut cur = into.other.get(&k).copied();
        field(&mut cur, Some(v), &k, source, warnings);
        if let Some(c) = cur {
            into.other.insert(k, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::{AnalogChannel, SourceFile, TimeBase};
    use crate::units::Hz;

    fn one(name: &str, channel: &str) -> Session {
        let mut s = Session::default();
        s.meta.sources.push(SourceFile { name: name.into(), ..Default::default() });
        s.analogs.push(AnalogChannel {
            name: channel.into(),
            description: String::new(),
            unit: "V".into(),
            time: TimeBase::new(Hz(10.0), Seconds(0.0), 3),
            samples: vec![1.0, 2.0, 3.0],
        });
        s
    }

    #[test]
    fn offsets_must_be_finite_and_bounded() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e12] {
            let e = merge(vec![Session::default(), Session::default()], &[Seconds(0.0), Seconds(bad)]).unwrap_err();
            assert!(matches!(e, MergeError::Offset { index: 2, .. }), "{bad}: {e}");
            assert!(e.to_string().contains("offset 2"), "{e}");
        }
        assert!(merge(vec![Session::default(), Session::default()], &[Seconds(0.0), Seconds(-3600.0)]).is_ok());
    }

    #[test]
    fn offsets_and_conflicts() {
        let m = merge(vec![one("a.anc", "X"), one("b.anc", "Y")], &[Seconds(0.0), Seconds(0.5)]).unwrap();
        assert_eq!(m.analogs[1].time.start, Seconds(0.5));
        assert_eq!(m.meta.sources[1].time_offset, Seconds(0.5));
        assert_eq!(m.meta.sources.len(), 2);
        let e = merge(vec![one("a.anc", "X"), one("b.anc", "X")], &[]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("a.anc") && msg.contains("b.anc"), "{msg}");
        assert!(matches!(
            merge(vec![one("a", "X")], &[Seconds(1.0), Seconds(2.0)]),
            Err(MergeError::OffsetCount { .. })
        ));
    }
}
