//! Gait events from the force plates, for the cycles (`gait_cycles.events = "plates_then_file"`
//! or `"plates_then_kinematic"`): where a foot's stance is on a plate, its touch-down and toe-off
//! are the plate's vertical force crossing `grf_estimate.plate_threshold_n` (rising, falling),
//! linearly interpolated between the plate's samples; elsewhere the file's (or our kinematic)
//! events stay.
//!
//! A plate contact gives events only when it cannot be the wrong foot or a partial stance:
//! - it went to a foot ([`crate::dynamics::plate_feet`]) and none of its frames is doubtful
//!   there (two feet on the plate, a contact longer than a stance, the foot on two plates);
//! - the force is below the threshold just before the onset and just after the end (a contact
//!   cut by the record's start or end, or by invalid samples, has no event there);
//! - with the plate's outline known, the foot's proximal point (ankle) is over the plate at the
//!   onset and its distal point (toe) at the end: a foot landing or leaving off the plate's edge
//!   loads it late or unloads it early.
//!
//! A plate event replaces the same foot's event of the same kind nearest to it, within half the
//! contact's duration (events of one kind of one foot are a stride apart, longer than a stance);
//! it never adds an event: with none there, the stance's events stay the base's.

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::plate_feet::{AssignedContact, inside};
use crate::gait::events::{EventKind, GaitEvent, side_index};
use crate::session::{Axis, ForcePlate, TimeBase, Vec3};

/// Marker frames around a contact's first and last frame searched for the threshold crossing
/// (the contact's frames have a valid CoP, whose import threshold may differ from the events').
const SEARCH_FRAMES: f64 = 3.0;

/// Where an event of a cycle came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EventOrigin {
    /// The file's own events (`EVENT` group).
    File,
    /// Ours, from the kinematics (stage `gait_events`).
    Kinematic,
    /// The named plate's threshold crossing.
    Plate(String),
}

impl EventOrigin {
    /// As `/gait/cycles` writes it: `file`, `kinematic` or `plate:<name>`.
    pub fn label(&self) -> String {
        match self {
            EventOrigin::File => "file".into(),
            EventOrigin::Kinematic => "kinematic".into(),
            EventOrigin::Plate(name) => format!("plate:{name}"),
        }
    }
}

/// One event from a plate.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateEvent {
    pub event: GaitEvent,
    /// The plate's name.
    pub plate: String,
    /// Duration of its contact (s): how far the event it replaces may be (half of it).
    pub contact_s: f64,
}

/// Whether `foot` stands wholly on a plate over a contact from `on` to `off` (s): with the
/// plate's outline `corners` known, its proximal point (ankle) over the plate at `on` and its
/// distal point (toe) at `off`; true without an outline. A heel landing off the plate's edge
/// loads the plate late (the foot is already down on the floor), a toe leaving off its edge
/// unloads it early: such a contact's onset and end are not the foot's events.
pub fn foot_over_plate(corners: Option<&[Vec3; 4]>, foot: &SegmentFrames, on: f64, off: f64, up: Vec3) -> bool {
    let Some(corners) = corners else { return true };
    let time = foot.time;
    let point = |t: f64, distal: bool| -> Option<Vec3> {
        let f = ((t - time.start.0) * time.rate.0).round();
        let f = (f >= 0.0).then_some(f as usize).filter(|f| foot.valid.get(*f).copied().unwrap_or(false))?;
        Some(if distal { foot.distal[f] } else { foot.proximal[f] })
    };
    let over = |p: Option<Vec3>| p.is_some_and(|p| inside(corners, p, up));
    over(point(on, false)) && over(point(off, true))
}

