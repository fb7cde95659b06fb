//! Touch-down and toe-off per foot from the kinematics alone (METHODS.md §3), plate events from
//! the vertical force for validation, and their comparison.
//!
//! Directions come from the pelvis's horizontal travel (any horizontal axis, either way), falling
//! back to the session's walking axis, then to the way the feet point; Zeni's method projects on
//! the direction of travel over about one stride around each frame, so curved walks are followed;
//! a walk whose stride directions stray more than [`CURVED_WALK_DEG`] from the trial's is curved,
//! and the ground reaction's axes follow each stride there ([`stride_directions`]).
//! With less than 0.5 m of pelvis travel (treadmill) the foot speed is taken relative to the belt.
//! Two kinematic methods:
//! - `zeni` (Zeni et al. 2008): touch-down at the maximum of the ankle's forward position relative
//!   to the pelvis, toe-off at the minimum of the toe's. Each extremum is refined to sub-frame
//!   time by a parabola through the three samples around it.
//! - `velocity`: a foot is in contact while the horizontal speed of its centre (mid-point of ankle
//!   and toe) is below a threshold; the crossings, linearly interpolated, are the events.

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::Side;
use crate::session::{Axis, TimeBase, Vec3};

/// The walking frame: unit vectors along progression, to the walker's left, and up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Directions {
    pub forward: Vec3,
    /// `up × forward`: positive to the walker's left.
    pub lateral: Vec3,
    pub up: Vec3,
}

impl Directions {
    /// From a horizontal walking direction (any length) and the lab's vertical.
    pub fn new(walking: Vec3, vertical: Axis) -> Option<Self> {
        let up = vertical.unit();
        let h = walking - up * walking.dot(&up);
        let n = h.norm();
        if !n.is_finite() || n < 1e-9 {
            return None;
        }
        let forward = h / n;
        Some(Self { forward, lateral: up.cross(&forward), up })
    }

    /// (anteroposterior, mediolateral, vertical) components of `v`.
    pub fn components(&self, v: &Vec3) -> [f64; 3] {
        [v.dot(&self.forward), v.dot(&self.lateral), v.dot(&self.up)]
    }

    /// The lab axis nearest to `forward`, for naming (e.g. "+Y").
    pub fn forward_axis_name(&self) -> String {
        let k = self.forward.iamax();
        format!("{}{}", if self.forward[k] >= 0.0 { "+" } else { "−" }, ["X", "Y", "Z"].get(k).unwrap_or(&"?"))
    }

    /// The same walking frame turned to the horizontal direction `forward` (same vertical);
    /// `self` when `forward` has no horizontal part.
    pub fn turned_to(&self, forward: &Vec3) -> Self {
        let h = forward - self.up * forward.dot(&self.up);
        let n = h.norm();
        if !n.is_finite() || n < 1e-9 {
            return *self;
        }
        let forward = h / n;
        Self { forward, lateral: self.up.cross(&forward), up: self.up }
    }

    /// The walking frame at frame `f` of a walk whose progression per frame is `forward`
    /// ([`stride_directions`]; empty for a straight walk): `self` turned to `forward[f]`, or `self`
    /// where there is none.
    pub fn at(&self, forward: &[Vec3], f: usize) -> Self {
        forward.get(f).map_or(*self, |v| self.turned_to(v))
    }

    /// From the travel of `track` (first to last valid sample) when it reaches
    /// [`IN_PLACE_TRAVEL_M`] horizontally, else from `walking`.
    pub fn detect(track: &[Vec3], valid: &[bool], vertical: Axis, walking: Option<Axis>) -> Option<Self> {
        if let Some(d) = travel(track, valid, &vertical.unit()).filter(|d| d.norm() >= IN_PLACE_TRAVEL_M) {
            return Self::new(d, vertical);
        }
        Self::new(walking?.unit(), vertical)
    }

