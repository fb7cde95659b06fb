//! Effort protocols on the Liu model (METHODS.md §7): sustained submaximal effort (5.10–5.15,
//! endurance time) and intermittent effort (5.17–5.19, iteration number).
//!
//! A protocol is simulated as a [`Trajectory`]: a list of segments, each a [`Regime`] with its
//! start time and initial state, evaluated exactly with [`liu::evolve`]. Event times come from
//! closed forms (failure during a hold) or bisection on the closed form (end of the ramp), so
//! they carry no step-size error.
//!
//! Conventions (not stated in the thesis, chosen here):
//! - Every effort starts with the Liu ramp (maximal effort) until `M_A = X/100 · M0`; the ramp is
//!   part of the effort, so the endurance time and the on-time of a hold are counted from the
//!   onset of the ramp. With B = 5/s the ramp to 50 % takes 0.14 s.
//! - Failure: the target can no longer be held when `M_uc` reaches 0 while `M_A = X/100 · M0`,
//!   i.e. when `M_F` reaches `(1 − X/100) M0`. A hold that would fail exactly at its end counts as
//!   completed. A ramp that cannot reach the target inside its window fails at once.
//! - After a failed hold the trajectory continues in the exhausted regime (5.13–5.15) until the
//!   end of that on-period (intermittent) or indefinitely (sustained).

use serde::Serialize;
use thiserror::Error;

use crate::fatigue::liu::{self, LiuError, LiuParams, MotorUnits, Regime};
use crate::units::{Newtons, Seconds};

/// Why a protocol could not be simulated.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EffortError {
    #[error(transparent)]
    Params(#[from] LiuError),
    #[error("target fraction {0} of M0 is outside (0, 1]")]
    Target(f64),
    #[error("{name} = {value} s is invalid: must be finite and {requirement}")]
    Duration { name: &'static str, value: f64, requirement: &'static str },
    #[error("curve sampling step {0} s must be finite and > 0")]
    SampleStep(f64),
}

/// One piece of a simulated effort: `regime` from `start` for `duration` (may be infinite).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    pub regime: Regime,
    pub start: Seconds,
    pub duration: Seconds,
    pub initial: MotorUnits,
}

/// A piecewise closed-form trajectory of the motor-unit pools.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    pub params: LiuParams,
    /// Contiguous segments in time order; the first starts at 0.
    pub segments: Vec<Segment>,
}

/// Pools sampled on a uniform time grid (all in N, time in s).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Curves {
    pub time: Vec<f64>,
    pub active: Vec<f64>,
    pub fatigued: Vec<f64>,
    pub uncommitted: Vec<f64>,
}

/// Upper bound on the samples [`Trajectory::sample`] produces; the step is enlarged beyond it.
pub const MAX_CURVE_SAMPLES: usize = 200_000;

impl Trajectory {
    /// End of the last finite segment (the start of an infinite last segment).
    pub fn finite_end(&self) -> Seconds {
        self.segments.last().map_or(Seconds(0.0), |s| {
            if s.duration.0.is_finite() { Seconds(s.start.0 + s.duration.0) } else { s.start }
        })
    }

    /// The pools at time `t` (None before 0 or after the last finite segment).
    pub fn state_at(&self, t: Seconds) -> Option<MotorUnits> {
        if t.0.is_nan() || t.0 < 0.0 {
            return None;
        }
        let idx = self.segments.partition_point(|s| s.start.0 <= t.0).checked_sub(1)?;
        let seg = self.segments.get(idx)?;
        let dt = t.0 - seg.start.0;
        if dt > seg.duration.0 * (1.0 + 1e-12) + 1e-12 {
            return None;
        }
        Some(liu::evolve(&self.params, seg.regime, &seg.initial, Seconds(dt)))
    }

    /// Samples `[0, until]` every `step` seconds (the step grows if more than
    /// [`MAX_CURVE_SAMPLES`] would be needed). Times past the trajectory are left out.
    pub fn sample(&self, step: Seconds, until: Seconds) -> Result<Curves, EffortError> {
        if !(step.0.is_finite() && step.0 > 0.0) {
            return Err(EffortError::SampleStep(step.0));
        }
        let until = if until.0.is_finite() && until.0 > 0.0 { until.0 } else { 0.0 };
        let n_wanted = (until / step.0).floor() + 1.0;
        let (n, h) = if n_wanted > MAX_CURVE_SAMPLES as f64 {
            (MAX_CURVE_SAMPLES, until / (MAX_CURVE_SAMPLES - 1) as f64)
        } else {
            (n_wanted as usize, step.0)
        };
        let mut c = Curves {
            time: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            fatigued: Vec::with_capacity(n),
            uncommitted: Vec::with_capacity(n),
        };
        for i in 0..n {
            let t = i as f64 * h;
            if let Some(s) = self.state_at(Seconds(t)) {
                c.time.push(t);
                c.active.push(s.active);
                c.fatigued.push(s.fatigued);
                c.uncommitted.push(s.uncommitted);
            }
        }
        Ok(c)
    }
}

