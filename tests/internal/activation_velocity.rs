//! Issue 14: the fibre velocity the Hill inverse's force–velocity factor reads, per muscle, and
//! where it comes from.
//!
//! 1. OpenSim's own static optimisation on the Rajagopal walk (`gait/rajagopal/opensim-4.6/`):
//!    its forces through our inverse on its MuscleAnalysis lengths with the inextensible tendon
//!    it computes every capacity with (`tendon = rigid`, Millard 2012 curves) must give back its
//!    activations (a known answer); the other velocity treatments on the same forces say how far
//!    each moves the activation. The path speed `dl_MT/dt` of MuscleAnalysis (6 Hz coordinates)
//!    against ours (surrogate paths on our model coordinates), in v_max = 10 l0/s.
//! 2. Per head, on our coordination-control forces of one walk per lab: the normalised fibre
//!    velocity over the loaded frames from the path (`cos α dl_MT/dt`) and from the compliant
//!    fibre length (the default), the tendon's share (their difference, from the derivative of
//!    the per-frame force), and the force–velocity factor each gives.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::activation::rajagopal_derived;
use super::activation_emg::{WALKS, processed};
use super::common;

use biomcap::muscle::coordinates::{model_coordinates, sided};
use biomcap::muscle::curves::{ActiveCurve, DelpCurves, PassiveCurve, TendonCurve};
use biomcap::muscle::geometry::GeometryTable;
use biomcap::muscle::heads::{HeadChoices, HeadInput, ModelGeometry};
use biomcap::muscle::hill::{FibreVelocity, ForceMeaning, HillParams, InverseOptions, activation_from_force};
use biomcap::muscle::musculotendon::ankle_neutrals;
use biomcap::pipeline::{Config, Derived};
use biomcap::session::Session;
use biomcap::signal::derivative;
use biomcap::units::Hz;

const DIR: &str = "gait/rajagopal/opensim-4.6";

/// A Storage (.sto/.mot) file: column names and rows.
fn storage(rel: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(common::data(rel)).unwrap();
    let mut lines = text.lines();
    for l in lines.by_ref() {
        if l.trim() == "endheader" {
            break;
        }
    }
    let names: Vec<String> = lines.next().unwrap().split_whitespace().map(String::from).collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (names, rows)
}

fn column(names: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let k = names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[k]).collect()
}

/// The heads our EMG-mapped leg muscles are made of.
const HEADS: [&str; 15] = [
    "soleus_r",
    "gasmed_r",
    "gaslat_r",
    "tibant_r",
    "vasint_r",
    "vaslat_r",
    "vasmed_r",
    "recfem_r",
    "semimem_r",
    "glmax1_r",
    "glmax2_r",
    "glmax3_r",
    "iliacus_r",
    "psoas_r",
    "bfsh_r",
];

fn pct(mut v: Vec<f64>, q: f64) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn rms(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    (f.iter().map(|x| x * x).sum::<f64>() / f.len().max(1) as f64).sqrt()
}