    /// The way the feet point: the mean horizontal heel-to-toe vector (`distal − proximal`) of
    /// both feet over their valid frames. For walking in place (a treadmill), where the pelvis
    /// does not travel and the session names no walking axis.
    pub fn from_feet(feet: [&SegmentFrames; 2], vertical: Axis) -> Option<Self> {
        let mut sum = Vec3::zeros();
        for foot in feet {
            for f in 0..foot.time.len {
                let d = foot.distal[f] - foot.proximal[f];
                if point_ok(foot, f) && d.iter().all(|x| x.is_finite()) {
                    sum += d;
                }
            }
        }
        Self::new(sum, vertical)
    }
}

/// Horizontal pelvis travel (m) under which a trial is walking in place (treadmill): events then
/// come from the feet relative to the pelvis only, and the direction from the feet.
pub const IN_PLACE_TRAVEL_M: f64 = 0.5;

/// Horizontal displacement of `track` from its first to its last valid sample.
pub fn travel(track: &[Vec3], valid: &[bool], up: &Vec3) -> Option<Vec3> {
    let ok = |i: &usize| valid.get(*i).copied().unwrap_or(false) && track[*i].iter().all(|x| x.is_finite());
    let a = (0..track.len()).find(ok)?;
    let b = (0..track.len()).rev().find(ok)?;
    let d = track[b] - track[a];
    Some(d - up * d.dot(up))
}

/// Whether the pelvis travels less than [`IN_PLACE_TRAVEL_M`] over the trial (or not at all).
pub fn walks_in_place(pelvis: &[Vec3], valid: &[bool], up: &Vec3) -> bool {
    travel(pelvis, valid, up).is_none_or(|d| d.norm() < IN_PLACE_TRAVEL_M)
}

/// Half-width (s) of the window over which [`local_forward`] takes the pelvis's travel: about
/// half a stride, so each stride of a curved walk gets its own progression direction.
pub const LOCAL_DIRECTION_HALF_S: f64 = 0.5;

/// The progression direction at every frame: the pelvis's horizontal displacement over
/// ±[`LOCAL_DIRECTION_HALF_S`] around the frame (clipped to the valid samples), where it is at
/// least 0.1 m; `fallback` (the trial's direction) elsewhere, and everywhere when walking in
/// place. A turn thus changes the direction stride by stride.
pub fn local_forward(pelvis: &[Vec3], valid: &[bool], time: &TimeBase, fallback: &Directions) -> Vec<Vec3> {
    let n = pelvis.len();
    let up = fallback.up;
    let ok = |i: usize| valid.get(i).copied().unwrap_or(false) && pelvis[i].iter().all(|x| x.is_finite());
    let half = ((LOCAL_DIRECTION_HALF_S * time.rate.0).round() as usize).max(1);
    (0..n)
        .map(|f| {
            let lo = (f.saturating_sub(half)..=f).find(|&i| ok(i));
            let hi = (f..=(f + half).min(n.saturating_sub(1))).rev().find(|&i| ok(i));
            let (Some(a), Some(b)) = (lo, hi) else { return fallback.forward };
            let d = pelvis[b] - pelvis[a];
            let h = d - up * d.dot(&up);
            if h.norm() >= 0.1 { h / h.norm() } else { fallback.forward }
        })
        .collect()
}

/// Largest angle (degrees) between the progression over a stride ([`local_forward`]) and the
/// trial's direction for which a walk counts as straight. On the straight walks of shared/data the
/// pelvis's heading over ±0.5 s strays at most 9.7° from the trial's (biomechZoo HC030A05; the
/// other 10 overground walks and Rajagopal 1.0–5.3°), on the four biomechZoo Turn trials (90°
/// turns) 44.0–59.0° (`tests/internal/grf_turns.rs` prints them); the threshold lies between the
/// two groups, not fitted to either.
pub const CURVED_WALK_DEG: f64 = 20.0;

/// The progression direction per frame for the walking frame of a curved walk (the
/// anteroposterior and mediolateral axes of the ground reaction and its split, and of their
/// validation): [`local_forward`] when it strays more than [`CURVED_WALK_DEG`] from the trial's
/// direction at some frame; `None` for a straight walk or walking in place, whose one direction
/// (the trial's travel) is kept, free of the pelvis's sway from stride to stride.
pub fn stride_directions(pelvis: &[Vec3], valid: &[bool], time: &TimeBase, trial: &Directions) -> Option<Vec<Vec3>> {
    if walks_in_place(pelvis, valid, &trial.up) {
        return None;
    }
    let forward = local_forward(pelvis, valid, time, trial);
    (largest_turn_deg(&forward, trial) > CURVED_WALK_DEG).then_some(forward)
}