/// Result of a sustained effort at a fixed fraction of M0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SustainedOutcome {
    /// The target is reached after `ramp` and lost at `endurance` (both from onset).
    Fails { ramp: Seconds, endurance: Seconds },
    /// The target is sustainable for ever: `F X ≤ R (1 − X)`, the fatigued pool settles at
    /// `F M_A/R ≤ (1 − X) M0`.
    Indefinite { ramp: Seconds },
    /// Maximal effort never reaches the target (its peak M_A is below it).
    Unreachable { peak: Newtons },
}

/// A simulated sustained effort.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sustained {
    pub target_fraction: f64,
    pub outcome: SustainedOutcome,
    pub trajectory: Trajectory,
}

/// The intermittent protocol: hold `target_fraction · M0` for `on`, rest for `off`, repeat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IntermittentProtocol {
    pub target_fraction: f64,
    pub on: Seconds,
    pub off: Seconds,
}

/// How a hold failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldFailure {
    /// The ramp did not reach the target within the on-time.
    TargetNotReached,
    /// `M_uc` ran out during the hold.
    PoolExhausted,
}

/// Result of an intermittent effort.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum IntermittentOutcome {
    /// `completed_holds` holds were completed; hold number `completed_holds + 1` failed at
    /// `failure_time` (from the first onset).
    Fails { completed_holds: u64, failure_time: Seconds, failure: HoldFailure },
    /// The cycle settles to a periodic state that never fails (detected after `holds_simulated`
    /// holds), or `max_holds` holds were completed.
    NoFailure { holds_simulated: u64 },
}

/// A simulated intermittent effort.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Intermittent {
    pub protocol: IntermittentProtocol,
    pub outcome: IntermittentOutcome,
    pub trajectory: Trajectory,
}

fn check_target(x: f64) -> Result<(), EffortError> {
    if x.is_finite() && x > 0.0 && x <= 1.0 { Ok(()) } else { Err(EffortError::Target(x)) }
}

/// First time in `(0, window]` at which maximal effort from `s0` brings `M_A` up to `target`
/// (N), or None. Scans the recruitment phase `[0, 50/B]` in steps of `0.05/B`, then the rest of
/// the window (where `M_A` only moves at the slow rates F and R) in at most 20 000 steps, and
/// bisects the first bracket on the closed form.
fn ramp_time(p: &LiuParams, s0: &MotorUnits, target: f64, window: f64) -> Option<f64> {
    if s0.active >= target {
        return Some(0.0);
    }
    let active_at = |t: f64| liu::evolve(p, Regime::Maximal, s0, Seconds(t)).active;
    let fast_end = window.min(ramp_horizon(p));
    let fast_steps = (fast_end * p.b / 0.05).ceil().clamp(1.0, 1000.0) as usize;
    let slow_steps = if window > fast_end { 20_000 } else { 0 };
    let grid = (1..=fast_steps)
        .map(|i| fast_end * i as f64 / fast_steps as f64)
        .chain((1..=slow_steps).map(|i| fast_end + (window - fast_end) * i as f64 / slow_steps as f64));
    let mut lo = 0.0;
    for hi in grid {
        if active_at(hi) >= target {
            let (mut a, mut b) = (lo, hi);
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if active_at(m) >= target {
                    b = m
                } else {
                    a = m
                }
                if b - a <= 1e-14 * b.max(1.0) {
                    break;
                }
            }
            return Some(b);
        }
        lo = hi;
    }
    None
}

/// Time for the fatigued pool to grow from `fatigued` to `limit` while `M_A = active` is held
/// (closed form of 5.11); None if it never does.
fn hold_failure_time(p: &LiuParams, active: f64, fatigued: f64, limit: f64) -> Option<f64> {
    if fatigued >= limit {
        return Some(0.0);
    }
    let inflow = p.f * active;
    if p.r == 0.0 {
        return if inflow > 0.0 { Some((limit - fatigued) / inflow) } else { None };
    }
    let settle = inflow / p.r;
    if settle <= limit {
        return None;
    }
    Some(((settle - fatigued) / (settle - limit)).ln() / p.r)
}