/// Item 1: OpenSim's static-optimisation forces through our inverse, on OpenSim's own path
/// lengths, against OpenSim's activations.
#[test]
fn opensim_static_optimisation_activations_from_its_forces() {
    use biomcap::muscle::hill::TendonCompliance;
    let subject = GeometryTable::read(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models/opensim/rajagopal2016-walk-subject-geometry.json"),
    )
    .unwrap();
    let (fnames, frows) = storage(&format!("{DIR}/walk_StaticOptimization_force.sto"));
    let (anames, arows) = storage(&format!("{DIR}/walk_StaticOptimization_activation.sto"));
    let (lnames, lrows) = storage(&format!("{DIR}/muscle_analysis_Length.sto"));
    let ma_time = column(&lnames, &lrows, "time");
    let so_time = column(&fnames, &frows, "time");
    let rate = Hz(100.0);
    let first = ma_time.iter().position(|t| (t - so_time[0]).abs() < 1e-6).unwrap();
    let n = so_time.len();
    let variants: [(&str, TendonCompliance, FibreVelocity, ActiveCurve); 5] = [
        (
            "inextensible, millard (OpenSim SO)",
            TendonCompliance::Rigid,
            FibreVelocity::Musculotendon,
            ActiveCurve::Millard2012,
        ),
        (
            "rigid_short + compliant, millard",
            TendonCompliance::RigidShort,
            FibreVelocity::Compliant,
            ActiveCurve::Millard2012,
        ),
        (
            "rigid_short + musculotendon, millard",
            TendonCompliance::RigidShort,
            FibreVelocity::Musculotendon,
            ActiveCurve::Millard2012,
        ),
        ("inextensible, delp", TendonCompliance::Rigid, FibreVelocity::Musculotendon, ActiveCurve::Delp1990),
        (
            "rigid_short + compliant, delp (our default)",
            TendonCompliance::RigidShort,
            FibreVelocity::Compliant,
            ActiveCurve::Delp1990,
        ),
    ];
    let (mut worst_exact, mut worst_mean, mut lowest_r): (f64, f64, f64) = (0.0, 0.0, 1.0);
    println!(
        "OpenSim SO forces -> our inverse on MuscleAnalysis lengths, against OpenSim SO activations (0.45-1.80 s):"
    );
    println!(
        "head        v/vmax p5 / median / p95 (path)  | per variant: mean |a - a_OpenSim|, max |a - a_OpenSim|, r with a_OpenSim"
    );
    for head in HEADS {
        let m = subject.muscle(head).unwrap();
        let l_mt_all = column(&lnames, &lrows, head);
        let force = column(&fnames, &frows, head);
        let a_os = column(&anames, &arows, head);
        let path_v = derivative(&l_mt_all, rate).unwrap();
        let vmax = 10.0 * m.optimal_fibre_length;
        let vn: Vec<f64> = path_v[first..first + n].iter().map(|v| v / vmax).collect();
        let mut line = format!(
            "{head:<10} {:+.3} / {:+.3} / {:+.3}",
            pct(vn.clone(), 0.05),
            pct(vn.clone(), 0.5),
            pct(vn.clone(), 0.95)
        );
        for (k, (_, tendon, velocity, active)) in variants.iter().enumerate() {
            let p = HillParams {
                max_force: m.f_max,
                optimal_fibre_length: m.optimal_fibre_length,
                tendon_slack_length: m.tendon_slack_length,
                pennation: m.pennation,
                max_velocity_factor: 10.0,
                passive: PassiveCurve::Millard2012,
                tendon: TendonCurve::Millard2012,
                active: *active,
                rigid_tendon: tendon.rigid(m.tendon_slack_length, m.optimal_fibre_length),
            };
            // The path lengths are of 6 Hz coordinates already: the inextensible velocity is
            // their plain difference; the compliant one gets the stage's 6 Hz low-pass.
            let cutoff = if *velocity == FibreVelocity::Compliant { Some(Hz(6.0)) } else { None };
            let options =
                InverseOptions { velocity_cutoff: cutoff, force: ForceMeaning::Contractile, velocity: *velocity };
            // The whole-trial path for the path velocity (as OpenSim's splines), the window's
            // forces.
            let mut f = vec![f64::NAN; l_mt_all.len()];
            f[first..first + n].copy_from_slice(&force);
            let inv = activation_from_force(&p, &f, &l_mt_all, rate, options).unwrap();
            let a = &inv.activation[first..first + n];
            let err = a.iter().zip(&a_os).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            let mean = a.iter().zip(&a_os).map(|(x, y)| (x - y).abs()).sum::<f64>() / n as f64;
            let r = common::finite_pearson(a, &a_os);
            line.push_str(&format!(" | {mean:.3} {err:.3} {r:+.3}"));
            if k == 0 {
                worst_exact = worst_exact.max(err);
                worst_mean = worst_mean.max(mean);
                lowest_r = lowest_r.min(r);
            }
        }
        println!("{line}");
    }
    for (k, (name, ..)) in variants.iter().enumerate() {
        println!("variant {k}: {name}");
    }
    // Measured: r >= 0.991 on every head, the largest differences on gasmed (0.15) and glmax1
    // (0.11) at push-off and at glmax1's wrap, where OpenSim's path speed (moment arms times
    // the splined coordinates' speeds) and our difference of its lengths part on the steep
    // concentric branch.
    println!(
        "inextensible inverse of OpenSim's forces: worst mean |a - a_OpenSim| {worst_mean:.4}, worst max {worst_exact:.4}, lowest r {lowest_r:.4}"
    );
    assert!(lowest_r > 0.985, "{lowest_r}");
}