/// [`stride_directions`] of the pelvis centre track of `segments` ([`pelvis_track`]) on `time`;
/// empty for a straight walk, walking in place, or without a pelvis over `time`'s frames.
pub fn stride_directions_of(segments: &[SegmentFrames], time: &TimeBase, trial: &Directions) -> Vec<Vec3> {
    pelvis_track(segments)
        .filter(|(p, _)| p.len() == time.len)
        .and_then(|(p, valid)| stride_directions(&p, &valid, time, trial))
        .unwrap_or_default()
}

/// For a curved walk (`forward` from [`stride_directions_of`] not empty), a note of how far the
/// progression turns from the first frame to the last (degrees, counter-clockwise about the
/// vertical positive) and that the axes follow each stride.
pub fn curved_walk_note(forward: &[Vec3], trial: &Directions) -> Option<String> {
    let (first, last) = (trial.turned_to(forward.first()?), trial.turned_to(forward.last()?));
    let turn = first.forward.cross(&last.forward).dot(&trial.up).atan2(first.forward.dot(&last.forward));
    Some(format!(
        "curved walk: the progression turns {:+.0}° (counter-clockwise +) from {} to {}; the ground reaction's \
         anteroposterior and mediolateral axes follow each stride",
        turn.to_degrees(),
        first.forward_axis_name(),
        last.forward_axis_name()
    ))
}

/// The largest angle (degrees) between `forward` and the trial's direction; 0 when empty.
pub fn largest_turn_deg(forward: &[Vec3], trial: &Directions) -> f64 {
    forward.iter().map(|v| v.dot(&trial.forward).clamp(-1.0, 1.0).acos().to_degrees()).fold(0.0, f64::max)
}

/// Which contact event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    TouchDown,
    ToeOff,
}

/// One contact event of one foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaitEvent {
    pub side: Side,
    pub kind: EventKind,
    /// Seconds from the session start (sub-frame).
    pub time: f64,
}

/// How kinematic events are detected (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventMethod {
    Zeni,
    /// Foot-centre horizontal speed threshold (m/s).
    Velocity {
        speed_m_s: f64,
    },
    /// Touch-down from `Velocity`, toe-off from `Zeni` (each the better of the two on our
    /// recordings: Zeni's touch-down comes ~40 ms early, the speed threshold's toe-off too).
    Hybrid {
        speed_m_s: f64,
    },
}

/// Kinematic events of a trial, and the per-frame contact they imply.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitEvents {
    pub time: TimeBase,
    pub directions: Directions,
    /// Sorted by time.
    pub events: Vec<GaitEvent>,
    /// Per side (left, right), per frame: `Some(true)` in contact, `Some(false)` in swing,
    /// `None` before the first or after the last event of that foot.
    pub contact: [Vec<Option<bool>>; 2],
}

/// The pelvis centre track (mid-point of the pelvis segment's proximal and distal points) and
/// its validity, when the pelvis (`LowerTrunk`) is tracked: what the walking direction is
/// detected from.
pub fn pelvis_track(segments: &[SegmentFrames]) -> Option<(Vec<Vec3>, Vec<bool>)> {
    let id = crate::body::segments::SegmentId::LowerTrunk;
    let p = segments.iter().find(|s| crate::body::segments::SegmentId::from_short_name(&s.name) == Some(id))?;
    Some(((0..p.time.len).map(|f| (p.proximal[f] + p.distal[f]) / 2.0).collect(), p.valid.clone()))
}

/// Index of a side in `[left, right]` arrays.
pub fn side_index(side: Side) -> usize {
    if side == Side::Left { 0 } else { 1 }
}

