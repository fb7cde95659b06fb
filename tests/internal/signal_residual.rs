#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Residual analysis with shared padding and reused buffers ([`ResidualAnalysis`]) against the
//! former code (one whole-series zero-lag Butterworth per cut-off, each allocating its padding,
//! passes and reversals), on the markers of real walks: the chosen cut-off, the noise line, the
//! series kept at a grid cut-off and the low-pass at the chosen cut-off must be the same bits.

use std::path::Path;

use biomcap::import::ImportOptions;
use biomcap::import::c3d::import_bytes;
use biomcap::session::{PointSeries, Vec3, nan3};
use biomcap::signal::butterworth::Vec3LowPass;
use biomcap::signal::butterworth_coefficients;
use biomcap::signal::gap_fill::{GapFillOptions, fill_gaps_vec3};
use biomcap::signal::recursive::SecondOrderCoefficients;
use biomcap::signal::residual::{ResidualAnalysis, ResidualCutoff, ResidualGrid, cutoff_from_residuals};
use biomcap::units::{Hz, Seconds};

use super::common::data;

/// The former causal pass (a fresh vector per pass).
fn former_single_pass(x: &[Vec3], c: &SecondOrderCoefficients) -> Vec<Vec3> {
    let mut out = Vec::with_capacity(x.len());
    let first = x[0];
    let slope = x.get(1).map_or(Vec3::zeros(), |&second| second - first);
    let delay = c.dc_group_delay();
    let (mut x1, mut x2) = (first - slope, first - slope * 2.0);
    let (mut y1, mut y2) = (first - slope * (1.0 + delay), first - slope * (2.0 + delay));
    for &xj in x {
        let yj = xj * c.a0 + x1 * c.a1 + x2 * c.a2 + y1 * c.b1 + y2 * c.b2;
        out.push(yj);
        x2 = x1;
        x1 = xj;
        y2 = y1;
        y1 = yj;
    }
    out
}

/// The former zero-lag filter: pad, forward pass, reverse, pass, reverse, strip.
fn former_zero_lag(x: &[Vec3], c: &SecondOrderCoefficients, rate: f64) -> Vec<Vec3> {
    let n = x.len();
    let pad = (rate.ceil() as usize).min(n - 1);
    let (first, last) = (x[0], x[n - 1]);
    let mut padded = Vec::with_capacity(n + 2 * pad);
    padded.extend((1..=pad).rev().map(|i| first * 2.0 - x[i]));
    padded.extend_from_slice(x);
    padded.extend((1..=pad).map(|i| last * 2.0 - x[n - 1 - i]));
    let mut y = former_single_pass(&padded, c);
    y.reverse();
    let mut y = former_single_pass(&y, c);
    y.reverse();
    y[pad..pad + n].to_vec()
}

/// The former `butterworth_zero_lag_vec3` (finite input: the path every marker takes).
fn former_low_pass(values: &[Vec3], valid: &[bool], fc: f64, rate: f64) -> (Vec<Vec3>, Vec<bool>) {
    let input: Vec<Vec3> = values
        .iter()
        .zip(valid)
        .map(|(v, &ok)| if ok && v.iter().all(|c| !c.is_nan()) { *v } else { nan3() })
        .collect();
    let c = butterworth_coefficients(Hz(fc), Hz(rate), 2).unwrap();
    let mut out = vec![nan3(); input.len()];
    let mut start = 0;
    while start < input.len() {
        if input[start].x.is_nan() {
            start += 1;
            continue;
        }
        let end = input[start..].iter().position(|v| v.x.is_nan()).map_or(input.len(), |k| start + k);
        if end - start >= 3 {
            out[start..end].copy_from_slice(&former_zero_lag(&input[start..end], &c, rate));
        }
        start = end;
    }
    let mask = out.iter().map(|v| v.iter().all(|c| c.is_finite())).collect();
    (out, mask)
}

