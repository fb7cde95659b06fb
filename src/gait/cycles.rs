//! Gait cycles: every stride of each foot (touch-down to its next touch-down), its
//! spatio-temporal parameters, and curves resampled to 0–100 % of the cycle.
//!
//! Events come from the file when it has a full set (C3D `EVENT`s `Foot Strike` / `Foot Off`
//! per side, or Qualisys-style `LHS`/`RHS`/`LTO`/`RTO`), else from the kinematics
//! ([`crate::gait::events`]). Definitions, for the stride of side X from touch-down `t0` to `t1`:
//! - stride time `t1 − t0`; cadence `120 / stride time` (steps/min, two steps per stride);
//! - stance `% = (toe-off of X − t0) / stride time`;
//! - double support `%`: from `t0` to the other foot's toe-off, plus from the other foot's
//!   touch-down to X's toe-off, over the stride time;
//! - step: from the other foot's touch-down inside the stride to `t1` (its time, and its length
//!   along the progression direction at that moment, between the two feet's ankle positions at
//!   their touch-downs);
//! - stride length: horizontal distance between X's ankle at `t0` and at `t1`; speed = stride
//!   length / stride time.
//!
//! Positions are taken on the ground: overground that is the lab; on a treadmill (walking in
//! place, [`crate::gait::events::walks_in_place`]) the belt, whose velocity is the ankle's mean
//! horizontal velocity over the middle of the stances (20–70 % of each), so lengths and speed are
//! those walked on the belt. A value whose events are missing is NaN, never zero.

use crate::body::marker_model::SegmentFrames;
use crate::dynamics::Side;
use crate::gait::events::{EventKind, GaitEvent, side_index};
pub use crate::gait::plate_events::EventOrigin;
use crate::session::{Event, TimeBase, Vec3};

/// Points per resampled cycle (0, 1, …, 100 %).
pub const CYCLE_POINTS: usize = 101;

/// Where the events of the cycles came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventSource {
    /// The file's own events (`EVENT` group).
    File,
    /// Ours, from the kinematics (stage `gait_events`).
    Kinematic,
}

impl EventSource {
    pub fn name(self) -> &'static str {
        match self {
            EventSource::File => "file",
            EventSource::Kinematic => "kinematic",
        }
    }

    /// The origin of an event of this source.
    pub fn origin(self) -> EventOrigin {
        match self {
            EventSource::File => EventOrigin::File,
            EventSource::Kinematic => EventOrigin::Kinematic,
        }
    }
}

/// Spatio-temporal parameters of one stride (module doc for the definitions). NaN where an event
/// or a position they need is missing.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SpatioTemporal {
    /// m/s.
    pub speed_m_s: f64,
    /// Steps per minute.
    pub cadence_steps_min: f64,
    /// m.
    pub stride_length_m: f64,
    /// m.
    pub step_length_m: f64,
    /// s.
    pub stride_time_s: f64,
    /// s.
    pub step_time_s: f64,
    /// % of the stride.
    pub stance_pct: f64,
    /// % of the stride.
    pub double_support_pct: f64,
}

impl SpatioTemporal {
    /// Names and units, in the order of [`SpatioTemporal::values`].
    pub const FIELDS: [(&'static str, &'static str); 8] = [
        ("speed", "m/s"),
        ("cadence", "steps/min"),
        ("stride_length", "m"),
        ("step_length", "m"),
        ("stride_time", "s"),
        ("step_time", "s"),
        ("stance", "%"),
        ("double_support", "%"),
    ];

    pub fn values(&self) -> [f64; 8] {
        [
            self.speed_m_s,
            self.cadence_steps_min,
            self.stride_length_m,
            self.step_length_m,
            self.stride_time_s,
            self.step_time_s,
            self.stance_pct,
            self.double_support_pct,
        ]
    }
}