/// Per head of one muscle trace: l_MT, the head's force share, and its Hill parameters.
struct HeadSeries {
    name: String,
    hill: HillParams,
    l_mt: Vec<f64>,
    force: Vec<f64>,
}

fn head_series(session: &Session, d: &Derived, model: &str, muscle: &str, side: &str) -> Vec<HeadSeries> {
    let set = d.muscle_forces.as_ref().unwrap().sets.iter().find(|s| s.model.as_str() == model).unwrap();
    let Some(trace) = set.traces.iter().find(|t| t.muscle.name == muscle && t.muscle.key().starts_with(side)) else {
        return Vec::new();
    };
    let geometry = ModelGeometry::new(d.segments.as_deref(), session.meta.subject.body_mass).unwrap();
    let Some(heads) = geometry.heads(&trace.muscle.name, trace.muscle.side) else { return Vec::new() };
    let heads = heads.unwrap();
    let (neutral, _) = ankle_neutrals(d.segments.as_deref(), session);
    let mc = model_coordinates(
        d.segments.as_deref().unwrap_or_default(),
        d.filtered_markers.as_ref(),
        d.joint_angles.as_ref().unwrap(),
        neutral,
    );
    let a = Config::default().activation;
    let choices = HeadChoices { max_velocity_factor: a.max_velocity_factor, model_curves: false, tendon: a.tendon };
    let total: f64 = heads.iter().map(|h| h.f_max()).sum();
    let n = trace.values.len();
    heads
        .iter()
        .map(|head| {
            let coordinates = head
                .muscle
                .coordinates
                .iter()
                .map(|c| mc.on(&sided(c, trace.muscle.side), set.time).unwrap().unwrap())
                .collect();
            let input = HeadInput { head: head.clone(), coordinates };
            let mut l_mt = input.musculotendon_length();
            l_mt.resize(n, f64::NAN);
            HeadSeries {
                name: head.muscle.name.clone(),
                hill: input.hill(choices),
                l_mt,
                force: trace.values.iter().map(|v| v * head.f_max() / total).collect(),
            }
        })
        .collect()
}

/// Item 1 per head on our own forces: the normalised fibre velocity from the path and from the
/// compliant fibre length over the frames whose force is above 5 % of the head's F_max, the
/// tendon's share (path − compliant), and the median force–velocity factor of each (Delp 1990
/// curve, the default).
fn velocity_table(lab: &str, session: &Session, d: &Derived, side: &str) -> Option<(f64, f64)> {
    let c = DelpCurves::get();
    let rate = d.muscle_forces.as_ref().unwrap().sets[0].time.rate;
    let mut soleus = None;
    println!(
        "{lab}: head (tendon) loaded frames | v/vmax path p5/med/p95 | compliant p5/med/p95 | RMS tendon share | median f_v path, compliant | lengthening share path, compliant"
    );
    for muscle in ["SOL", "GAS", "TA", "VAS", "RF", "SM", "GMAX"] {
        for h in head_series(session, d, "coordination_control", muscle, side) {
            let run = |velocity| {
                activation_from_force(
                    &h.hill,
                    &h.force,
                    &h.l_mt,
                    rate,
                    InverseOptions { velocity_cutoff: Some(Hz(6.0)), force: ForceMeaning::Contractile, velocity },
                )
                .unwrap()
            };
            let (comp, path) = (run(FibreVelocity::Compliant), run(FibreVelocity::Musculotendon));
            let vmax = h.hill.max_velocity();
            let loaded: Vec<usize> = (0..h.force.len())
                .filter(|&i| h.force[i] > 0.05 * h.hill.max_force && comp.fibre_velocity[i].is_finite())
                .collect();
            let vp: Vec<f64> = loaded.iter().map(|&i| path.fibre_velocity[i] / vmax).collect();
            let vc: Vec<f64> = loaded.iter().map(|&i| comp.fibre_velocity[i] / vmax).collect();
            let share: Vec<f64> = vp.iter().zip(&vc).map(|(a, b)| a - b).collect();
            let fv = |v: &[f64]| common::median(v.iter().map(|x| c.force_velocity(*x)).collect());
            let lengthening = |v: &[f64]| v.iter().filter(|x| **x > 0.0).count() as f64 / v.len().max(1) as f64;
            if h.name == "soleus_r" {
                soleus = Some((common::median(vp.clone()), common::median(vc.clone())));
            }
            println!(
                "{lab}: {:<9} ({}) {:>4} | {:+.3}/{:+.3}/{:+.3} | {:+.3}/{:+.3}/{:+.3} | {:.3} | {:.2}, {:.2} | {:.0} %, {:.0} %",
                h.name,
                if h.hill.rigid_tendon { "rigid" } else { "compliant" },
                loaded.len(),
                pct(vp.clone(), 0.05),
                pct(vp.clone(), 0.5),
                pct(vp.clone(), 0.95),
                pct(vc.clone(), 0.05),
                pct(vc.clone(), 0.5),
                pct(vc.clone(), 0.95),
                rms(&share),
                fv(&vp),
                fv(&vc),
                100.0 * lengthening(&vp),
                100.0 * lengthening(&vc),
            );
        }
    }
    soleus
}

