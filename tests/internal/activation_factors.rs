//! Issue 14: where the Hill inverse loses the force's agreement with the EMG, and what the
//! model's own choices change, on the three labs (the Rajagopal walk, the four
//! Schreiber–Moissenet and four biomechZoo walks of `activation_emg`).
//!
//! 1. Per channel whose activation r is more than 0.1 below its force r (default set-up), the
//!    inverse split into its factors per frame, F_max-weighted over the heads: F/F_max, f_l(l_M),
//!    f_v(v_M), f_p, cos α; r with the EMG of the force, of the activation, and of the
//!    activation with one factor left out (f_v = 1, f_l = 1); r of the activation with F/F_max,
//!    1/f_l and 1/f_v. The factor whose removal gives back the force's r is the one to fix.
//! 2. The activation stage re-run on the same forces with each candidate (`activation.curve_set`,
//!    `activation.tendon`, the velocity low-pass, the velocity source), pooled median r per lab
//!    and model, and on the Rajagopal walk the worst activation-minus-force gap and stuck share.
//!
//! The EMG side (stage `emg`'s envelope against one built here from the raw channel) is in
//! [`emg_envelope_against_an_independent_one`].

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::activation::{force_and_stuck, rajagopal_derived};
use super::activation_emg::{WALKS, processed};
use super::common;

use biomcap::emg::channel_map::ChannelMap;
use biomcap::muscle::coordinates::{model_coordinates, sided};
use biomcap::muscle::curves::DelpCurves;
use biomcap::muscle::heads::{HeadChoices, HeadInput, ModelGeometry};
use biomcap::muscle::hill::{FibreVelocity, ForceMeaning, InverseOptions, TendonCompliance, activation_from_force};
use biomcap::muscle::musculotendon::ankle_neutrals;
use biomcap::pipeline::config::CurveSet;
use biomcap::pipeline::{Config, Derived, Stage, StageInputs};
use biomcap::session::Session;
use biomcap::units::Hz;
use biomcap::validate::emg::{EmgValidation, Quantity, signals_of, validate};

/// Per frame of one muscle (F_max-weighted over its heads): F/F_max, f_l, f_v, f_p, cos α, the
/// activation, and the activation without f_v and without f_l (clamped to [0, 1] as the stage
/// clamps).
#[derive(Default)]
struct Factors {
    start: f64,
    rate: f64,
    force: Vec<f64>,
    f_l: Vec<f64>,
    f_v: Vec<f64>,
    f_p: Vec<f64>,
    cos: Vec<f64>,
    activation: Vec<f64>,
    without_f_v: Vec<f64>,
    without_f_l: Vec<f64>,
}

/// The default stage's inverse of `key` in `model`'s set, split into its factors.
fn factors(session: &Session, d: &Derived, model: &str, key: &str, config: &Config) -> Option<Factors> {
    let c = DelpCurves::get();
    let set = d.muscle_forces.as_ref()?.sets.iter().find(|s| s.model.as_str() == model)?;
    let trace = set.traces.iter().find(|t| t.muscle.key() == key)?;
    let geometry = ModelGeometry::new(d.segments.as_deref(), session.meta.subject.body_mass).ok()?;
    let heads = geometry.heads(&trace.muscle.name, trace.muscle.side)?.ok()?;
    let (neutral, _) = ankle_neutrals(d.segments.as_deref(), session);
    let mc = model_coordinates(
        d.segments.as_deref().unwrap_or_default(),
        d.filtered_markers.as_ref(),
        d.joint_angles.as_ref()?,
        neutral,
    );
    let a = &config.activation;
    let choices = HeadChoices {
        max_velocity_factor: a.max_velocity_factor,
        model_curves: a.curve_set == CurveSet::Millard2012,
        tendon: a.tendon,
    };
    let options = InverseOptions {
        velocity_cutoff: Some(Hz(a.velocity_cutoff_hz)),
        force: ForceMeaning::Contractile,
        velocity: a.fibre_velocity,
    };
    let n = trace.values.len();
    let total: f64 = heads.iter().map(|h| h.f_max()).sum();
    let zeros = || vec![0.0; n];
    let mut out = Factors {
        start: set.time.start.0,
        rate: set.time.rate.0,
        force: trace.values.iter().map(|f| f / total).collect(),
        f_l: zeros(),
        f_v: zeros(),
        f_p: zeros(),
        cos: zeros(),
        activation: zeros(),
        without_f_v: zeros(),
        without_f_l: zeros(),
    };
    for head in &heads {
        let mut coordinates = Vec::new();
        for name in &head.muscle.coordinates {
            coordinates.push(mc.on(&sided(name, trace.muscle.side), set.time).ok()??);
        }
        let input = HeadInput { head: head.clone(), coordinates };
        let share = head.f_max() / total;
        let p = input.hill(choices);
        let mut l_mt = input.musculotendon_length();
        l_mt.resize(n, f64::NAN);
        let f: Vec<f64> = trace.values.iter().map(|v| v * share).collect();
        let inv = activation_from_force(&p, &f, &l_mt, set.time.rate, options).ok()?;
        #[allow(clippy::needless_range_loop)] // nine series indexed by the same frame
        for i in 0..n {
            let l = inv.fibre_length[i] / p.optimal_fibre_length;
            // cos α from the constant thickness at this fibre length (NaN where invalid).
            let s = p.thickness() / inv.fibre_length[i];
            let cos = (1.0 - s * s).sqrt();
            let fl = c.active_of(p.active, l);
            let fv = c.force_velocity_of(p.active, inv.fibre_velocity[i] / p.max_velocity());
            let f_ce = f[i] / cos / p.max_force;
            out.f_l[i] += share * fl;
            out.f_v[i] += share * fv;
            out.f_p[i] += share * c.passive(p.passive, l);
            out.cos[i] += share * cos;
            out.activation[i] += share * inv.activation[i];
            out.without_f_v[i] += share * (f_ce / fl).clamp(0.0, 1.0);
            out.without_f_l[i] += share * (f_ce / fv).clamp(0.0, 1.0);
        }
    }
    Some(out)
}

