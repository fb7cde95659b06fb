//! Plate-to-foot assignment (stage `kinetics`, and `validate grf` through
//! [`crate::validate::grf::measured_feet`]), built so that it cannot be silently wrong.
//!
//! - A contact is a run of frames with a valid CoP on one plate. It goes to the foot whose centre
//!   (mid-point of its proximal and distal points) is nearest to the contact's mean CoP (median
//!   distance over the run), if within `kinetics.plate_foot_max_distance_m`.
//! - Per-foot ground reactions (plates named `left`/`right`, e.g. from an OpenSim GRF file) are
//!   already assigned: below the CoP threshold the (small) measured force is applied at the
//!   foot's centre, so the leg's loads are known over the whole cycle, swing included.
//! - Frames where the assignment is doubtful are **unknown** for the feet concerned, never a
//!   guess, and each doubtful span is a [`PlateFault`] naming the plate and the time span:
//!   - two feet on one plate: at that frame both feet are still (centre slower than
//!     [`FOOT_STILL_M_S`]: a swing foot passing over a plate moves several m/s) and either both
//!     foot centres are inside the plate's outline or the CoP lies between the feet (its
//!     projection on the line joining the foot centres in the middle half of it, within half
//!     their distance of that line); both feet are unknown there (the plate's load cannot be
//!     split), unless a foot has a clean load from another plate;
//!   - a contact longer than `kinetics.max_plate_contact_s`: more than one stance (e.g. two feet
//!     one after the other), the whole contact doubtful, as above;
//!   - one foot on two plates at once: that foot is unknown at those frames.
//!
//! Plate wrenches are taken at the sample nearest each marker frame (not re-filtered).

use std::fmt;

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::{Side, Wrench};
use crate::session::{Axis, ForcePlate, Session, TimeBase, Vec3};
use crate::signal::finite_median as median;

/// A foot whose centre moves slower than this (m/s) may be standing on a plate.
pub const FOOT_STILL_M_S: f64 = 1.0;

/// What made a span of plate frames doubtful.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultKind {
    /// Both feet on the plate (both centres over it, or the CoP between them).
    TwoFeet,
    /// The contact lasts `duration_s`, longer than `limit_s` (`kinetics.max_plate_contact_s`).
    LongContact { duration_s: f64, limit_s: f64 },
    /// `foot` loads this plate and `other` at the same frames.
    OneFootTwoPlates { foot: Side, other: String },
}

/// A doubtful span of one plate's frames (module doc): those frames are invalid for inverse
/// dynamics and validation.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateFault {
    /// Plate name (the 1-based C3D number).
    pub plate: String,
    pub kind: FaultKind,
    /// First and last frame time of the span (s).
    pub start_s: f64,
    pub end_s: f64,
}

impl fmt::Display for PlateFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plate {}, {:.3}–{:.3} s: ", self.plate, self.start_s, self.end_s)?;
        match &self.kind {
            FaultKind::TwoFeet => f.write_str("both feet on the plate")?,
            FaultKind::LongContact { duration_s, limit_s } => write!(
                f,
                "one contact of {duration_s:.2} s, longer than a stance (kinetics.max_plate_contact_s = {limit_s} s)"
            )?,
            FaultKind::OneFootTwoPlates { foot, other } => {
                write!(f, "the {} foot is on plates {} and {other} at once", foot.name(), self.plate)?
            }
        }
        f.write_str("; those frames are invalid for inverse dynamics and validation")
    }
}

/// The plates' ground reaction on each foot.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateFeet {
    /// Ground on foot, [left, right], per marker frame; `None` where the foot is on no plate or
    /// the frame is doubtful.
    pub wrenches: [Vec<Option<Wrench>>; 2],
    /// Frames where the foot's plate load is doubtful ([`PlateFault`]): unknown, and not to be
    /// replaced by an estimate either.
    pub doubtful: [Vec<bool>; 2],
    pub faults: Vec<PlateFault>,
    /// Every contact of every plate, in plate then time order, with the foot it went to.
    pub contacts: Vec<AssignedContact>,
}

