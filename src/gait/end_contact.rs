//! A foot's contact at a record's ends, where the kinematic events leave it unknown (before a
//! foot's first event and after its last): filled from the foot's speed or from its stride
//! timing (option `grf_estimate.contact_at_ends`), so that the GRF estimate and the loads from it
//! reach the whole tracked record.

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::Side;
use crate::gait::events::{EventKind, GaitEvent, GaitEvents, belt_velocity, walks_in_place};
use crate::session::Vec3;

/// How the unknown contact at a record's ends is filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndRule {
    /// In contact while the foot centre's speed is below the threshold.
    FootSpeed,
    /// The nearest event's state, flipped by the speed only after the speed agreed with it.
    NearestEvent,
    /// The nearest event's state, flipped where the foot's own rhythm puts the unseen events
    /// ([`stride_timing`]).
    StrideTiming,
}

/// Each foot's contact of `events`, with the frames before its first and after its last event
/// (unknown there) filled by `rule` from the horizontal speed of `feet` ([left, right]),
/// relative to the belt when the `pelvis` track walks in place: [`EndRule::FootSpeed`] in
/// contact below `speed_m_s`; [`EndRule::NearestEvent`] the nearest event's state, flipped by the
/// speed (of the slower of the ankle centre and the toe) only after the speed agreed with it
/// ([`carry_event_state`]). Unknown where the foot or its neighbouring frames are not tracked.
pub fn fill_ends(
    events: &GaitEvents,
    feet: [&SegmentFrames; 2],
    pelvis: Option<(Vec<Vec3>, Vec<bool>)>,
    speed_m_s: f64,
    rule: EndRule,
) -> [Vec<Option<bool>>; 2] {
    let mut contact = events.contact.clone();
    let [left, right] = feet;
    if contact.iter().all(|c| c.iter().all(Option::is_some)) {
        return contact;
    }
    if rule == EndRule::StrideTiming {
        let phases = phase_durations(events);
        for (k, foot) in [left, right].into_iter().enumerate() {
            let side = if k == 0 { Side::Left } else { Side::Right };
            let tracked = |f: usize| foot.valid.get(f).copied().unwrap_or(false);
            stride_timing(&mut contact[k], events, side, phases[k], &tracked);
        }
        return contact;
    }
    let up = events.directions.up;
    let belt = match pelvis {
        Some((p, v)) if walks_in_place(&p, &v, &up) => belt_velocity([left, right], &up),
        _ => Vec3::zeros(),
    };
    for (k, foot) in [left, right].into_iter().enumerate() {
        let n = contact[k].len().min(foot.time.len);
        let ok = |f: usize| foot.valid.get(f).copied().unwrap_or(false);
        // Horizontal speed of a point of the foot, relative to the belt; `None` where not tracked.
        let speed_of = |f: usize, at: &dyn Fn(usize) -> Vec3| -> Option<f64> {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            if b == a || !ok(a) || !ok(b) {
                return None;
            }
            let v = (at(b) - at(a)) * (foot.time.rate.0 / (b - a) as f64) - belt;
            let speed = (v - up * v.dot(&up)).norm();
            speed.is_finite().then_some(speed)
        };
        let centre = |f: usize| (foot.proximal[f] + foot.distal[f]) / 2.0;
        // In contact by the speed: `foot_speed` the foot centre's below the threshold;
        // `nearest_event` the slower of the ankle centre and the toe (the heel is down from
        // touch-down, the toe until toe-off, while the foot's centre already moves in push-off).
        let still = |f: usize| -> Option<bool> {
            let speed = if rule == EndRule::NearestEvent {
                let heel = speed_of(f, &|g| foot.proximal[g])?;
                heel.min(speed_of(f, &|g| foot.distal[g])?)
            } else {
                speed_of(f, &centre)?
            };
            Some(speed < speed_m_s)
        };
        if rule == EndRule::NearestEvent {
            let side = if k == 0 { Side::Left } else { Side::Right };
            carry_event_state(&mut contact[k][..n], events, side, &still);
            continue;
        }
        for (f, state) in contact[k].iter_mut().enumerate().take(n) {
            if state.is_none() {
                *state = still(f);
            }
        }
    }
    contact
}