/// Pearson r of `x` with `y` over the frames of `series` (t, activation, envelope); `y = None`
/// takes the envelope.
fn r_over(f: &Factors, series: &[(f64, f64, f64)], x: &[f64], y: Option<&[f64]>) -> f64 {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for &(t, _, e) in series {
        let k = ((t - f.start) * f.rate).round();
        if k >= 0.0 && (k as usize) < x.len() {
            a.push(x[k as usize]);
            b.push(y.map_or(e, |y| y[k as usize]));
        }
    }
    common::finite_pearson(&a, &b)
}

fn median_of(x: &[f64], f: &Factors, series: &[(f64, f64, f64)]) -> f64 {
    common::median(
        series
            .iter()
            .filter_map(|&(t, _, _)| x.get(((t - f.start) * f.rate).round().max(0.0) as usize).copied())
            .filter(|v| v.is_finite())
            .collect(),
    )
}

/// Item 1's table for one walk: every channel whose activation r is more than 0.1 below its force
/// r. Returns the number of such channels and how many the f_v factor explains (leaving it out
/// brings the activation r within 0.1 of the force r) and how many f_l does.
fn factor_table(
    name: &str,
    session: &Session,
    d: &Derived,
    v: &EmgValidation,
    config: &Config,
) -> (usize, usize, usize) {
    let (mut lost, mut by_fv, mut by_fl) = (0, 0, 0);
    for row in v.rows.iter().filter(|r| !r.flagged()) {
        for act in row.cells_of(Quantity::Activation) {
            let Some(force) = row.cells_of(Quantity::Force).find(|c| c.model == act.model) else { continue };
            if act.r.is_nan() || force.r.is_nan() || act.r >= force.r - 0.1 {
                continue;
            }
            let Some(f) = factors(session, d, &act.model, &act.muscle_key, config) else { continue };
            lost += 1;
            let s = &act.series;
            let inv = |x: &[f64]| x.iter().map(|v| 1.0 / v).collect::<Vec<f64>>();
            let (r_nofv, r_nofl) = (r_over(&f, s, &f.without_f_v, None), r_over(&f, s, &f.without_f_l, None));
            by_fv += usize::from(r_nofv >= force.r - 0.1);
            by_fl += usize::from(r_nofl >= force.r - 0.1);
            println!(
                "{name}: {:<26} {:<20} | EMG r: force {:+.2} act {:+.2} (stage {:+.2}) no f_v {:+.2} no f_l {:+.2} | act r with F/F_max {:+.2}, 1/f_l {:+.2}, 1/f_v {:+.2} | median F/F_max {:.3} f_l {:.2} f_v {:.2} f_p {:.3} cos {:.3}",
                row.channel,
                act.model,
                force.r,
                r_over(&f, s, &f.activation, None),
                act.r,
                r_nofv,
                r_nofl,
                r_over(&f, s, &f.activation, Some(&f.force)),
                r_over(&f, s, &f.activation, Some(&inv(&f.f_l))),
                r_over(&f, s, &f.activation, Some(&inv(&f.f_v))),
                median_of(&f.force, &f, s),
                median_of(&f.f_l, &f, s),
                median_of(&f.f_v, &f, s),
                median_of(&f.f_p, &f, s),
                median_of(&f.cos, &f, s),
            );
        }
    }
    (lost, by_fv, by_fl)
}