fn point_ok(s: &SegmentFrames, f: usize) -> bool {
    s.valid.get(f).copied().unwrap_or(false)
}

/// Sub-frame offset of a parabola's vertex through (−1, a), (0, b), (1, c), within ±0.5.
fn parabolic_offset(a: f64, b: f64, c: f64) -> f64 {
    let d = a - 2.0 * b + c;
    if d.abs() < 1e-12 || !d.is_finite() {
        return 0.0;
    }
    (0.5 * (a - c) / d).clamp(-0.5, 0.5)
}

/// Frames where `x` has a strict extremum (maximum if `max`) over ±`half` frames and all of
/// them are finite, with the parabolic sub-frame time.
fn extrema(x: &[f64], half: usize, max: bool, time: &TimeBase) -> Vec<f64> {
    let mut out = Vec::new();
    let sgn = if max { 1.0 } else { -1.0 };
    for f in 1..x.len().saturating_sub(1) {
        let lo = f.saturating_sub(half);
        let hi = (f + half).min(x.len() - 1);
        // An extremum at the window's edge of the trial is not an event (the trial cut it).
        if f < half || f + half >= x.len() {
            continue;
        }
        let window = &x[lo..=hi];
        if window.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let v = sgn * x[f];
        if window.iter().enumerate().all(|(i, w)| lo + i == f || sgn * w < v) {
            let off = parabolic_offset(x[f - 1], x[f], x[f + 1]);
            out.push(time.time(f).0 + off / time.rate.0);
        }
    }
    out
}

/// Kinematic events for both feet (module doc). `feet` = [left, right]; `pelvis` the pelvis
/// centre track used by Zeni's method and for the progression direction, taken per frame over
/// about one stride ([`local_forward`]) so that curved walks are followed. When the pelvis
/// travels less than [`IN_PLACE_TRAVEL_M`] (treadmill), the foot speed of `velocity` and
/// `hybrid` is taken relative to the belt ([`belt_velocity`]): on a moving belt the lab-frame
/// speed of a foot in stance is the belt's, not zero.
pub fn detect_events(
    feet: [&SegmentFrames; 2],
    pelvis: &[Vec3],
    pelvis_valid: &[bool],
    directions: Directions,
    method: EventMethod,
) -> GaitEvents {
    detect_events_with(feet, pelvis, pelvis_valid, directions, method, Progression::PerStride)
}

/// How the progression direction of Zeni's method is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progression {
    /// One direction for the whole trial (`directions.forward`), and no walking-in-place
    /// branch: how events were detected before curved and treadmill walks were handled (kept for
    /// the tests that compare the two).
    #[cfg(test)]
    Trial,
    /// Per frame over about a stride ([`local_forward`]), with the walking-in-place branch.
    PerStride,
}