/// One curve over a cycle: `values[k]` at `k` % of the stride (NaN where the signal is invalid).
#[derive(Debug, Clone, PartialEq)]
pub struct CycleCurve {
    /// e.g. `knee_r.flexion` (joint angle) or `knee_r.moment.flexion`.
    pub name: String,
    pub unit: String,
    pub values: Vec<f64>,
}

/// One stride of one foot.
#[derive(Debug, Clone, PartialEq)]
pub struct Stride {
    pub side: Side,
    /// Touch-down opening the stride (s from the session start).
    pub start_s: f64,
    /// Next touch-down of the same foot (s).
    pub end_s: f64,
    /// Toe-off of the same foot inside the stride (s); NaN if not found.
    pub toe_off_s: f64,
    /// Where the opening touch-down, the toe-off and the closing touch-down came from.
    pub origins: [EventOrigin; 3],
    pub params: SpatioTemporal,
    pub curves: Vec<CycleCurve>,
}

/// Mean and sample standard deviation over strides (NaN values left out); `n` the strides used.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MeanSd {
    pub mean: f64,
    pub sd: f64,
    pub n: usize,
}

impl MeanSd {
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Self { mean: f64::NAN, sd: f64::NAN, n };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        let sd =
            if n > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { f64::NAN };
        Self { mean, sd, n }
    }
}

/// The cycles of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitCycles {
    /// The events' source; where some came from the plates instead, each stride's
    /// [`Stride::origins`] says so.
    pub source: EventSource,
    /// Whether lengths are on a moving belt (module doc).
    pub in_place: bool,
    /// Belt velocity (m/s, lab frame) subtracted from the positions; zero overground.
    pub ground_velocity: Vec3,
    /// Sorted by their opening touch-down (left first at equal times).
    pub strides: Vec<Stride>,
    /// What was left out and why.
    pub warnings: Vec<String>,
}

impl GaitCycles {
    /// Mean ± SD of each parameter of [`SpatioTemporal::FIELDS`] over the strides of `side`.
    pub fn summary(&self, side: Side) -> [MeanSd; 8] {
        let own: Vec<[f64; 8]> = self.strides.iter().filter(|s| s.side == side).map(|s| s.params.values()).collect();
        std::array::from_fn(|k| MeanSd::of(own.iter().map(|v| v[k])))
    }
}

/// Key of a per-trial figure: `cycles.<side>.<parameter>_<unit>.<stat>` (e.g.
/// `cycles.left.speed_m_s.mean`), units spelled as in [`SpatioTemporal`]'s fields.
pub fn figure_key(side: Side, field: usize, stat: &str) -> String {
    const KEYS: [&str; 8] = [
        "speed_m_s",
        "cadence_steps_min",
        "stride_length_m",
        "step_length_m",
        "stride_time_s",
        "step_time_s",
        "stance_pct",
        "double_support_pct",
    ];
    let side = if side == Side::Left { "left" } else { "right" };
    format!("cycles.{side}.{}.{stat}", KEYS.get(field).unwrap_or(&"?"))
}

/// The trial's figures for a batch summary: per side, the number of strides
/// (`cycles.<side>.strides`) and the mean and SD over strides of every parameter
/// ([`figure_key`]). Only finite values (a JSON summary has no NaN).
pub fn cycle_figures(c: &GaitCycles) -> std::collections::BTreeMap<String, f64> {
    let mut out = std::collections::BTreeMap::new();
    for side in [Side::Left, Side::Right] {
        let name = if side == Side::Left { "left" } else { "right" };
        out.insert(format!("cycles.{name}.strides"), c.strides.iter().filter(|s| s.side == side).count() as f64);
        for (k, m) in c.summary(side).iter().enumerate() {
            for (stat, v) in [("mean", m.mean), ("sd", m.sd)] {
                if v.is_finite() {
                    out.insert(figure_key(side, k, stat), v);
                }
            }
        }
    }
    out
}