/// The candidates of item 2, each one change from the default (then the Millard curves with the
/// other changes).
fn candidates() -> Vec<(&'static str, Config)> {
    let base = Config::default();
    let with = |f: &dyn Fn(&mut Config)| {
        let mut c = base.clone();
        f(&mut c);
        c
    };
    vec![
        ("default (tendon rigid_short)", base.clone()),
        ("tendon compliant (before)", with(&|c| c.activation.tendon = TendonCompliance::Compliant)),
        ("curve_set millard2012", with(&|c| c.activation.curve_set = CurveSet::Millard2012)),
        (
            "millard2012 + compliant",
            with(&|c| {
                c.activation.curve_set = CurveSet::Millard2012;
                c.activation.tendon = TendonCompliance::Compliant;
            }),
        ),
        ("velocity_cutoff_hz 3", with(&|c| c.activation.velocity_cutoff_hz = 3.0)),
        ("velocity_cutoff_hz 12", with(&|c| c.activation.velocity_cutoff_hz = 12.0)),
        ("fibre_velocity musculotendon", with(&|c| c.activation.fibre_velocity = FibreVelocity::Musculotendon)),
        (
            "millard2012 + musculotendon",
            with(&|c| {
                c.activation.curve_set = CurveSet::Millard2012;
                c.activation.fibre_velocity = FibreVelocity::Musculotendon;
            }),
        ),
        ("tendon rigid (OpenSim SO inextensible)", with(&|c| c.activation.tendon = TendonCompliance::Rigid)),
        (
            "rigid + millard2012 (OpenSim SO exactly)",
            with(&|c| {
                c.activation.tendon = TendonCompliance::Rigid;
                c.activation.curve_set = CurveSet::Millard2012;
            }),
        ),
        (
            "velocity_cutoff_hz 3 + millard2012",
            with(&|c| {
                c.activation.velocity_cutoff_hz = 3.0;
                c.activation.curve_set = CurveSet::Millard2012;
            }),
        ),
    ]
}

/// One compared cell: (lab, candidate, model, activation r, force r, samples clamped below 0).
type Cell = (&'static str, &'static str, String, f64, f64, usize);

/// Stage `activation` re-run on `d`'s forces with each candidate; the compared cells.
fn candidate_cells(lab: &'static str, session: &Session, d: &Derived, static_trial: Option<&str>) -> Vec<Cell> {
    let mut out = Vec::new();
    for (label, mut config) in candidates() {
        if let Some(st) = static_trial {
            config.kinematics.static_trial = common::data(st).to_string_lossy().into_owned();
        }
        let o = biomcap::stages::activation::ActivationStage.run(session, d, &StageInputs::default(), &config).unwrap();
        let mut dv = d.clone();
        dv.absorb(o.derived);
        let v = validate(&signals_of(&dv), &ChannelMap::builtin());
        let acts = dv.muscle_activations.as_ref().unwrap();
        for row in v.rows.iter().filter(|r| !r.flagged()) {
            for c in row.cells_of(Quantity::Activation) {
                let fr = row.cells_of(Quantity::Force).find(|f| f.model == c.model).map_or(f64::NAN, |f| f.r);
                let below = acts
                    .clamped
                    .iter()
                    .find(|k| k.model.as_str() == c.model && k.muscle.key() == c.muscle_key)
                    .map_or(0, |k| k.below);
                out.push((lab, label, c.model.clone(), c.r, fr, below));
            }
        }
        if lab == "rajagopal" {
            println!("rajagopal: candidate {label}:");
            let (gap, stuck) = force_and_stuck(&v, &dv);
            println!(
                "rajagopal: candidate {label}: worst activation r - force r {gap:.3}, worst stuck {:.1} %",
                100.0 * stuck
            );
        }
    }
    out
}