/// The touch-down and toe-off of every plate contact that may give them (module doc), and a
/// note for each assigned contact that gave none, saying why. `time`: the marker frames of
/// `contacts` and `feet` ([left, right]).
pub fn plate_events(
    plates: &[ForcePlate],
    contacts: &[AssignedContact],
    feet: [&SegmentFrames; 2],
    time: &TimeBase,
    vertical: Axis,
    threshold_n: f64,
) -> (Vec<PlateEvent>, Vec<String>) {
    let up = vertical.unit();
    let mut out = Vec::new();
    let mut notes = Vec::new();
    for c in contacts {
        let (Some(side), Some(plate)) = (c.foot, plates.get(c.plate)) else { continue };
        if c.frames.is_empty() {
            continue;
        }
        let (t0, t1) = (time.time(c.frames.start).0, time.time(c.frames.end - 1).0);
        let mut skip = |why: &str| {
            notes.push(format!(
                "plate {} contact {t0:.3}–{t1:.3} s ({} foot): {why}; its events stay the base's",
                plate.name,
                side.name()
            ))
        };
        if c.doubtful {
            skip("doubtful (see the kinetics warnings)");
            continue;
        }
        let rate = plate.time.rate.0;
        let margin = SEARCH_FRAMES / time.rate.0;
        let index = |t: f64| ((t - plate.time.start.0) * rate).round();
        let (a, b) = (index(t0 - margin), index(t1 + margin));
        if !(a >= 0.0 && b.is_finite() && (b as usize) < plate.time.len && b > a) {
            skip("cut by the record's start or end");
            continue;
        }
        let (a, b) = (a as usize, b as usize);
        let fz: Vec<f64> = (a..=b)
            .map(|k| if plate.valid.get(k).copied().unwrap_or(false) { plate.force[k].dot(&up) } else { f64::NAN })
            .collect();
        let last = fz.len() - 1;
        if fz.iter().any(|v| !v.is_finite()) || fz[0] >= threshold_n || fz[last] >= threshold_n {
            skip("the force is not below the threshold on both sides of it");
            continue;
        }
        let (Some(on), Some(off)) =
            (fz.iter().position(|v| *v >= threshold_n), fz.iter().rposition(|v| *v >= threshold_n))
        else {
            skip("the force never reaches the threshold");
            continue;
        };
        let at = |k: usize, lo: f64, hi: f64| {
            plate.time.start.0 + (a + k) as f64 / rate + (threshold_n - lo) / (hi - lo) / rate
        };
        // `on ≥ 1` and `off < last`: the first and last samples are below the threshold.
        let t_on = at(on - 1, fz[on - 1], fz[on]);
        let t_off = at(off, fz[off], fz[off + 1]);
        if !foot_over_plate(plate.corners.as_ref(), feet[side_index(side)], t_on, t_off, up) {
            skip("the foot is not over the plate at the onset (ankle) or the end (toe)");
            continue;
        }
        let contact_s = t_off - t_on;
        for (kind, t) in [(EventKind::TouchDown, t_on), (EventKind::ToeOff, t_off)] {
            out.push(PlateEvent { event: GaitEvent { side, kind, time: t }, plate: plate.name.clone(), contact_s });
        }
    }
    out.sort_by(|x, y| x.event.time.total_cmp(&y.event.time));
    (out, notes)
}