/// One trial's mean curve over the strides of one side, as a batch summary keeps it: `mean[k]`
/// at `k` % of the cycle, `None` where no stride has a value (JSON has no NaN). Values in the
/// stored channels' convention and unit (`biomcap`, rad and N·m: [`crate::conventions`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeanCurve {
    /// `left` or `right`.
    pub side: String,
    /// The curve's name ([`CycleCurve::name`], e.g. `knee_r.flexion`, `knee_r.moment.flexion`).
    pub name: String,
    pub unit: String,
    /// Strides of the side the mean is over.
    pub strides: usize,
    pub mean: Vec<Option<f64>>,
}

/// Per side and curve, the mean over that side's strides at each % of the cycle (the trial's
/// contribution to the batch's curves over trials, [`crate::batch::curves_over_trials`]).
/// Curves with no finite value are left out.
pub fn mean_curves(c: &GaitCycles) -> Vec<MeanCurve> {
    let mut out = Vec::new();
    for side in [Side::Left, Side::Right] {
        let own: Vec<&Stride> = c.strides.iter().filter(|s| s.side == side).collect();
        let Some(first) = own.first() else { continue };
        for (k, curve) in first.curves.iter().enumerate() {
            let same: Vec<&CycleCurve> =
                own.iter().filter_map(|s| s.curves.get(k)).filter(|x| x.name == curve.name).collect();
            let mean: Vec<Option<f64>> = (0..CYCLE_POINTS)
                .map(|p| {
                    let m = MeanSd::of(same.iter().map(|x| x.values.get(p).copied().unwrap_or(f64::NAN)));
                    m.mean.is_finite().then_some(m.mean)
                })
                .collect();
            if mean.iter().any(Option::is_some) {
                out.push(MeanCurve {
                    side: if side == Side::Left { "left" } else { "right" }.to_string(),
                    name: curve.name.clone(),
                    unit: curve.unit.clone(),
                    strides: own.len(),
                    mean,
                });
            }
        }
    }
    out
}

/// The file's gait events, if it has at least one touch-down and one toe-off for each foot.
/// Context `Left`/`Right` with labels `Foot Strike`/`Foot Off` (Vicon), or labels
/// `LHS`/`RHS`/`LTO`/`RTO` (Qualisys).
pub fn file_events(events: &[Event]) -> Option<Vec<GaitEvent>> {
    let mut out = Vec::new();
    for e in events {
        let label = e.label.trim().to_ascii_lowercase();
        let label = label.trim_start_matches(':');
        let context = e.context.trim().to_ascii_lowercase();
        let from_context = match context.as_str() {
            "left" => Some(Side::Left),
            "right" => Some(Side::Right),
            _ => None,
        };
        let (side, kind) = if let Some(side) = from_context {
            let kind = if label.starts_with("foot strike") {
                EventKind::TouchDown
            } else if label.starts_with("foot off") {
                EventKind::ToeOff
            } else {
                continue;
            };
            (side, kind)
        } else {
            match label {
                "lhs" => (Side::Left, EventKind::TouchDown),
                "rhs" => (Side::Right, EventKind::TouchDown),
                "lto" => (Side::Left, EventKind::ToeOff),
                "rto" => (Side::Right, EventKind::ToeOff),
                _ => continue,
            }
        };
        if e.time.0.is_finite() {
            out.push(GaitEvent { side, kind, time: e.time.0 });
        }
    }
    let has = |side, kind| out.iter().any(|e: &GaitEvent| e.side == side && e.kind == kind);
    let complete = [Side::Left, Side::Right].iter().all(|&s| has(s, EventKind::TouchDown) && has(s, EventKind::ToeOff));
    out.sort_by(|a, b| a.time.total_cmp(&b.time));
    complete.then_some(out)
}

/// Linear interpolation of a per-frame signal at `t` (s); NaN outside or next to a NaN.
pub fn sample_at(x: &[f64], time: &TimeBase, t: f64) -> f64 {
    let u = (t - time.start.0) * time.rate.0;
    if !u.is_finite() || u < 0.0 || x.is_empty() {
        return f64::NAN;
    }
    let i = u.floor() as usize;
    if i + 1 >= x.len() {
        return if i + 1 == x.len() && (u - i as f64).abs() < 1e-9 { x[i] } else { f64::NAN };
    }
    let w = u - i as f64;
    if w < 1e-12 { x[i] } else { x[i] * (1.0 - w) + x[i + 1] * w }
}