#[test]
fn where_the_hill_inverse_loses_r_and_what_the_models_choices_change() {
    let mut cells: Vec<Cell> = Vec::new();
    let (mut lost, mut by_fv, mut by_fl) = (0, 0, 0);
    let config = Config::default();
    let mut count = |t: (usize, usize, usize)| {
        lost += t.0;
        by_fv += t.1;
        by_fl += t.2;
    };
    {
        let dir = tempfile::tempdir().unwrap();
        let (_, d, walk) = rajagopal_derived(dir.path(), Config::default().muscles.geometry);
        let v = validate(&signals_of(&d), &ChannelMap::builtin());
        count(factor_table("rajagopal", &walk, &d, &v, &config));
        cells.extend(candidate_cells("rajagopal", &walk, &d, None));
    }
    for (trial, st) in WALKS {
        let name = std::path::Path::new(trial).file_stem().unwrap().to_string_lossy().into_owned();
        let lab = if trial.contains("schreiber") { "schreiber" } else { "biomechzoo" };
        let (session, d, _) = processed(trial, st);
        let v = validate(&signals_of(&d), &ChannelMap::builtin());
        count(factor_table(&name, &session, &d, &v, &config));
        cells.extend(candidate_cells(lab, &session, &d, st));
    }
    println!(
        "channels with activation r < force r - 0.1: {lost}; leaving f_v out brings {by_fv} of them within 0.1 of the force r, leaving f_l out {by_fl}"
    );
    let mut defaults = std::collections::BTreeMap::new();
    let mut before = std::collections::BTreeMap::new();
    for (label, _) in candidates() {
        for lab in ["rajagopal", "schreiber", "biomechzoo"] {
            let med = |model: &str, force: bool| {
                let sel: Vec<f64> = cells
                    .iter()
                    .filter(|c| c.0 == lab && c.1 == label && c.2 == model)
                    .map(|c| if force { c.4 } else { c.3 })
                    .collect();
                (common::median(sel.clone()), sel.len())
            };
            let (cc, n) = med("coordination_control", false);
            let (so, _) = med("static_optimisation", false);
            let below: usize = cells.iter().filter(|c| c.0 == lab && c.1 == label).map(|c| c.5).sum();
            let gaps = cells.iter().filter(|c| c.0 == lab && c.1 == label && c.3 < c.4 - 0.1).count();
            println!(
                "{lab}: {label}: pooled median activation r coordination control {cc:.3} / static optimisation {so:.3} ({n} channels; force r {:.3} / {:.3}); cells with activation r < force r - 0.1: {gaps}; samples computed below 0: {below}",
                med("coordination_control", true).0,
                med("static_optimisation", true).0,
            );
            if label.starts_with("default") {
                defaults.insert(lab, (cc, so, n));
            }
            if label.starts_with("tendon compliant") {
                before.insert(lab, (cc, so));
            }
        }
    }
    // Measured: 53 such channels, 46 of them given back by leaving f_v out, 3 by leaving f_l out.
    assert!(lost > 0 && 2 * by_fv > lost, "{by_fv} of {lost}");
    // The default's rigid short tendons hold every lab's pooled r against all-compliant tendons
    // (measured: Rajagopal 0.504 / 0.496 against 0.499 / 0.496, the others equal).
    for (lab, (cc, so, n)) in defaults {
        assert!(n >= 9, "{lab}: {n} channels");
        let (cc0, so0) = before[lab];
        assert!(cc >= cc0 - 0.005 && so >= so0 - 0.005, "{lab}: {cc} / {so} against {cc0} / {so0}");
    }
}

/// A second-order Butterworth section (bilinear transform, prewarped), low- or high-pass.
fn biquad(cutoff: f64, rate: f64, high: bool) -> ([f64; 3], [f64; 3]) {
    let k = (std::f64::consts::PI * cutoff / rate).tan();
    let q = std::f64::consts::FRAC_1_SQRT_2;
    let norm = 1.0 / (1.0 + k / q + k * k);
    let b = if high { [norm, -2.0 * norm, norm] } else { [k * k * norm, 2.0 * k * k * norm, k * k * norm] };
    (b, [1.0, 2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm])
}

fn run_biquad(x: &[f64], (b, a): ([f64; 3], [f64; 3])) -> Vec<f64> {
    let (mut x1, mut x2, mut y1, mut y2) = (x[0], x[0], x[0], x[0]);
    if b.iter().sum::<f64>().abs() < 1e-12 {
        // High-pass: start from rest on the first sample (its steady-state output is 0).
        (y1, y2) = (0.0, 0.0);
    }
    x.iter()
        .map(|&v| {
            let y = b[0] * v + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2;
            (x2, x1, y2, y1) = (x1, v, y1, y);
            y
        })
        .collect()
}