/// [`EndRule::NearestEvent`] on one foot's `contact`: the unknown frames before the foot's
/// first event and after its last get the state the event implies, carried outward frame by
/// frame; once `still` (the speed's verdict) has agreed with the carried state, a frame where it
/// disagrees flips the state (an event the detection did not see, at the trial's end). Stops at
/// the first frame `still` cannot judge (untracked): those frames and all beyond stay unknown.
/// Without an event the foot's contact stays unknown.
fn carry_event_state(
    contact: &mut [Option<bool>],
    events: &GaitEvents,
    side: Side,
    still: &dyn Fn(usize) -> Option<bool>,
) {
    let Some((first, last)) = first_and_last(events, side) else {
        return;
    };
    let time = events.time;
    let carry = |contact: &mut [Option<bool>], frames: &mut dyn Iterator<Item = usize>, mut state: bool| {
        let mut agreed = false;
        for f in frames {
            let Some(v) = still(f) else { break };
            if v == state {
                agreed = true;
            } else if agreed {
                state = v;
            }
            contact[f] = Some(state);
        }
    };
    let n = contact.len();
    let after: Vec<usize> = (0..n).filter(|&f| contact[f].is_none() && time.time(f).0 >= last.time).collect();
    carry(contact, &mut after.into_iter(), last.kind == EventKind::TouchDown);
    let before: Vec<usize> = (0..n).rev().filter(|&f| contact[f].is_none() && time.time(f).0 < first.time).collect();
    carry(contact, &mut before.into_iter(), first.kind != EventKind::TouchDown);
}

/// `side`'s first and last event with a finite time in `events`; `None` without one.
fn first_and_last(events: &GaitEvents, side: Side) -> Option<(&GaitEvent, &GaitEvent)> {
    let own = || events.events.iter().filter(|e| e.side == side && e.time.is_finite());
    Some((own().min_by(|a, b| a.time.total_cmp(&b.time))?, own().max_by(|a, b| a.time.total_cmp(&b.time))?))
}

/// Median stance (touch-down to the same foot's next toe-off) and swing (toe-off to the next
/// touch-down) durations (s) of `side`'s complete phases in `events`; `None` without one.
fn own_phases(events: &GaitEvents, side: Side) -> (Option<f64>, Option<f64>) {
    let own: Vec<_> = events.events.iter().filter(|e| e.side == side && e.time.is_finite()).collect();
    let (mut stance, mut swing) = (Vec::new(), Vec::new());
    for w in own.windows(2) {
        let d = w[1].time - w[0].time;
        match (w[0].kind, w[1].kind) {
            (EventKind::TouchDown, EventKind::ToeOff) => stance.push(d),
            (EventKind::ToeOff, EventKind::TouchDown) => swing.push(d),
            _ => {}
        }
    }
    (crate::signal::finite_median(stance), crate::signal::finite_median(swing))
}

/// Per side ([left, right]): the (stance, swing) durations [`stride_timing`] extends a foot's
/// contact with: its own medians, else the other foot's (gait is near symmetric in time);
/// `None` where neither foot has that phase complete.
fn phase_durations(events: &GaitEvents) -> [(Option<f64>, Option<f64>); 2] {
    let (l, r) = (own_phases(events, Side::Left), own_phases(events, Side::Right));
    [(l.0.or(r.0), l.1.or(r.1)), (r.0.or(l.0), r.1.or(l.1))]
}