/// [`detect_events`] with the choice of [`Progression`].
pub fn detect_events_with(
    feet: [&SegmentFrames; 2],
    pelvis: &[Vec3],
    pelvis_valid: &[bool],
    directions: Directions,
    method: EventMethod,
    progression: Progression,
) -> GaitEvents {
    let time = feet[0].time;
    let n = time.len;
    let per_stride = progression == Progression::PerStride;
    let in_place = per_stride && walks_in_place(pelvis, pelvis_valid, &directions.up);
    let belt = if in_place { belt_velocity(feet, &directions.up) } else { Vec3::zeros() };
    let forward =
        if per_stride { local_forward(pelvis, pelvis_valid, &time, &directions) } else { vec![directions.forward; n] };
    let mut events = Vec::new();
    for (k, foot) in feet.iter().enumerate() {
        let side = if k == 0 { Side::Left } else { Side::Right };
        let (zeni, speed) = match method {
            EventMethod::Zeni => (true, None),
            EventMethod::Velocity { speed_m_s } => (false, Some(speed_m_s)),
            EventMethod::Hybrid { speed_m_s } => (true, Some(speed_m_s)),
        };
        let want_zeni_td = zeni && speed.is_none();
        let want_speed_to = !zeni;
        if zeni {
            let rel = |p: &[Vec3]| -> Vec<f64> {
                (0..n)
                    .map(|f| {
                        if point_ok(foot, f) && pelvis_valid.get(f).copied().unwrap_or(false) {
                            (p[f] - pelvis[f]).dot(&forward[f])
                        } else {
                            f64::NAN
                        }
                    })
                    .collect()
            };
            let half = ((0.15 * time.rate.0).round() as usize).max(1);
            if want_zeni_td {
                for t in extrema(&rel(&foot.proximal), half, true, &time) {
                    events.push(GaitEvent { side, kind: EventKind::TouchDown, time: t });
                }
            }
            for t in extrema(&rel(&foot.distal), half, false, &time) {
                events.push(GaitEvent { side, kind: EventKind::ToeOff, time: t });
            }
        }
        if let Some(speed_m_s) = speed {
            let centre: Vec<Vec3> = (0..n).map(|f| (foot.proximal[f] + foot.distal[f]) / 2.0).collect();
            let speed: Vec<f64> = (0..n)
                .map(|f| {
                    let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
                    if b == a || !point_ok(foot, a) || !point_ok(foot, b) {
                        return f64::NAN;
                    }
                    let v = (centre[b] - centre[a]) * (time.rate.0 / (b - a) as f64) - belt;
                    (v - directions.up * v.dot(&directions.up)).norm()
                })
                .collect();
            for f in 1..n {
                let (a, b) = (speed[f - 1], speed[f]);
                if !a.is_finite() || !b.is_finite() {
                    continue;
                }
                let at = || time.time(f - 1).0 + (speed_m_s - a) / (b - a) / time.rate.0;
                if a >= speed_m_s && b < speed_m_s {
                    events.push(GaitEvent { side, kind: EventKind::TouchDown, time: at() });
                } else if want_speed_to && a < speed_m_s && b >= speed_m_s {
                    events.push(GaitEvent { side, kind: EventKind::ToeOff, time: at() });
                }
            }
        }
    }
    events.sort_by(|a, b| a.time.total_cmp(&b.time));
    let contact = [Side::Left, Side::Right].map(|side| contact_from_events(&events, side, &time));
    GaitEvents { time, directions, events, contact }
}

/// Horizontal foot-centre velocity (central differences) of both feet at every valid frame.
fn foot_velocities(feet: [&SegmentFrames; 2], up: &Vec3) -> Vec<Vec3> {
    let mut out = Vec::new();
    for foot in feet {
        let n = foot.time.len;
        for f in 1..n.saturating_sub(1) {
            if !point_ok(foot, f - 1) || !point_ok(foot, f + 1) {
                continue;
            }
            let c = |i: usize| (foot.proximal[i] + foot.distal[i]) / 2.0;
            let v = (c(f + 1) - c(f - 1)) * (foot.time.rate.0 / 2.0);
            let h = v - up * v.dot(up);
            if h.iter().all(|x| x.is_finite()) {
                out.push(h);
            }
        }
    }
    out
}

/// Radius (m/s) of the stance cluster [`belt_velocity`] looks for: the feet's velocity in
/// stance on a belt spreads a few cm/s, swing reaches several m/s.
const BELT_STANCE_RADIUS_M_S: f64 = 0.1;
/// At most this many velocities are tried as the cluster's centre (evenly spaced samples).
const BELT_CANDIDATES: usize = 512;