/// Forward then backward (zero lag), with 1 s of the signal mirrored at each end against the
/// start-up transient.
fn zero_lag(x: &[f64], section: ([f64; 3], [f64; 3]), pad: usize) -> Vec<f64> {
    let pad = pad.min(x.len() - 1);
    let mut ext: Vec<f64> = (1..=pad).rev().map(|i| 2.0 * x[0] - x[i]).collect();
    ext.extend_from_slice(x);
    let last = x[x.len() - 1];
    ext.extend((1..=pad).map(|i| 2.0 * last - x[x.len() - 1 - i]));
    let mut y = run_biquad(&ext, section);
    y.reverse();
    let mut y = run_biquad(&y, section);
    y.reverse();
    y[pad..pad + x.len()].to_vec()
}

/// Item 3: stage `emg`'s envelope (what `validate emg` compares with) against one built here
/// from the raw channel with its own filters: mean removed, 4th-order zero-lag Butterworth band-pass
/// 20–450 Hz (20 Hz high-pass twice, 450 Hz low-pass where below half the rate), full-wave
/// rectified, 2nd-order zero-lag Butterworth 6 Hz low-pass, over the whole trial, normalised by
/// its maximum and taken at the envelope's frames. One walk per lab, every connected channel:
/// r and the RMS and largest difference of the two (both peak 1).
#[test]
fn emg_envelope_against_an_independent_one() {
    use biomcap::pipeline::Stage;
    let (walk, _) = common::rajagopal_walk_and_static();
    let sm = biomcap::import::import_path(&common::data(WALKS[0].0), &Default::default()).unwrap();
    let zoo = biomcap::import::import_path(&common::data(WALKS[4].0), &Default::default()).unwrap();
    let mut worst_r: f64 = 1.0;
    for (name, session) in [("rajagopal", walk), ("schreiber", sm), ("biomechzoo", zoo)] {
        let config = Config::default();
        let o = biomcap::stages::emg::EmgStage
            .run(&session, &Derived::default(), &StageInputs::default(), &config)
            .unwrap();
        let env = o.derived.emg.unwrap();
        let (mut rs, mut rms_all) = (Vec::new(), Vec::new());
        for ch in env.channels.iter().filter(|c| !c.quality.status.flagged()) {
            let raw = session.analogs.iter().find(|a| a.name == ch.name).unwrap();
            let rate = raw.time.rate.0;
            let x: Vec<f64> = raw.samples.iter().map(|v| if v.is_finite() { *v } else { 0.0 }).collect();
            let mean = x.iter().sum::<f64>() / x.len() as f64;
            let x: Vec<f64> = x.iter().map(|v| v - mean).collect();
            let pad = rate as usize;
            let hp = zero_lag(&x, biquad(20.0, rate, true), pad);
            let bp = if 450.0 < 0.5 * rate { zero_lag(&hp, biquad(450.0, rate, false), pad) } else { hp };
            let rect: Vec<f64> = bp.iter().map(|v| v.abs()).collect();
            let lp = zero_lag(&rect, biquad(6.0, rate, false), pad);
            let (mut ours, mut theirs) = (Vec::new(), Vec::new());
            for (f, (v, ok)) in ch.values.iter().zip(&ch.valid).enumerate() {
                let t = env.time.time(f).0;
                let k = ((t - raw.time.start.0) * rate).round();
                if *ok && v.is_finite() && k >= 0.0 && (k as usize) < lp.len() {
                    ours.push(*v);
                    theirs.push(lp[k as usize]);
                }
            }
            let peak = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
            let (po, pt) = (peak(&ours), peak(&theirs));
            let d: Vec<f64> = ours.iter().zip(&theirs).map(|(a, b)| a / po - b / pt).collect();
            let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
            let max = d.iter().map(|x| x.abs()).fold(0.0, f64::max);
            let r = common::finite_pearson(&ours, &theirs);
            println!(
                "{name}: {:<28} {:>6.0} Hz, {} frames: r {r:.4}, RMS difference {rms:.4}, largest {max:.3} (peak-normalised)",
                ch.name,
                rate,
                ours.len()
            );
            rs.push(r);
            rms_all.push(rms);
        }
        println!(
            "{name}: stage envelope against the independent one: median r {:.4}, median RMS difference {:.4} over {} channels; stage band-pass {:?}",
            common::median(rs.clone()),
            common::median(rms_all),
            rs.len(),
            env.band_pass
        );
        assert!(!rs.is_empty(), "{name}: no connected channel");
        worst_r = worst_r.min(rs.iter().copied().fold(1.0, f64::min));
    }
    println!("worst r of the stage envelope with the independent one: {worst_r:.4}");
    assert!(worst_r > 0.9, "{worst_r}");
}