/// Item 1: the fibre velocity per head on one walk per lab, and the Rajagopal walk's path speed
/// against OpenSim's MuscleAnalysis.
#[test]
fn fibre_velocity_per_head_on_three_labs() {
    let dir = tempfile::tempdir().unwrap();
    let (_, d, walk) = rajagopal_derived(dir.path(), Config::default().muscles.geometry);
    // Path speed: ours (surrogates on our model coordinates, the subject's scale) against
    // MuscleAnalysis's (OpenSim's paths on its IK, 6 Hz), over the whole walk, in v_max units.
    let (lnames, lrows) = storage(&format!("{DIR}/muscle_analysis_Length.sto"));
    let ma_time = column(&lnames, &lrows, "time");
    let rate = Hz(100.0);
    let mut lowest_r: f64 = 1.0;
    println!(
        "rajagopal: path speed dl_MT/dt / v_max, ours against MuscleAnalysis: r, RMS difference, RMS of MuscleAnalysis's"
    );
    for muscle in ["SOL", "GAS", "TA", "VAS", "RF", "SM", "GMAX"] {
        for h in head_series(&walk, &d, "coordination_control", muscle, "right") {
            let ma = column(&lnames, &lrows, &h.name);
            let v_ma = derivative(&ma, rate).unwrap();
            let v_ours = derivative(&h.l_mt, rate).unwrap();
            let set_time = d.muscle_forces.as_ref().unwrap().sets[0].time;
            let vmax = h.hill.max_velocity();
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for (k, t) in ma_time.iter().enumerate() {
                let f = ((t - set_time.start.0) * set_time.rate.0).round();
                if f >= 0.0 && (f as usize) < v_ours.len() && v_ours[f as usize].is_finite() {
                    a.push(v_ours[f as usize] / vmax);
                    b.push(v_ma[k] / vmax);
                }
            }
            let diff: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x - y).collect();
            let r = common::finite_pearson(&a, &b);
            lowest_r = lowest_r.min(r);
            println!(
                "rajagopal: {:<9} r {:.3}, RMS difference {:.3}, RMS {:.3} ({} frames)",
                h.name,
                r,
                rms(&diff),
                rms(&b),
                a.len()
            );
        }
    }
    println!("rajagopal: lowest r of our path speed with MuscleAnalysis's {lowest_r:.3}");
    // Measured 0.912 (tibant) to 0.994 (semimem).
    assert!(lowest_r > 0.9, "{lowest_r}");
    let mut soleus = vec![("rajagopal right".to_string(), velocity_table("rajagopal", &walk, &d, "right"))];
    for (trial, st) in [WALKS[2], WALKS[4]] {
        let name = std::path::Path::new(trial).file_stem().unwrap().to_string_lossy().into_owned();
        let (session, d, _) = processed(trial, st);
        for side in ["right", "left"] {
            soleus.push((format!("{name} {side}"), velocity_table(&format!("{name} {side}"), &session, &d, side)));
        }
    }
    // The compliant tendon takes part of the path's lengthening off the loaded soleus on every
    // walk and side (measured medians path -> compliant: +0.046 -> +0.021 v_max Rajagopal,
    // +0.019 -> +0.003 and +0.038 -> +0.015 2014004_C4_02, +0.030 -> +0.001 and -0.069 ->
    // -0.072 HC002D06).
    for (name, s) in &soleus {
        let (path, compliant) = s.unwrap_or_else(|| panic!("{name}: no soleus"));
        println!("{name}: loaded soleus median v/v_max path {path:+.3}, compliant {compliant:+.3}");
        assert!(compliant < path, "{name}: {compliant} >= {path}");
    }
}