/// [`EndRule::StrideTiming`] on one foot's `contact`: outward from the foot's first and last
/// event the state the event implies, then the other phase, and so on, each phase lasting the
/// foot's median stance or swing ([`phase_durations`]): an unseen event at the record's end
/// falls where the foot's rhythm puts it. Unlike the speed, which crosses any threshold at a
/// time that depends on the walking speed and the foot's markers, the timing needs no constant.
/// Stops at the first untracked frame outward (those frames and all beyond stay unknown), and
/// where a phase's duration is unknown (no complete phase of that kind on either foot).
fn stride_timing(
    contact: &mut [Option<bool>],
    events: &GaitEvents,
    side: Side,
    (stance, swing): (Option<f64>, Option<f64>),
    tracked: &dyn Fn(usize) -> bool,
) {
    let Some((first, last)) = first_and_last(events, side) else {
        return;
    };
    let time = events.time;
    let n = contact.len();
    // The state `elapsed` seconds away from an event whose neighbouring phase (towards the
    // frame) is `state`.
    let at = |mut state: bool, mut elapsed: f64| -> Option<bool> {
        loop {
            let d = if state { stance? } else { swing? };
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            if elapsed < d {
                return Some(state);
            }
            elapsed -= d;
            state = !state;
        }
    };
    let after_state = last.kind == EventKind::TouchDown;
    let after: Vec<usize> = (0..n).filter(|&f| contact[f].is_none() && time.time(f).0 >= last.time).collect();
    for f in after {
        if !tracked(f) {
            break;
        }
        contact[f] = at(after_state, time.time(f).0 - last.time);
        if contact[f].is_none() {
            break;
        }
    }
    let before_state = first.kind != EventKind::TouchDown;
    let before: Vec<usize> = (0..n).rev().filter(|&f| contact[f].is_none() && time.time(f).0 < first.time).collect();
    for f in before {
        if !tracked(f) {
            break;
        }
        contact[f] = at(before_state, first.time - time.time(f).0);
        if contact[f].is_none() {
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gait::events::{Directions, contact_from_events};
    use crate::session::{Axis, TimeBase};
    use crate::units::{Hz, Seconds};

    /// Left: touch-downs at 1.0 and 2.0 s, toe-offs at 1.6 and 2.6 s (stance 0.6 s, swing 0.4 s),
    /// over 4 s at 100 Hz; the right foot has no event.
    fn walk() -> GaitEvents {
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), 400);
        let ev = |kind, t| GaitEvent { side: Side::Left, kind, time: t };
        let events = vec![
            ev(EventKind::TouchDown, 1.0),
            ev(EventKind::ToeOff, 1.6),
            ev(EventKind::TouchDown, 2.0),
            ev(EventKind::ToeOff, 2.6),
        ];
        let contact = [contact_from_events(&events, Side::Left, &time), vec![None; 400]];
        let directions = Directions::new(crate::session::Vec3::x(), Axis::PosZ).unwrap();
        GaitEvents { time, directions, events, contact }
    }

    #[test]
    fn stride_timing_extends_the_rhythm_to_both_ends() {
        let e = walk();
        let mut c = e.contact[0].clone();
        stride_timing(&mut c, &e, Side::Left, phase_durations(&e)[0], &|_| true);
        // Before 1.0 s: swing back to 0.6 s, stance back to 0.0 s; after 2.6 s: swing to 3.0 s,
        // stance to 3.6 s, swing after.
        for (t, want) in [(0.05, true), (0.55, true), (0.65, false), (0.95, false), (2.65, false), (2.95, false)] {
            assert_eq!(c[(t * 100.0) as usize], Some(want), "{t} s");
        }
        for (t, want) in [(3.05, true), (3.55, true), (3.65, false), (3.99, false)] {
            assert_eq!(c[(t * 100.0) as usize], Some(want), "{t} s");
        }
        // An untracked frame stops the extension outward.
        let mut c = e.contact[0].clone();
        stride_timing(&mut c, &e, Side::Left, phase_durations(&e)[0], &|f| f != 50);
        assert_eq!((c[49], c[50], c[51]), (None, None, Some(true)));
        // The right foot has no event: unknown, though it borrows the left's durations.
        let (stance, swing) = phase_durations(&e)[1];
        assert!((stance.unwrap() - 0.6).abs() < 1e-9 && (swing.unwrap() - 0.4).abs() < 1e-9);
        let mut r = e.contact[1].clone();
        stride_timing(&mut r, &e, Side::Right, phase_durations(&e)[1], &|_| true);
        assert!(r.iter().all(Option::is_none));
    }
}