/// End of recruitment under maximal effort (`M_uc < e^(−50) M_uc(0)`): the horizon of the fine
/// ramp search, and of the whole search for a sustained effort from rest, whose `M_A` peaks
/// before this and only declines towards the plateau after it.
fn ramp_horizon(p: &LiuParams) -> f64 {
    50.0 / p.b
}

/// Sustained effort at `target_fraction · M0` from the rested state (5.10–5.15, corrected).
pub fn sustained(p: &LiuParams, target_fraction: f64) -> Result<Sustained, EffortError> {
    p.validate()?;
    check_target(target_fraction)?;
    let m0 = p.m0.0;
    let target = target_fraction * m0;
    let rest = MotorUnits::rested(p.m0);
    let mut traj = Trajectory { params: *p, segments: Vec::new() };
    let Some(t_ramp) = ramp_time(p, &rest, target, ramp_horizon(p)) else {
        // Report the peak seen on the horizon: the maximum of the sampled ramp.
        let horizon = ramp_horizon(p);
        let peak = (0..=2000)
            .map(|i| liu::evolve(p, Regime::Maximal, &rest, Seconds(horizon * i as f64 / 2000.0)).active)
            .fold(0.0, f64::max);
        traj.segments.push(Segment {
            regime: Regime::Maximal,
            start: Seconds(0.0),
            duration: Seconds(f64::INFINITY),
            initial: rest,
        });
        return Ok(Sustained {
            target_fraction,
            outcome: SustainedOutcome::Unreachable { peak: Newtons(peak) },
            trajectory: traj,
        });
    };
    traj.segments.push(Segment {
        regime: Regime::Maximal,
        start: Seconds(0.0),
        duration: Seconds(t_ramp),
        initial: rest,
    });
    let mut at_target = liu::evolve(p, Regime::Maximal, &rest, Seconds(t_ramp));
    // Pin M_A to the target exactly (the bisection leaves ~1e-14 relative); conserve M0.
    at_target.uncommitted += at_target.active - target;
    at_target.active = target;
    let limit = m0 - target;
    let outcome = match hold_failure_time(p, target, at_target.fatigued, limit) {
        None => {
            traj.segments.push(Segment {
                regime: Regime::Hold,
                start: Seconds(t_ramp),
                duration: Seconds(f64::INFINITY),
                initial: at_target,
            });
            SustainedOutcome::Indefinite { ramp: Seconds(t_ramp) }
        }
        Some(t_hold) => {
            traj.segments.push(Segment {
                regime: Regime::Hold,
                start: Seconds(t_ramp),
                duration: Seconds(t_hold),
                initial: at_target,
            });
            let end = t_ramp + t_hold;
            let at_failure = MotorUnits { active: target, fatigued: limit, uncommitted: 0.0 };
            traj.segments.push(Segment {
                regime: Regime::Exhausted,
                start: Seconds(end),
                duration: Seconds(f64::INFINITY),
                initial: at_failure,
            });
            SustainedOutcome::Fails { ramp: Seconds(t_ramp), endurance: Seconds(end) }
        }
    };
    Ok(Sustained { target_fraction, outcome, trajectory: traj })
}

/// Default cap on simulated holds for [`intermittent`].
pub const DEFAULT_MAX_HOLDS: u64 = 10_000;