/// The former `residual_cutoff_vec3`.
fn former_residual(values: &[Vec3], valid: &[bool], rate: f64, grid: &ResidualGrid) -> Option<ResidualCutoff> {
    let cutoffs = grid.cutoffs();
    if cutoffs.len() < 4 {
        return None;
    }
    let mut residuals = Vec::new();
    for &fc in &cutoffs {
        let (smooth, ok) = former_low_pass(values, valid, fc, rate);
        let (mut sum, mut n) = (0.0, 0usize);
        for k in 0..values.len() {
            if ok[k] && valid[k] {
                sum += (values[k] - smooth[k]).norm_squared();
                n += 1;
            }
        }
        if n == 0 {
            return None;
        }
        residuals.push((sum / n as f64).sqrt());
    }
    Some(cutoff_from_residuals(&cutoffs, &residuals))
}

fn same_bits(a: &[Vec3], b: &[Vec3]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (0..3).all(|k| x[k].to_bits() == y[k].to_bits()))
}

fn markers(rel: &str) -> PointSeries {
    let p = data(rel);
    let s = import_bytes(&std::fs::read(&p).unwrap(), Path::new(&p), &ImportOptions::default()).unwrap();
    s.markers().unwrap().clone()
}

/// Every marker of three real walks (biomechZoo at 100 Hz, a Plug-in Gait walk with gaps left
/// as recorded, the opensim-core walk at 250 Hz), both as recorded (gaps split the runs) and
/// gap-filled as the kinematics stage fills them.
#[test]
fn residual_analysis_is_bit_identical_to_the_former_code_on_real_markers() {
    let mut checked = (0usize, 0usize);
    for rel in [
        "gait/biomechzoo/HC030A/Turn/HC030A22.c3d",
        "c3d/vicon-pig/PiG_Motion-FlatFoot-Hole.c3d",
        "gait/opensim-core/walking2.c3d",
    ] {
        let m = markers(rel);
        let (n, frames, rate) = (m.names.len(), m.frames(), m.time.rate);
        let grid = ResidualGrid::for_rate(rate);
        let mut analysis = ResidualAnalysis::new(&grid, rate);
        let six = analysis.grid_index(Hz(6.0)).unwrap();
        let mut low_pass = Vec3LowPass::default();
        let opts = GapFillOptions { max_gap: Seconds(0.1), ..GapFillOptions::default() };
        for p in 0..n {
            let values: Vec<Vec3> = (0..frames).map(|f| m.values[f * n + p]).collect();
            let valid: Vec<bool> = (0..frames).map(|f| m.valid[f * n + p]).collect();
            if !valid.iter().any(|&v| v) {
                continue;
            }
            let (filled, filled_ok, _) = fill_gaps_vec3(&values, &valid, rate, &opts).unwrap();
            for (v, ok) in [(&values, &valid), (&filled, &filled_ok)] {
                let former = former_residual(v, ok, rate.0, &grid);
                let new = analysis.cutoff(v, ok, Some(six)).unwrap();
                let what = format!("{rel} marker {}", m.names[p]);
                match (&former, &new) {
                    (Some(a), Some(b)) => {
                        assert_eq!(a.cutoff.0.to_bits(), b.cutoff.0.to_bits(), "{what}: {a:?} vs {b:?}");
                        assert_eq!(a.noise_rms.to_bits(), b.noise_rms.to_bits(), "{what}: {a:?} vs {b:?}");
                        assert_eq!(a.at_grid_top, b.at_grid_top, "{what}");
                    }
                    (None, None) => {}
                    _ => panic!("{what}: former {former:?}, new {new:?}"),
                }
                let (kept, kept_ok) = analysis.kept();
                let (at_six, at_six_ok) = former_low_pass(v, ok, 6.0, rate.0);
                assert!(same_bits(kept, &at_six) && kept_ok == at_six_ok.as_slice(), "{what}: kept 6 Hz series");
                if let Some(c) = new {
                    let (a, a_ok) = former_low_pass(v, ok, c.cutoff.0, rate.0);
                    let (b, b_ok) = low_pass.filter(v, ok, c.cutoff, rate).unwrap();
                    assert!(same_bits(b, &a) && b_ok == a_ok.as_slice(), "{what}: low-pass at {:?}", c.cutoff);
                    checked.0 += 1;
                } else {
                    checked.1 += 1;
                }
            }
        }
    }
    println!("series compared: {} with a cut-off, {} without", checked.0, checked.1);
    assert!(checked.0 > 300, "{checked:?}");
}