/// One contact of one plate (a run of marker frames with a valid CoP; for a per-foot plate, a
/// run of frames where its foot's CoP is valid) and the foot it went to: what the plate-onset
/// gait events are taken from ([`crate::gait::plate_events`]).
#[derive(Debug, Clone, PartialEq)]
pub struct AssignedContact {
    /// Index of the plate in the plates given to [`assign_plates`].
    pub plate: usize,
    /// The foot the contact went to; `None` when no foot was near enough.
    pub foot: Option<Side>,
    /// Its marker frames.
    pub frames: std::ops::Range<usize>,
    /// Whether any of its frames is doubtful for that foot ([`PlateFault`]: two feet, longer
    /// than a stance, the foot on two plates at once).
    pub doubtful: bool,
}

impl PlateFeet {
    /// No plate: every foot free of plates at every frame.
    pub fn none(frames: usize) -> Self {
        Self {
            wrenches: [vec![None; frames], vec![None; frames]],
            doubtful: [vec![false; frames], vec![false; frames]],
            faults: Vec::new(),
            contacts: Vec::new(),
        }
    }
}

/// Settings of [`assign_plates`] (from `[kinetics]`).
#[derive(Debug, Clone, Copy)]
pub struct AssignOptions {
    /// `plate_foot_max_distance_m` (m).
    pub max_distance_m: f64,
    /// `max_plate_contact_s` (s).
    pub max_contact_s: f64,
    pub vertical: Axis,
}