/// `x` resampled at 0, 1, …, 100 % of `[start, end]` ([`CYCLE_POINTS`] values).
pub fn resample_cycle(x: &[f64], time: &TimeBase, start: f64, end: f64) -> Vec<f64> {
    (0..CYCLE_POINTS).map(|k| sample_at(x, time, start + (end - start) * k as f64 / 100.0)).collect()
}

/// A per-frame signal to cut into cycles: the curves of a side's strides take the signals whose
/// `side` is that side (or `None`: both sides).
#[derive(Debug, Clone, PartialEq)]
pub struct Signal {
    pub name: String,
    pub unit: String,
    pub side: Option<Side>,
    pub values: Vec<f64>,
    pub time: TimeBase,
}

fn position_at(foot: &SegmentFrames, t: f64, ground_velocity: &Vec3) -> Option<Vec3> {
    let f = (t - foot.time.start.0) * foot.time.rate.0;
    if !f.is_finite() || f < 0.0 {
        return None;
    }
    let i = f.floor() as usize;
    let j = (i + 1).min(foot.time.len.checked_sub(1)?);
    if i >= foot.time.len
        || !foot.valid.get(i).copied().unwrap_or(false)
        || !foot.valid.get(j).copied().unwrap_or(false)
    {
        return None;
    }
    let w = f - i as f64;
    let p = foot.proximal[i] * (1.0 - w) + foot.proximal[j] * w;
    p.iter().all(|x| x.is_finite()).then(|| p - ground_velocity * t)
}

/// The belt velocity on a treadmill: mean horizontal ankle velocity over 20–70 % of every
/// stance (touch-down to the next toe-off) of both feet.
fn belt_velocity(events: &[GaitEvent], feet: [&SegmentFrames; 2], up: &Vec3) -> Option<Vec3> {
    let mut sum = Vec3::zeros();
    let mut n = 0usize;
    for (k, foot) in feet.iter().enumerate() {
        let side = if k == 0 { Side::Left } else { Side::Right };
        let own: Vec<&GaitEvent> = events.iter().filter(|e| e.side == side).collect();
        for w in own.windows(2) {
            if w[0].kind != EventKind::TouchDown || w[1].kind != EventKind::ToeOff {
                continue;
            }
            let (a, b) = (w[0].time + 0.2 * (w[1].time - w[0].time), w[0].time + 0.7 * (w[1].time - w[0].time));
            let zero = Vec3::zeros();
            if let (Some(pa), Some(pb)) = (position_at(foot, a, &zero), position_at(foot, b, &zero))
                && b > a
            {
                let v = (pb - pa) / (b - a);
                sum += v - up * v.dot(up);
                n += 1;
            }
        }
    }
    (n > 0).then(|| sum / n as f64)
}

/// Inputs of [`gait_cycles`] besides the events.
pub struct CycleInputs<'a> {
    /// Left and right foot segments (the ankle, `proximal`, locates the foot).
    pub feet: [&'a SegmentFrames; 2],
    /// Progression direction per frame of the feet's time base
    /// ([`crate::gait::events::local_forward`]).
    pub forward: &'a [Vec3],
    pub up: Vec3,
    pub in_place: bool,
    /// Signals to resample per cycle.
    pub signals: &'a [Signal],
}

/// The strides of both feet from `events` (module doc), every event from `source`. A stride
/// without exactly one toe-off of its own foot (a missed or doubled event) is left out with a
/// warning.
#[cfg(test)]
pub fn gait_cycles(events: &[GaitEvent], source: EventSource, inputs: &CycleInputs) -> GaitCycles {
    let sourced: Vec<(GaitEvent, EventOrigin)> = events.iter().map(|e| (*e, source.origin())).collect();
    gait_cycles_sourced(&sourced, source, inputs)
}

