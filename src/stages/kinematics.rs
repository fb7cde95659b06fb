//! Stage `kinematics`: marker conditioning (METHODS.md §1) — short gaps filled with a cubic
//! spline, longer gaps left invalid, then a zero-lag 2nd-order Butterworth low-pass with the
//! dual-pass correction (2.10–2.15) and reflected end padding.

use crate::pipeline::{Config, Derived, Product, Stage, StageError, StageOutput};
use crate::session::{PointSeries, Session, Vec3};
use crate::signal::butterworth::butterworth_zero_lag_vec3;
use crate::signal::gap_fill::{GapFillOptions, fill_gaps_vec3};
use crate::units::{Hz, Seconds};

pub struct Kinematics;

const NAME: &str = "kinematics";

fn failed(what: String) -> StageError {
    StageError::Failed { stage: NAME, what }
}

/// Gap-fills and low-passes every marker of `m`. Returns the filtered series and the notes (what
/// was filled, what stayed missing).
pub fn condition_markers(
    m: &PointSeries,
    gap_fill_max: Seconds,
    cutoff: Hz,
) -> Result<(PointSeries, Vec<String>), StageError> {
    let n = m.names.len();
    let frames = m.frames();
    let rate = m.time.rate;
    let mut out = PointSeries::new_invalid(m.kind, m.time, m.names.clone(), &m.unit);
    let opts = GapFillOptions { max_gap: gap_fill_max, ..GapFillOptions::default() };
    let (mut filled_gaps, mut filled_samples, mut left_gaps) = (0usize, 0usize, 0usize);
    let mut values: Vec<Vec3> = Vec::with_capacity(frames);
    let mut valid: Vec<bool> = Vec::with_capacity(frames);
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
        let (v, ok) = butterworth_zero_lag_vec3(&v, &ok, cutoff, rate)
            .map_err(|e| failed(format!("marker {}: low-pass at {} Hz: {e}", m.names[p], cutoff.0)))?;
        for f in 0..frames {
            out.values[f * n + p] = v[f];
            out.valid[f * n + p] = ok[f];
        }
    }
    let notes = vec![format!(
        "filled {filled_gaps} marker gaps ({filled_samples} samples, up to {} s); {left_gaps} longer or edge gaps left invalid; low-pass {} Hz",
        gap_fill_max.0, cutoff.0
    )];
    Ok((out, notes))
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
        &[Product::FilteredMarkers]
    }
    fn run(&self, session: &Session, _derived: &Derived, config: &Config) -> Result<StageOutput, StageError> {
        let m = session.markers().ok_or_else(|| failed("the session has no markers".into()))?;
        let k = &config.kinematics;
        let (filtered, notes) = condition_markers(m, Seconds(k.gap_fill_max_s), Hz(k.cutoff_hz))?;
        Ok(StageOutput {
            derived: Derived { filtered_markers: Some(filtered), ..Derived::default() },
            warnings: Vec::new(),
            notes,
        })
    }
}