/// The belt's velocity when walking in place: the velocity the feet dwell at, the mode of their
/// horizontal velocity over the trial. The sample velocity with the most others within
/// [`BELT_STANCE_RADIUS_M_S`] (first on ties) is the cluster; the component-wise median of the
/// velocities within twice that radius of it is the belt's. A plain median is pulled towards
/// the swing: on the Gait2354 treadmill trial it gave −0.82 m/s where the stance feet move at
/// −1.10 m/s, leaving 0.3 m/s of belt-relative speed in stance and touch-downs up to 20 ms
/// early. Zero when no foot is tracked.
pub fn belt_velocity(feet: [&SegmentFrames; 2], up: &Vec3) -> Vec3 {
    let all = foot_velocities(feet, up);
    if all.is_empty() {
        return Vec3::zeros();
    }
    let step = all.len().div_ceil(BELT_CANDIDATES);
    fn near(all: &[Vec3], c: Vec3, r: f64) -> impl Iterator<Item = &Vec3> {
        all.iter().filter(move |v| (*v - c).norm() <= r)
    }
    let mut best = (0, all[0]);
    for c in all.iter().step_by(step) {
        let count = near(&all, *c, BELT_STANCE_RADIUS_M_S).count();
        if count > best.0 {
            best = (count, *c);
        }
    }
    let cluster: Vec<&Vec3> = near(&all, best.1, 2.0 * BELT_STANCE_RADIUS_M_S).collect();
    let median = |k: usize| {
        let mut c: Vec<f64> = cluster.iter().map(|x| x[k]).collect();
        c.sort_by(f64::total_cmp);
        match c.len() {
            0 => 0.0,
            n if n % 2 == 1 => c[n / 2],
            n => (c[n / 2 - 1] + c[n / 2]) / 2.0,
        }
    };
    let m = Vec3::new(median(0), median(1), median(2));
    m - up * m.dot(up)
}

/// Per-frame contact of one foot implied by its events: in contact from a touch-down to the next
/// toe-off, in swing from a toe-off to the next touch-down; unknown before the first event and
/// after the last.
pub fn contact_from_events(events: &[GaitEvent], side: Side, time: &TimeBase) -> Vec<Option<bool>> {
    let own: Vec<&GaitEvent> = events.iter().filter(|e| e.side == side).collect();
    (0..time.len)
        .map(|f| {
            let t = time.time(f).0;
            let before = own.iter().rev().find(|e| e.time <= t)?;
            own.iter().find(|e| e.time > t)?;
            Some(before.kind == EventKind::TouchDown)
        })
        .collect()
}

/// One contact on a plate: vertical force above the threshold from `on` to `off` (s).
#[cfg(test)]
#[derive(Debug, Clone, PartialEq)]
pub struct PlateContact {
    pub plate: String,
    pub on: f64,
    pub off: f64,
    /// The plate's outline, when known.
    pub corners: Option<[Vec3; 4]>,
}

/// Runs of the plate's vertical force (along `vertical`) above `threshold_n`, with the crossing
/// times linearly interpolated. Runs touching the recording's start or end are left out (their
/// event is not seen).
#[cfg(test)]
pub fn plate_contacts(plate: &crate::session::ForcePlate, vertical: Axis, threshold_n: f64) -> Vec<PlateContact> {
    let up = vertical.unit();
    let fz: Vec<f64> =
        plate.force.iter().zip(&plate.valid).map(|(f, ok)| if *ok { f.dot(&up) } else { f64::NAN }).collect();
    let rate = plate.time.rate.0;
    let t = |k: usize, a: f64, b: f64| plate.time.start.0 + (k as f64 - 1.0 + (threshold_n - a) / (b - a)) / rate;
    let mut out = Vec::new();
    let mut on: Option<f64> = None;
    for k in 1..fz.len() {
        let (a, b) = (fz[k - 1], fz[k]);
        if !a.is_finite() || !b.is_finite() {
            on = None;
            continue;
        }
        if a < threshold_n && b >= threshold_n {
            on = Some(t(k, a, b));
        } else if a >= threshold_n
            && b < threshold_n
            && let Some(start) = on.take()
        {
            out.push(PlateContact { plate: plate.name.clone(), on: start, off: t(k, a, b), corners: plate.corners });
        }
    }
    out
}

/// A kinematic event against the plate's.
#[cfg(test)]
#[derive(Debug, Clone, PartialEq)]
pub struct EventDifference {
    pub side: Side,
    pub kind: EventKind,
    pub plate: String,
    /// Plate event time (s).
    pub plate_time: f64,
    /// Kinematic − plate (ms).
    pub difference_ms: f64,
    /// Whether the foot stood wholly on the plate over the contact
    /// ([`crate::gait::plate_events::foot_over_plate`]; true when `feet` were not given or the
    /// outline is unknown): where not, the plate's onset and end are not the foot's events.
    pub foot_on_plate: bool,
}