/// [`gait_cycles`] with each event's own origin (some from the plates,
/// [`crate::gait::plate_events`]), kept in each stride's [`Stride::origins`].
pub fn gait_cycles_sourced(
    sourced: &[(GaitEvent, EventOrigin)],
    source: EventSource,
    inputs: &CycleInputs,
) -> GaitCycles {
    let mut events: Vec<GaitEvent> = sourced.iter().map(|(e, _)| *e).collect();
    events.sort_by(|a, b| a.time.total_cmp(&b.time));
    let origin = |side: Side, kind: EventKind, t: f64| -> EventOrigin {
        sourced
            .iter()
            .find(|(e, _)| e.side == side && e.kind == kind && e.time == t)
            .map_or(source.origin(), |(_, o)| o.clone())
    };
    let mut warnings = Vec::new();
    let ground_velocity = if inputs.in_place {
        belt_velocity(&events, inputs.feet, &inputs.up).unwrap_or_else(|| {
            warnings.push("walking in place but no stance to measure the belt velocity: lengths are in the lab".into());
            Vec3::zeros()
        })
    } else {
        Vec3::zeros()
    };
    let of = |side: Side, kind: EventKind| -> Vec<f64> {
        events.iter().filter(|e| e.side == side && e.kind == kind).map(|e| e.time).collect()
    };
    let time = inputs.feet[0].time;
    let mut strides = Vec::new();
    for side in [Side::Left, Side::Right] {
        let other = if side == Side::Left { Side::Right } else { Side::Left };
        let td = of(side, EventKind::TouchDown);
        let to = of(side, EventKind::ToeOff);
        let otd = of(other, EventKind::TouchDown);
        let oto = of(other, EventKind::ToeOff);
        let foot = inputs.feet[side_index(side)];
        let ofoot = inputs.feet[side_index(other)];
        for w in td.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let inside =
                |v: &[f64], a: f64, b: f64| -> Vec<f64> { v.iter().copied().filter(|t| *t > a && *t < b).collect() };
            let own_to = inside(&to, t0, t1);
            if own_to.len() != 1 {
                warnings.push(format!(
                    "{side:?} stride {t0:.3}–{t1:.3} s left out: {} toe-offs of that foot inside it",
                    own_to.len()
                ));
                continue;
            }
            let t_to = own_to[0];
            let period = t1 - t0;
            let first = |v: Vec<f64>| v.first().copied().unwrap_or(f64::NAN);
            let last = |v: Vec<f64>| v.last().copied().unwrap_or(f64::NAN);
            // Double support: opening (to the other's toe-off), closing (from the other's touch-down).
            let o_off = first(inside(&oto, t0, t_to));
            let o_on = last(inside(&otd, o_off.max(t0), t_to));
            let double = ((o_off - t0) + (t_to - o_on)) / period * 100.0;
            let o_step = last(inside(&otd, t0, t1));
            let p0 = position_at(foot, t0, &ground_velocity);
            let p1 = position_at(foot, t1, &ground_velocity);
            let po = position_at(ofoot, o_step, &ground_velocity);
            let horizontal = |d: Vec3| d - inputs.up * d.dot(&inputs.up);
            let stride_length = match (p0, p1) {
                (Some(a), Some(b)) => horizontal(b - a).norm(),
                _ => f64::NAN,
            };
            let mid = ((0.5 * (o_step + t1) - time.start.0) * time.rate.0).round();
            let fwd = if mid.is_finite() && mid >= 0.0 { inputs.forward.get(mid as usize).copied() } else { None };
            let step_length = match (po, p1, fwd) {
                (Some(a), Some(b), Some(f)) => (b - a).dot(&f),
                _ => f64::NAN,
            };
            let params = SpatioTemporal {
                speed_m_s: stride_length / period,
                cadence_steps_min: 120.0 / period,
                stride_length_m: stride_length,
                step_length_m: step_length,
                stride_time_s: period,
                step_time_s: t1 - o_step,
                stance_pct: (t_to - t0) / period * 100.0,
                double_support_pct: double,
            };
            let curves = inputs
                .signals
                .iter()
                .filter(|s| s.side.is_none_or(|x| x == side))
                .map(|s| CycleCurve {
                    name: s.name.clone(),
                    unit: s.unit.clone(),
                    values: resample_cycle(&s.values, &s.time, t0, t1),
                })
                .collect();
            let origins = [
                origin(side, EventKind::TouchDown, t0),
                origin(side, EventKind::ToeOff, t_to),
                origin(side, EventKind::TouchDown, t1),
            ];
            strides.push(Stride { side, start_s: t0, end_s: t1, toe_off_s: t_to, origins, params, curves });
        }
    }
    strides.sort_by(|a, b| a.start_s.total_cmp(&b.start_s).then(side_index(a.side).cmp(&side_index(b.side))));
    GaitCycles { source, in_place: inputs.in_place, ground_velocity, strides, warnings }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::{Hz, Seconds};
    use nalgebra::Matrix3;

    const RATE: f64 = 100.0;
    const N: usize = 300;
    /// Stride length (m) and time (s) of the constructed walk.
    const L: f64 = 1.2;
    const T: f64 = 1.0;

    /// An ankle that stands from each touch-down (`td + k T`) to its toe-off (`+ 0.6 T`) at
    /// `offset + k L` along +X, then swings linearly to the next; minus `belt · t` (a treadmill).
    fn foot(td: f64, offset: f64, belt: f64) -> SegmentFrames {
        let time = TimeBase::new(Hz(RATE), Seconds(0.0), N);
        let x = |t: f64| {
            let k = ((t - td) / T).floor();
            let u = t - td - k * T;
            let base = offset + k * L;
            if u <= 0.6 * T { base } else { base + L * (u - 0.6 * T) / (0.4 * T) }
        };
        let p: Vec<Vec3> = (0..N).map(|f| f as f64 / RATE).map(|t| Vec3::new(x(t) - belt * t, 0.1, 0.08)).collect();
        SegmentFrames {
            name: "foot".into(),
            proximal_name: "a".into(),
            distal_name: "t".into(),
            time,
            origin: p.clone(),
            rotation: vec![Matrix3::identity(); N],
            proximal: p.clone(),
            distal: p,
            valid: vec![true; N],
        }
    }

    fn events() -> Vec<GaitEvent> {
        let mut e = Vec::new();
        for k in 0..3 {
            let k = k as f64;
            e.push(GaitEvent { side: Side::Left, kind: EventKind::TouchDown, time: k * T });
            e.push(GaitEvent { side: Side::Left, kind: EventKind::ToeOff, time: k * T + 0.6 });
            e.push(GaitEvent { side: Side::Right, kind: EventKind::TouchDown, time: k * T + 0.5 });
            e.push(GaitEvent { side: Side::Right, kind: EventKind::ToeOff, time: k * T + 0.1 });
        }
        e
    }

    fn run(belt: f64, in_place: bool) -> GaitCycles {
        let (l, r) = (foot(0.0, 0.0, belt), foot(0.5, L / 2.0, belt));
        let forward = vec![Vec3::x(); N];
        let signals = [Signal {
            name: "time".into(),
            unit: "s".into(),
            side: None,
            values: (0..N).map(|f| f as f64 / RATE).collect(),
            time: l.time,
        }];
        let inputs = CycleInputs { feet: [&l, &r], forward: &forward, up: Vec3::z(), in_place, signals: &signals };
        gait_cycles(&events(), EventSource::Kinematic, &inputs)
    }

    #[test]
    fn spatio_temporal_parameters_of_a_constructed_walk() {
        for (belt, in_place) in [(0.0, false), (1.2, true)] {
            let c = run(belt, in_place);
            // Left: strides 0–1, 1–2; right: 0.5–1.5 (1.5–2.5 has its toe-off at 2.1 but the
            // trial ends at 2.99 s: its closing touch-down 2.5 is inside, so 2 right strides).
            let count = |s: Side| c.strides.iter().filter(|x| x.side == s).count();
            assert_eq!((count(Side::Left), count(Side::Right)), (2, 2), "{c:?}");
            assert!(c.warnings.is_empty(), "{:?}", c.warnings);
            assert!((c.ground_velocity + Vec3::x() * belt).norm() < 1e-9, "belt {:?}", c.ground_velocity);
            for s in &c.strides {
                let p = &s.params;
                let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
                assert!(close(p.stride_time_s, 1.0) && close(p.cadence_steps_min, 120.0), "{p:?}");
                assert!(close(p.stride_length_m, 1.2) && close(p.speed_m_s, 1.2), "{p:?}");
                assert!(close(p.step_length_m, 0.6) && close(p.step_time_s, 0.5), "{p:?}");
                assert!(close(p.stance_pct, 60.0) && close(p.double_support_pct, 20.0), "{p:?}");
                let curve = &s.curves[0].values;
                assert_eq!(curve.len(), CYCLE_POINTS);
                for (k, v) in curve.iter().enumerate() {
                    assert!(close(*v, s.start_s + k as f64 / 100.0), "{k}: {v}");
                }
            }
            let m = c.summary(Side::Left);
            assert!((m[2].mean - 1.2).abs() < 1e-9 && m[2].sd.abs() < 1e-9 && m[2].n == 2, "{m:?}");
        }
    }

    #[test]
    fn a_stride_without_its_toe_off_is_left_out() {
        let mut e = events();
        e.retain(|e| !(e.side == Side::Left && e.kind == EventKind::ToeOff && e.time > 1.0));
        let (l, r) = (foot(0.0, 0.0, 0.0), foot(0.5, L / 2.0, 0.0));
        let forward = vec![Vec3::x(); N];
        let inputs = CycleInputs { feet: [&l, &r], forward: &forward, up: Vec3::z(), in_place: false, signals: &[] };
        let c = gait_cycles(&e, EventSource::Kinematic, &inputs);
        assert_eq!(c.strides.iter().filter(|s| s.side == Side::Left).count(), 1);
        assert_eq!(c.warnings.len(), 1, "{:?}", c.warnings);
    }

    #[test]
    fn file_events_in_vicon_and_qualisys_spelling() {
        let ev = |context: &str, label: &str, t: f64| Event {
            time: Seconds(t),
            context: context.into(),
            label: label.into(),
            description: String::new(),
            subject: String::new(),
        };
        let vicon = [ev("Left", "Foot Strike", 0.1), ev("Left", "Foot Off", 0.7), ev("Right", "Foot Strike", 0.6)];
        assert!(file_events(&vicon).is_none(), "no right toe-off: incomplete");
        let mut full = vicon.to_vec();
        full.push(ev("Right", "Foot Off", 0.2));
        full.push(ev("General", "Event", 0.3));
        let e = file_events(&full).unwrap();
        assert_eq!(e.len(), 4);
        assert_eq!((e[0].side, e[0].kind), (Side::Left, EventKind::TouchDown));
        let qtm = [ev("", "LHS", 0.1), ev("", "LTO", 0.7), ev("", "RHS", 0.6), ev("", "RTO", 0.2)];
        assert_eq!(file_events(&qtm).unwrap()[1], GaitEvent { side: Side::Right, kind: EventKind::ToeOff, time: 0.2 });
    }

    #[test]
    fn mean_and_sample_sd_skip_nan() {
        let m = MeanSd::of([1.0, 2.0, f64::NAN, 3.0]);
        assert_eq!((m.mean, m.n), (2.0, 3));
        assert!((m.sd - 1.0).abs() < 1e-12);
        assert!(MeanSd::of([f64::NAN]).mean.is_nan());
    }
}