/// `base` (each event with its origin) with every plate event in place of the base's event of
/// the same foot and kind nearest to it, within half its contact's duration (module doc), sorted
/// by time; and how many were replaced. A base event is replaced once (by the nearest plate
/// event when two would take it).
pub fn with_plate_events(
    base: &[(GaitEvent, EventOrigin)],
    plate: &[PlateEvent],
) -> (Vec<(GaitEvent, EventOrigin)>, usize) {
    let mut out = base.to_vec();
    // (distance, plate event) of the replacement chosen for each base event.
    let mut chosen: Vec<Option<(f64, usize)>> = vec![None; out.len()];
    for (j, p) in plate.iter().enumerate() {
        let nearest = base
            .iter()
            .enumerate()
            .filter(|(_, (e, _))| e.side == p.event.side && e.kind == p.event.kind)
            .map(|(i, (e, _))| (i, (e.time - p.event.time).abs()))
            .filter(|(_, d)| *d <= 0.5 * p.contact_s)
            .min_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((i, d)) = nearest
            && chosen[i].is_none_or(|(e, _)| d < e)
        {
            chosen[i] = Some((d, j));
        }
    }
    let mut replaced = 0;
    for (i, c) in chosen.iter().enumerate() {
        if let Some((_, j)) = c {
            out[i] = (plate[*j].event, EventOrigin::Plate(plate[*j].plate.clone()));
            replaced += 1;
        }
    }
    out.sort_by(|x, y| x.0.time.total_cmp(&y.0.time));
    (out, replaced)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Side;
    use crate::units::{Hz, Seconds};
    use nalgebra::Matrix3;

    const N: usize = 200;

    /// A still foot at `at` (ankle) with its toe 0.15 m ahead, 100 Hz.
    fn foot(at: Vec3) -> SegmentFrames {
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), N);
        SegmentFrames {
            name: "foot_l".into(),
            proximal_name: "a".into(),
            distal_name: "t".into(),
            time,
            origin: vec![at; N],
            rotation: vec![Matrix3::identity(); N],
            proximal: vec![at; N],
            distal: vec![at + Vec3::new(0.15, 0.0, 0.0); N],
            valid: vec![true; N],
        }
    }

    /// A plate at 1000 Hz (0.5 m square about the origin) loaded by a trapezoid rising 0 → 400 N
    /// over 0.30–0.40 s and falling over 0.90–1.00 s: 20 N is crossed at 0.305 and 0.995 s.
    fn plate() -> ForcePlate {
        let n = 2000;
        let fz = |t: f64| 400.0 * ((t - 0.3) / 0.1).clamp(0.0, 1.0).min(((1.0 - t) / 0.1).clamp(0.0, 1.0));
        let c = |x: f64, y: f64| Vec3::new(x, y, 0.0);
        ForcePlate {
            name: "2".into(),
            plate_type: 2,
            corners: Some([c(0.25, 0.25), c(-0.25, 0.25), c(-0.25, -0.25), c(0.25, -0.25)]),
            time: TimeBase::new(Hz(1000.0), Seconds(0.0), n),
            force: (0..n).map(|k| Vec3::new(0.0, 0.0, fz(k as f64 / 1000.0))).collect(),
            moment: vec![Vec3::zeros(); n],
            cop: vec![Vec3::zeros(); n],
            free_moment: vec![Vec3::zeros(); n],
            valid: vec![true; n],
            cop_valid: (0..n).map(|k| fz(k as f64 / 1000.0) >= 20.0).collect(),
        }
    }

    fn contact(doubtful: bool) -> AssignedContact {
        AssignedContact { plate: 0, foot: Some(Side::Left), frames: 31..100, doubtful }
    }

    fn ev(side: Side, kind: EventKind, time: f64) -> GaitEvent {
        GaitEvent { side, kind, time }
    }

    #[test]
    fn events_at_the_threshold_crossings_replace_the_nearest_ones() {
        let (l, r) = (foot(Vec3::new(-0.1, 0.0, 0.08)), foot(Vec3::new(-2.0, 0.3, 0.08)));
        let time = l.time;
        let (events, notes) = plate_events(&[plate()], &[contact(false)], [&l, &r], &time, Axis::PosZ, 20.0);
        assert!(notes.is_empty(), "{notes:?}");
        assert_eq!(events.len(), 2);
        assert_eq!(events[0].event.kind, EventKind::TouchDown);
        assert!((events[0].event.time - 0.305).abs() < 1e-9, "{:?}", events[0]);
        assert!((events[1].event.time - 0.995).abs() < 1e-9, "{:?}", events[1]);
        // The file's strike 27 ms early and foot off 10 ms late are moved; the right foot's
        // events, and the left strike a stride later, stay.
        let base: Vec<(GaitEvent, EventOrigin)> = [
            ev(Side::Left, EventKind::TouchDown, 0.278),
            ev(Side::Right, EventKind::TouchDown, 0.85),
            ev(Side::Left, EventKind::ToeOff, 1.005),
            ev(Side::Left, EventKind::TouchDown, 1.4),
        ]
        .into_iter()
        .map(|e| (e, EventOrigin::File))
        .collect();
        let (merged, replaced) = with_plate_events(&base, &events);
        assert_eq!(replaced, 2);
        let origins: Vec<String> = merged.iter().map(|(_, o)| o.label()).collect();
        assert_eq!(origins, ["plate:2", "file", "plate:2", "file"]);
        assert!((merged[0].0.time - 0.305).abs() < 1e-9 && (merged[2].0.time - 0.995).abs() < 1e-9);
        assert_eq!(merged[3].0.time, 1.4);
    }

    #[test]
    fn doubtful_cut_or_off_the_plate_contacts_give_no_events() {
        let (l, r) = (foot(Vec3::new(-0.1, 0.0, 0.08)), foot(Vec3::new(-2.0, 0.3, 0.08)));
        let time = l.time;
        let run = |c: AssignedContact, p: ForcePlate, l: &SegmentFrames| {
            let (e, notes) = plate_events(&[p], &[c], [l, &r], &time, Axis::PosZ, 20.0);
            assert!(e.is_empty(), "{e:?}");
            assert_eq!(notes.len(), 1, "{notes:?}");
            notes[0].clone()
        };
        assert!(run(contact(true), plate(), &l).contains("doubtful"));
        // The record starts loaded.
        let mut cut = plate();
        for f in cut.force.iter_mut().take(400) {
            f.z = 400.0;
        }
        assert!(run(contact(false), cut, &l).contains("not below the threshold"));
        // The ankle behind the plate's edge at the onset.
        let off = foot(Vec3::new(-0.3, 0.0, 0.08));
        assert!(run(contact(false), plate(), &off).contains("not over the plate"));
        // No replacement beyond half the contact (0.69 s / 2).
        let far = [(ev(Side::Left, EventKind::TouchDown, 0.305 - 0.4), EventOrigin::Kinematic)];
        let (e, _) = plate_events(&[plate()], &[contact(false)], [&l, &r], &time, Axis::PosZ, 20.0);
        let (merged, replaced) = with_plate_events(&far, &e);
        assert_eq!((replaced, merged[0].1.clone()), (0, EventOrigin::Kinematic));
    }
}