/// Runs of `true` in `flags` as `start..end` ranges.
fn runs(flags: &[bool]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut f = 0;
    while f < flags.len() {
        if !flags[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < flags.len() && flags[f] {
            f += 1;
        }
        out.push(start..f);
    }
    out
}

/// Whether the horizontal projection of `q` is inside the convex outline `corners`.
pub(crate) fn inside(corners: &[Vec3; 4], q: Vec3, up: Vec3) -> bool {
    let h = |v: Vec3| v - up * v.dot(&up);
    let q = h(q);
    let mut sign = 0.0;
    for i in 0..4 {
        let (a, b) = (h(corners[i]), h(corners[(i + 1) % 4]));
        let c = (b - a).cross(&(q - a)).dot(&up);
        if c == 0.0 {
            continue;
        }
        if sign == 0.0 {
            sign = c.signum();
        } else if c.signum() != sign {
            return false;
        }
    }
    true
}

/// [`assign_plates`] on the session's plates low-passed at `cutoff_hz` first (0: as measured,
/// [`crate::dynamics::plate_filter::low_pass_plates`]).
pub fn assign_session_plates(
    session: &Session,
    time: &TimeBase,
    feet: [Option<&SegmentFrames>; 2],
    options: AssignOptions,
    cutoff_hz: f64,
    notes: &mut Vec<String>,
) -> Result<PlateFeet, String> {
    let plates =
        crate::dynamics::plate_filter::low_pass_plates(&session.force_plates, cutoff_hz, session.meta.lab.vertical)?;
    Ok(assign_plates(&plates, time, feet, options, notes))
}

/// Per-frame ground reaction of each foot from the plates (module doc). `notes` gets one line
/// per contact (which foot, or none).
pub fn assign_plates(
    plates: &[ForcePlate],
    time: &TimeBase,
    feet: [Option<&SegmentFrames>; 2],
    options: AssignOptions,
    notes: &mut Vec<String>,
) -> PlateFeet {
    let n = time.len;
    let up = options.vertical.unit();
    let centre = |s: &SegmentFrames, f: usize| -> Option<Vec3> {
        (*s.valid.get(f)?).then(|| (s.proximal[f] + s.distal[f]) / 2.0)
    };
    let centre_of = |k: usize, f: usize| feet[k].and_then(|s| centre(s, f));
    // Foot centre speed (m/s) by central differences where both neighbours are known.
    let still = |k: usize, f: usize| -> bool {
        let (a, b) = (f.saturating_sub(1), (f + 1).min(n.saturating_sub(1)));
        match (centre_of(k, a), centre_of(k, b)) {
            (Some(p), Some(q)) if b > a => (q - p).norm() * time.rate.0 / (b - a) as f64 <= FOOT_STILL_M_S,
            _ => false,
        }
    };
    // Per plate: its load on each foot, and the frames where that load is doubtful.
    let mut per_plate: Vec<[Vec<Option<Wrench>>; 2]> = Vec::with_capacity(plates.len());
    let mut plate_doubtful: Vec<Vec<bool>> = Vec::with_capacity(plates.len());
    let mut faults = Vec::new();
    let mut contacts_out: Vec<AssignedContact> = Vec::new();
    let span = |plate: &ForcePlate, kind: FaultKind, r: &std::ops::Range<usize>| PlateFault {
        plate: plate.name.clone(),
        kind,
        start_s: time.time(r.start).0,
        end_s: time.time(r.end - 1).0,
    };
    for (index, plate) in plates.iter().enumerate() {
        let mut out = [vec![None; n], vec![None; n]];
        let mut doubtful = vec![false; n];
        let sample_index = |f: usize| -> Option<usize> {
            let k = ((time.time(f).0 - plate.time.start.0) * plate.time.rate.0).round();
            (k >= 0.0 && (k as usize) < plate.time.len).then_some(k as usize)
        };
        let per_foot = match plate.name.as_str() {
            "left" => Some(0),
            "right" => Some(1),
            _ => None,
        };
        if let Some(s) = per_foot {
            for (f, slot) in out[s].iter_mut().enumerate() {
                let Some(k) = sample_index(f) else { continue };
                if plate.cop_valid[k] {
                    *slot = Some(Wrench::from_plate(plate.cop[k], plate.force[k], plate.free_moment[k]));
                } else if plate.valid[k] {
                    // Below the CoP threshold (foot off, or barely touching): the small measured
                    // force, applied at the foot's centre since its point is unknown.
                    if let Some(at) = centre_of(s, f) {
                        *slot = Some(Wrench::new(plate.force[k], Vec3::zeros(), at));
                    }
                }
            }
            let foot = if s == 0 { Side::Left } else { Side::Right };
            let loaded: Vec<bool> = (0..n)
                .map(|f| sample_index(f).is_some_and(|k| plate.cop_valid.get(k).copied().unwrap_or(false)))
                .collect();
            for frames in runs(&loaded) {
                contacts_out.push(AssignedContact { plate: index, foot: Some(foot), frames, doubtful: false });
            }
            notes.push(format!("per-foot ground reaction {} applied to the {} foot", plate.name, plate.name));
            per_plate.push(out);
            plate_doubtful.push(doubtful);
            continue;
        }
        // The plate sample nearest each frame.
        let sample: Vec<Option<(Vec3, Vec3, Vec3)>> = (0..n)
            .map(|f| {
                let k = sample_index(f)?;
                plate.cop_valid[k].then(|| (plate.cop[k], plate.force[k], plate.free_moment[k]))
            })
            .collect();
        let contacts = runs(&sample.iter().map(Option::is_some).collect::<Vec<_>>());
        for run in contacts {
            let cops: Vec<Vec3> = run.clone().filter_map(|i| sample[i].map(|s| s.0)).collect();
            let mean_cop = cops.iter().sum::<Vec3>() / cops.len() as f64;
            let distance = |k: usize| -> Option<f64> {
                median(run.clone().filter_map(|i| centre_of(k, i)).map(|c| (c - mean_cop).norm()).collect())
            };
            let (dl, dr) = (distance(0), distance(1));
            let max_distance = options.max_distance_m;
            let side = match (dl, dr) {
                (Some(l), Some(r)) if l <= r && l <= max_distance => Some(0),
                (Some(l), None) if l <= max_distance => Some(0),
                (_, Some(r)) if r <= max_distance => Some(1),
                _ => None,
            };
            let (t0, t1) = (time.time(run.start).0, time.time(run.end - 1).0);
            let Some(s) = side else {
                notes.push(format!(
                    "plate {} contact {t0:.3}–{t1:.3} s: no foot within {max_distance} m, not used",
                    plate.name
                ));
                contacts_out.push(AssignedContact { plate: index, foot: None, frames: run.clone(), doubtful: false });
                continue;
            };
            let foot = if s == 0 { Side::Left } else { Side::Right };
            contacts_out.push(AssignedContact { plate: index, foot: Some(foot), frames: run.clone(), doubtful: false });
            for i in run.clone() {
                if let Some((cop, force, free)) = sample[i] {
                    out[s][i] = Some(Wrench::from_plate(cop, force, free));
                }
            }
            notes.push(format!(
                "plate {} contact {t0:.3}–{t1:.3} s assigned to the {} foot",
                plate.name,
                if s == 0 { "left" } else { "right" }
            ));
            // More than one stance in one contact.
            let duration_s = run.len() as f64 / time.rate.0;
            if duration_s > options.max_contact_s {
                doubtful[run.clone()].iter_mut().for_each(|d| *d = true);
                faults.push(span(plate, FaultKind::LongContact { duration_s, limit_s: options.max_contact_s }, &run));
            }
            // Two feet on the plate.
            let two: Vec<bool> = run
                .clone()
                .map(|i| {
                    let (Some(a), Some(b), Some((cop, ..))) = (centre_of(0, i), centre_of(1, i), sample[i]) else {
                        return false;
                    };
                    if !(still(0, i) && still(1, i)) {
                        return false;
                    }
                    if plate.corners.is_some_and(|c| inside(&c, a, up) && inside(&c, b, up)) {
                        return true;
                    }
                    let h = |v: Vec3| v - up * v.dot(&up);
                    let (a, b, c) = (h(a), h(b), h(cop));
                    let ab = b - a;
                    let sep = ab.norm();
                    if sep < 1e-3 {
                        return false;
                    }
                    let t = (c - a).dot(&ab) / (sep * sep);
                    let off = (c - a - ab * t).norm();
                    (0.25..=0.75).contains(&t) && off <= 0.5 * sep
                })
                .collect();
            for r in runs(&two) {
                let r = run.start + r.start..run.start + r.end;
                doubtful[r.clone()].iter_mut().for_each(|d| *d = true);
                faults.push(span(plate, FaultKind::TwoFeet, &r));
            }
        }
        per_plate.push(out);
        plate_doubtful.push(doubtful);
    }

    // Combine the plates per foot and frame.
    let mut result = PlateFeet::none(n);
    for (k, (wrenches, doubtful)) in result.wrenches.iter_mut().zip(result.doubtful.iter_mut()).enumerate() {
        let mut two_plates = vec![None; n];
        for f in 0..n {
            // The first two plates loading this foot at this frame.
            let mut on = (0..plates.len()).filter(|&p| per_plate[p][k][f].is_some());
            match (on.next(), on.next()) {
                (None, _) => doubtful[f] = plate_doubtful.iter().any(|d| d[f]),
                (Some(p), None) if !plate_doubtful[p][f] => wrenches[f] = per_plate[p][k][f],
                (Some(_), None) => doubtful[f] = true,
                (Some(p), Some(q)) => {
                    doubtful[f] = true;
                    two_plates[f] = Some((p, q));
                }
            }
        }
        let flags: Vec<bool> = two_plates.iter().map(Option::is_some).collect();
        for r in runs(&flags) {
            // Name the pair of the span's first frame (a span rarely changes pair).
            let Some((p, q)) = two_plates[r.start] else { continue };
            let foot = if k == 0 { Side::Left } else { Side::Right };
            faults.push(span(&plates[p], FaultKind::OneFootTwoPlates { foot, other: plates[q].name.clone() }, &r));
        }
    }
    faults.sort_by(|a, b| a.start_s.total_cmp(&b.start_s).then_with(|| a.plate.cmp(&b.plate)));
    result.faults = faults;
    for c in &mut contacts_out {
        if let Some(foot) = c.foot {
            let k = usize::from(foot == Side::Right);
            c.doubtful = c.frames.clone().any(|f| result.doubtful[k][f]);
        }
    }
    result.contacts = contacts_out;
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::{Hz, Seconds};
    use nalgebra::Matrix3;

    const N: usize = 50;

    fn foot(name: &str, at: Vec3, speed: f64) -> SegmentFrames {
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), N);
        let p: Vec<Vec3> = (0..N).map(|f| at + Vec3::new(speed * f as f64 / 100.0, 0.0, 0.0)).collect();
        let d: Vec<Vec3> = p.iter().map(|q| q + Vec3::new(0.15, 0.0, -0.05)).collect();
        SegmentFrames {
            name: name.into(),
            proximal_name: "ankle".into(),
            distal_name: "toe".into(),
            time,
            origin: p.clone(),
            rotation: vec![Matrix3::identity(); N],
            proximal: p,
            distal: d,
            valid: vec![true; N],
        }
    }

    /// A plate 0.5 m square centred at `centre` (z = 0), CoP at `cop` over frames `on`.
    fn plate(name: &str, centre: Vec3, cop: Vec3, on: std::ops::Range<usize>, fz: f64) -> ForcePlate {
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), N);
        let c = |x: f64, y: f64| centre + Vec3::new(x, y, 0.0);
        let cop_valid: Vec<bool> = (0..N).map(|f| on.contains(&f)).collect();
        ForcePlate {
            name: name.into(),
            plate_type: 2,
            corners: Some([c(0.25, 0.25), c(-0.25, 0.25), c(-0.25, -0.25), c(0.25, -0.25)]),
            time,
            force: vec![Vec3::new(0.0, 0.0, fz); N],
            moment: vec![Vec3::zeros(); N],
            cop: vec![cop; N],
            free_moment: vec![Vec3::zeros(); N],
            valid: vec![true; N],
            cop_valid,
        }
    }

    fn options() -> AssignOptions {
        AssignOptions { max_distance_m: 0.25, max_contact_s: 1.5, vertical: Axis::PosZ }
    }

    #[test]
    fn two_still_feet_on_one_plate_are_doubtful_for_both() {
        let (l, r) =
            (foot("foot_l", Vec3::new(-0.05, 0.1, 0.08), 0.0), foot("foot_r", Vec3::new(-0.05, -0.1, 0.08), 0.0));
        let p = plate("1", Vec3::zeros(), Vec3::new(0.0, 0.0, 0.0), 0..N, 700.0);
        let time = l.time;
        let out = assign_plates(&[p], &time, [Some(&l), Some(&r)], options(), &mut Vec::new());
        assert!(out.wrenches.iter().all(|w| w.iter().all(Option::is_none)), "no load goes to a foot");
        assert!(out.doubtful.iter().all(|d| d.iter().all(|x| *x)));
        assert_eq!(out.faults.len(), 1);
        assert_eq!(out.faults[0].kind, FaultKind::TwoFeet);
        assert_eq!(
            out.faults[0].to_string(),
            "plate 1, 0.000–0.490 s: both feet on the plate; those frames are invalid for inverse dynamics and validation"
        );
    }

    #[test]
    fn a_swing_foot_passing_over_the_plate_is_not_a_second_foot() {
        let l = foot("foot_l", Vec3::new(-0.05, 0.1, 0.08), 0.0);
        let r = foot("foot_r", Vec3::new(-1.0, -0.1, 0.15), 4.0);
        let p = plate("1", Vec3::zeros(), Vec3::new(0.0, 0.1, 0.0), 5..45, 700.0);
        let out = assign_plates(&[p], &l.time.clone(), [Some(&l), Some(&r)], options(), &mut Vec::new());
        assert!(out.faults.is_empty(), "{:?}", out.faults);
        assert_eq!(out.wrenches[0].iter().filter(|w| w.is_some()).count(), 40);
        assert!(out.doubtful.iter().all(|d| d.iter().all(|x| !*x)));
    }

    #[test]
    fn one_foot_on_two_plates_and_a_long_contact_are_doubtful() {
        let l = foot("foot_l", Vec3::new(-0.05, 0.1, 0.08), 0.0);
        let r = foot("foot_r", Vec3::new(-1.5, -0.1, 0.08), 0.0);
        let c = Vec3::new(0.0, 0.1, 0.0);
        let plates = [
            plate("1", Vec3::new(0.25, 0.0, 0.0), c, 10..30, 300.0),
            plate("2", Vec3::new(-0.25, 0.0, 0.0), c, 20..40, 300.0),
        ];
        let out = assign_plates(&plates, &l.time.clone(), [Some(&l), Some(&r)], options(), &mut Vec::new());
        assert_eq!(out.faults.len(), 1, "{:?}", out.faults);
        assert_eq!(out.faults[0].kind, FaultKind::OneFootTwoPlates { foot: Side::Left, other: "2".into() });
        for f in 0..N {
            assert_eq!(out.doubtful[0][f], (20..30).contains(&f), "frame {f}");
            assert_eq!(out.wrenches[0][f].is_some(), (10..20).contains(&f) || (30..40).contains(&f), "frame {f}");
            assert!(!out.doubtful[1][f]);
        }
        let short = AssignOptions { max_contact_s: 0.15, ..options() };
        let out = assign_plates(&plates[..1], &l.time.clone(), [Some(&l), Some(&r)], short, &mut Vec::new());
        assert!(matches!(out.faults[0].kind, FaultKind::LongContact { .. }), "{:?}", out.faults);
        assert!((10..30).all(|f| out.doubtful[0][f] && out.doubtful[1][f] && out.wrenches[0][f].is_none()));
    }
}