/// For each plate contact, the foot whose kinematic contact overlaps it most, and that foot's
/// nearest touch-down and toe-off (within `max_s`): kinematic − plate, in ms. With `feet`
/// ([left, right]), each difference says whether that foot stood wholly on the plate.
#[cfg(test)]
pub fn compare_events(
    events: &GaitEvents,
    contacts: &[PlateContact],
    max_s: f64,
    feet: Option<[&SegmentFrames; 2]>,
) -> Vec<EventDifference> {
    let mut out = Vec::new();
    for c in contacts {
        let overlap = |k: usize| -> usize {
            (0..events.time.len)
                .filter(|&f| {
                    let t = events.time.time(f).0;
                    t >= c.on && t <= c.off && events.contact[k].get(f).copied().flatten() == Some(true)
                })
                .count()
        };
        let (l, r) = (overlap(0), overlap(1));
        if l == 0 && r == 0 {
            continue;
        }
        let side = if l >= r { Side::Left } else { Side::Right };
        let foot_on_plate = feet.is_none_or(|f| {
            let up = events.directions.up;
            crate::gait::plate_events::foot_over_plate(c.corners.as_ref(), f[side_index(side)], c.on, c.off, up)
        });
        for (kind, at) in [(EventKind::TouchDown, c.on), (EventKind::ToeOff, c.off)] {
            let nearest = events
                .events
                .iter()
                .filter(|e| e.side == side && e.kind == kind)
                .min_by(|a, b| (a.time - at).abs().total_cmp(&(b.time - at).abs()));
            if let Some(e) = nearest.filter(|e| (e.time - at).abs() <= max_s) {
                out.push(EventDifference {
                    side,
                    kind,
                    plate: c.plate.clone(),
                    plate_time: at,
                    difference_ms: (e.time - at) * 1000.0,
                    foot_on_plate,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::ForcePlate;
    use crate::units::{Hz, Seconds};
    use nalgebra::Matrix3;

    /// Foot speed (m/s) at `t`: still, up to 2 m/s at slope 4, held, back to still.
    fn speed(t: f64) -> f64 {
        (4.0 * (t - 0.3)).clamp(0.0, 2.0).min((4.0 * (1.7 - t)).clamp(0.0, 2.0))
    }

    /// A foot moving along `dir` with [`speed`], 200 frames at 100 Hz.
    fn foot(dir: Vec3) -> SegmentFrames {
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), 200);
        // Position: the integral of the speed, finely summed.
        let x: Vec<f64> = (0..200)
            .map(|f| {
                let t = f as f64 / 100.0;
                let steps = 2000;
                (0..steps).map(|k| speed((k as f64 + 0.5) * t / steps as f64) * t / steps as f64).sum()
            })
            .collect();
        let p: Vec<Vec3> = x.iter().map(|x| dir * *x + Vec3::new(0.0, 0.0, 0.08)).collect();
        SegmentFrames {
            name: "foot_l".into(),
            proximal_name: "a".into(),
            distal_name: "t".into(),
            time,
            origin: p.clone(),
            rotation: vec![Matrix3::identity(); 200],
            proximal: p.clone(),
            distal: p,
            valid: vec![true; 200],
        }
    }

    #[test]
    fn velocity_events_at_the_threshold_crossings_in_any_direction() {
        for dir in [Vec3::x(), -Vec3::x(), Vec3::y(), -Vec3::y()] {
            let d = Directions::new(dir, Axis::PosZ).unwrap();
            let f = foot(dir);
            // The pelvis travels with the foot (overground; a still pelvis would be a treadmill).
            let pelvis = f.proximal.clone();
            let e = detect_events([&f, &f], &pelvis, &[true; 200], d, EventMethod::Velocity { speed_m_s: 0.8 });
            let left: Vec<&GaitEvent> = e.events.iter().filter(|e| e.side == Side::Left).collect();
            assert_eq!(left.len(), 2, "{dir:?}: {left:?}");
            // Toe-off where the speed reaches 0.8 m/s rising (0.5 s), touch-down falling (1.5 s).
            assert_eq!(left[0].kind, EventKind::ToeOff);
            assert!((left[0].time - 0.5).abs() < 1e-3, "{}", left[0].time);
            assert_eq!(left[1].kind, EventKind::TouchDown);
            assert!((left[1].time - 1.5).abs() < 1e-3, "{}", left[1].time);
            assert_eq!(e.contact[0][10], None);
            assert_eq!(e.contact[0][100], Some(false));
        }
    }

    #[test]
    fn belt_velocity_is_the_stance_velocity_not_the_median() {
        // 45 % of frames in stance at −1.1 m/s, 55 % in swing from −1.1 up to +3 m/s and back:
        // the plain median is a swing velocity (about −0.5 m/s).
        let n = 201;
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), n);
        let v = |f: usize| -> f64 {
            let s = (f % 100) as f64 / 100.0;
            if s < 0.45 { -1.1 } else { -1.1 + 4.1 * (std::f64::consts::PI * (s - 0.45) / 0.55).sin() }
        };
        let mut x = vec![0.0];
        for f in 1..n {
            x.push(x[f - 1] + v(f) / 100.0);
        }
        let p: Vec<Vec3> = x.iter().map(|x| Vec3::new(*x, 0.0, 0.08)).collect();
        let foot = SegmentFrames {
            name: "foot_l".into(),
            proximal_name: "a".into(),
            distal_name: "t".into(),
            time,
            origin: p.clone(),
            rotation: vec![Matrix3::identity(); n],
            proximal: p.clone(),
            distal: p,
            valid: vec![true; n],
        };
        let b = belt_velocity([&foot, &foot], &Vec3::z());
        assert!((b - Vec3::new(-1.1, 0.0, 0.0)).norm() < 0.02, "{b:?}");
    }

    #[test]
    fn directions_follow_the_travel() {
        let track: Vec<Vec3> = (0..10).map(|i| Vec3::new(0.01, -0.2 * i as f64, 1.0)).collect();
        let d = Directions::detect(&track, &[true; 10], Axis::PosZ, None).unwrap();
        assert!((d.forward + Vec3::y()).norm() < 1e-12);
        assert!((d.lateral - Vec3::x()).norm() < 1e-12, "left of −Y walking is +X");
        assert_eq!(d.forward_axis_name(), "−Y");
        // OpenSim: Y up, walking +X: left is −Z.
        let d = Directions::new(Vec3::x(), Axis::PosY).unwrap();
        assert!((d.lateral + Vec3::z()).norm() < 1e-12);
        // Standing still: the session's axis.
        let still = vec![Vec3::zeros(); 10];
        assert!(Directions::detect(&still, &[true; 10], Axis::PosZ, None).is_none());
        assert_eq!(Directions::detect(&still, &[true; 10], Axis::PosZ, Some(Axis::NegX)).unwrap().forward, -Vec3::x());
    }

    #[test]
    fn plate_contact_times_are_interpolated() {
        let n = 1000;
        // 0 N, then a trapezoid rising 0→400 N over 0.2–0.3 s and falling over 0.7–0.8 s.
        let fz = |t: f64| 400.0 * ((t - 0.2) / 0.1).clamp(0.0, 1.0).min(((0.8 - t) / 0.1).clamp(0.0, 1.0));
        let plate = ForcePlate {
            name: "1".into(),
            plate_type: 2,
            corners: None,
            time: TimeBase::new(Hz(1000.0), Seconds(0.0), n),
            force: (0..n).map(|k| Vec3::new(0.0, 0.0, fz(k as f64 / 1000.0))).collect(),
            moment: vec![Vec3::zeros(); n],
            cop: vec![Vec3::zeros(); n],
            free_moment: vec![Vec3::zeros(); n],
            valid: vec![true; n],
            cop_valid: vec![true; n],
        };
        let c = plate_contacts(&plate, Axis::PosZ, 20.0);
        assert_eq!(c.len(), 1);
        assert!((c[0].on - 0.205).abs() < 1e-9 && (c[0].off - 0.795).abs() < 1e-9, "{c:?}");
    }
}