/// Intermittent effort (5.10–5.12 during holds, 5.17–5.19 corrected during rests), from the
/// rested state, until a hold fails or `max_holds` holds are completed. The iteration number of
/// the thesis's Table 5.3 is `completed_holds`.
///
/// If the fatigued pool at the start of successive holds stops growing (relative change below
/// 1e-12) the cycle has reached its periodic state without failing and the simulation stops
/// with [`IntermittentOutcome::NoFailure`].
pub fn intermittent(
    p: &LiuParams,
    protocol: IntermittentProtocol,
    max_holds: u64,
) -> Result<Intermittent, EffortError> {
    p.validate()?;
    check_target(protocol.target_fraction)?;
    let on = protocol.on.0;
    let off = protocol.off.0;
    if !(on.is_finite() && on > 0.0) {
        return Err(EffortError::Duration { name: "on", value: on, requirement: "> 0" });
    }
    if !(off.is_finite() && off >= 0.0) {
        return Err(EffortError::Duration { name: "off", value: off, requirement: ">= 0" });
    }
    let m0 = p.m0.0;
    let target = protocol.target_fraction * m0;
    let limit = m0 - target;
    let mut traj = Trajectory { params: *p, segments: Vec::new() };
    let mut state = MotorUnits::rested(p.m0);
    let mut t0 = 0.0;
    let mut completed = 0u64;
    let mut previous_start_fatigue = f64::NEG_INFINITY;
    let push = |traj: &mut Trajectory, regime, start: f64, duration: f64, initial| {
        if duration > 0.0 {
            traj.segments.push(Segment { regime, start: Seconds(start), duration: Seconds(duration), initial });
        }
    };
    let outcome = loop {
        if completed >= max_holds {
            break IntermittentOutcome::NoFailure { holds_simulated: completed };
        }
        let start_fatigue = state.fatigued;
        if completed > 0 && (start_fatigue - previous_start_fatigue).abs() <= 1e-12 * m0 {
            break IntermittentOutcome::NoFailure { holds_simulated: completed };
        }
        previous_start_fatigue = start_fatigue;
        let Some(t_ramp) = ramp_time(p, &state, target, on) else {
            push(&mut traj, Regime::Maximal, t0, on, state);
            break IntermittentOutcome::Fails {
                completed_holds: completed,
                failure_time: Seconds(t0),
                failure: HoldFailure::TargetNotReached,
            };
        };
        push(&mut traj, Regime::Maximal, t0, t_ramp, state);
        let mut at_target = liu::evolve(p, Regime::Maximal, &state, Seconds(t_ramp));
        at_target.uncommitted += at_target.active - target;
        at_target.active = target;
        let hold_len = on - t_ramp;
        match hold_failure_time(p, target, at_target.fatigued, limit) {
            Some(t_fail) if t_fail < hold_len => {
                push(&mut traj, Regime::Hold, t0 + t_ramp, t_fail, at_target);
                let at_failure = MotorUnits { active: target, fatigued: limit, uncommitted: 0.0 };
                push(&mut traj, Regime::Exhausted, t0 + t_ramp + t_fail, hold_len - t_fail, at_failure);
                break IntermittentOutcome::Fails {
                    completed_holds: completed,
                    failure_time: Seconds(t0 + t_ramp + t_fail),
                    failure: HoldFailure::PoolExhausted,
                };
            }
            _ => {
                push(&mut traj, Regime::Hold, t0 + t_ramp, hold_len, at_target);
                let end_of_hold = liu::evolve(p, Regime::Hold, &at_target, Seconds(hold_len));
                completed += 1;
                let released = liu::release(end_of_hold);
                push(&mut traj, Regime::Rest, t0 + on, off, released);
                state = liu::evolve(p, Regime::Rest, &released, Seconds(off));
                t0 += on + off;
            }
        }
    };
    Ok(Intermittent { protocol, outcome, trajectory: traj })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indefinite_when_fatigue_settles_below_limit() {
        let p = LiuParams::new(Newtons(100.0), 5.0, 0.01, 0.02).unwrap();
        let s = sustained(&p, 0.5).unwrap();
        assert!(matches!(s.outcome, SustainedOutcome::Indefinite { .. }));
    }

    #[test]
    fn unreachable_target() {
        let p = LiuParams::new(Newtons(100.0), 5.0, 0.5, 0.01).unwrap();
        let s = sustained(&p, 0.99).unwrap();
        let SustainedOutcome::Unreachable { peak } = s.outcome else { panic!("{:?}", s.outcome) };
        assert!(peak.0 < 99.0 && peak.0 > 50.0);
    }

    #[test]
    fn rejects_bad_protocols() {
        let p = LiuParams::new(Newtons(100.0), 5.0, 0.02, 0.005).unwrap();
        assert!(sustained(&p, 0.0).is_err());
        assert!(sustained(&p, 1.5).is_err());
        let bad = IntermittentProtocol { target_fraction: 0.5, on: Seconds(0.0), off: Seconds(10.0) };
        assert!(intermittent(&p, bad, 10).is_err());
        let bad = IntermittentProtocol { target_fraction: 0.5, on: Seconds(20.0), off: Seconds(f64::NAN) };
        assert!(intermittent(&p, bad, 10).is_err());
    }

    #[test]
    fn long_rests_never_fail() {
        let p = LiuParams::new(Newtons(100.0), 5.0, 0.02, 0.005).unwrap();
        let proto = IntermittentProtocol { target_fraction: 0.3, on: Seconds(5.0), off: Seconds(600.0) };
        let r = intermittent(&p, proto, 1000).unwrap();
        assert!(matches!(r.outcome, IntermittentOutcome::NoFailure { .. }), "{:?}", r.outcome);
    }
}
