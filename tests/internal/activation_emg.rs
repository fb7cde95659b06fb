//! Issue 14's diagnosis: why the activations do not follow the EMG on the Schreiber–Moissenet
//! and biomechZoo walks. Each walk is processed as `biomcap process` does it (the static trial
//! where the session has one), then, per connected EMG channel and sharing model:
//! - activation r at lag 0 and at the best EMG lead (0–100 ms) with the lead,
//! - force r at lag 0 and at its best lead (is the fault in the Hill inverse or upstream?),
//! - the share of the compared frames where the activation sits clamped at 0 or at 1,
//! - the fibre length range of each head over the loaded frames (l_M / l0).
//!
//! The timing checks (one time base for analog and point channels, a zero-lag envelope) are in
//! `emg_sync`; here the frames compared and the muscle model's inputs are examined.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use biomcap::emg::channel_map::ChannelMap;
use biomcap::import::{ImportOptions, import_path};
use biomcap::muscle::coordinates::{model_coordinates, sided};
use biomcap::muscle::heads::ModelGeometry;
use biomcap::muscle::heads::{HeadInput, lumped_activation};
use biomcap::muscle::hill::InverseOptions;
use biomcap::muscle::musculotendon::ankle_neutrals;
use biomcap::pipeline::{Config, Derived};
use biomcap::units::Hz;
use biomcap::validate::emg::{EmgValidation, Quantity, signals_of, validate};

/// The Hill set-up before issue 14's curve and tendon choices (Delp 1990 curves, compliant
/// tendons, v_max 10 l0/s).
const DELP_COMPLIANT: biomcap::muscle::heads::HeadChoices = biomcap::muscle::heads::HeadChoices {
    max_velocity_factor: 10.0,
    model_curves: false,
    tendon: biomcap::muscle::hill::TendonCompliance::Compliant,
};

/// The 8 other-lab walks: (trial, static trial or none).
pub(super) const WALKS: [(&str, Option<&str>); 8] = [
    (
        "gait/schreiber-moissenet-2019/2014001/2014001_C4_05.c3d",
        Some("gait/schreiber-moissenet-2019/2014001/2014001_ST.c3d"),
    ),
    (
        "gait/schreiber-moissenet-2019/2014001/2014001_C5_01.c3d",
        Some("gait/schreiber-moissenet-2019/2014001/2014001_ST.c3d"),
    ),
    (
        "gait/schreiber-moissenet-2019/2014004/2014004_C4_02.c3d",
        Some("gait/schreiber-moissenet-2019/2014004/2014004_ST.c3d"),
    ),
    (
        "gait/schreiber-moissenet-2019/2014004/2014004_C5_01.c3d",
        Some("gait/schreiber-moissenet-2019/2014004/2014004_ST.c3d"),
    ),
    ("gait/biomechzoo/HC002D/Straight/HC002D06.c3d", None),
    ("gait/biomechzoo/HC030A/Straight/HC030A05.c3d", None),
    ("gait/biomechzoo/HC032A/Straight/HC032A03.c3d", None),
    ("gait/biomechzoo/HC036A/Straight/HC036A10.c3d", None),
];

/// Processes one walk as `process` does (default stages, the static trial configured).
pub(super) fn processed(trial: &str, static_trial: Option<&str>) -> (biomcap::session::Session, Derived, Vec<String>) {
    let mut session = import_path(&common::data(trial), &ImportOptions::default()).unwrap();
    let mut config = Config::default();
    if let Some(st) = static_trial {
        config.kinematics.static_trial = common::data(st).to_string_lossy().into_owned();
    }
    let run = biomcap::process::run_stages_on(&mut session, &config, &biomcap::stages::registry()).unwrap();
    let mut messages = run.warnings.clone();
    messages.extend(run.notes.iter().cloned());
    (session, run.derived, messages)
}

/// The inverse of one muscle of `model` recomputed, per frame of its set, with the shared force
/// read as the tendon force (the reading before the contractile one): as is, and with one step left out (isometric: g(v) = 1; no passive force;
/// rigid tendon), to see which step moves the activation away from the force.
#[derive(Default)]
struct Variants {
    start: f64,
    rate: f64,
    full: Vec<f64>,
    isometric: Vec<f64>,
    no_passive: Vec<f64>,
    rigid: Vec<f64>,
}

fn variants(session: &biomcap::session::Session, d: &Derived, model: &str, key: &str) -> Variants {
    use biomcap::muscle::curves::DelpCurves;
    use biomcap::muscle::hill::{FibreState, HillParams, activation_sample, fibre_state};
    let forces = d.muscle_forces.as_ref().unwrap();
    let Some(set) = forces.sets.iter().find(|s| s.model.as_str() == model) else { return Variants::default() };
    let Some(trace) = set.traces.iter().find(|t| t.muscle.key() == key) else { return Variants::default() };
    let geometry = ModelGeometry::new(d.segments.as_deref(), session.meta.subject.body_mass).unwrap();
    let Some(heads) = geometry.heads(&trace.muscle.name, trace.muscle.side) else { return Variants::default() };
    let heads = heads.unwrap();
    let (neutral, _) = ankle_neutrals(d.segments.as_deref(), session);
    let mc = model_coordinates(
        d.segments.as_deref().unwrap_or_default(),
        d.filtered_markers.as_ref(),
        d.joint_angles.as_ref().unwrap(),
        neutral,
    );
    let n = trace.values.len();
    let total: f64 = heads.iter().map(|h| h.f_max()).sum();
    let mut out = Variants {
        start: set.time.start.0,
        rate: set.time.rate.0,
        full: vec![0.0; n],
        isometric: vec![0.0; n],
        no_passive: vec![0.0; n],
        rigid: vec![0.0; n],
    };
    for head in &heads {
        let mut coordinates = Vec::new();
        for c in &head.muscle.coordinates {
            let Some(values) = mc.on(&sided(c, trace.muscle.side), set.time).unwrap() else {
                return Variants::default();
            };
            coordinates.push(values);
        }
        let input = HeadInput { head: head.clone(), coordinates };
        let share = head.f_max() / total;
        let p = input.hill(DELP_COMPLIANT);
        let mut l_mt = input.musculotendon_length();
        l_mt.resize(n, f64::NAN);
        let f: Vec<f64> = trace.values.iter().map(|v| v * share).collect();
        let states: Vec<Option<FibreState>> = (0..n).map(|i| fibre_state(&p, f[i], l_mt[i])).collect();
        let lm: Vec<f64> = states.iter().map(|s| s.map_or(f64::NAN, |s| s.length)).collect();
        let v = biomcap::muscle::musculotendon::fibre_velocity(&lm, set.time.rate, Some(Hz(6.0))).unwrap();
        let rigid_states: Vec<Option<FibreState>> = (0..n)
            .map(|i| {
                let (length, cos_pennation) = p.fibre_from_projection(l_mt[i] - p.tendon_slack_length)?;
                f[i].is_finite().then_some(FibreState { length, cos_pennation })
            })
            .collect();
        let lr: Vec<f64> = rigid_states.iter().map(|s| s.map_or(f64::NAN, |s| s.length)).collect();
        let vr = biomcap::muscle::musculotendon::fibre_velocity(&lr, set.time.rate, Some(Hz(6.0))).unwrap();
        let zero_passive = |p: &HillParams, f: f64, s: FibreState, v: f64| {
            let c = DelpCurves::get();
            let l = s.length / p.optimal_fibre_length;
            let cap = p.max_force * c.active_force_length(l) * c.force_velocity(v / p.max_velocity());
            (f / s.cos_pennation / cap).clamp(0.0, 1.0)
        };
        for i in 0..n {
            let Some(s) = states[i] else {
                for x in [&mut out.full, &mut out.isometric, &mut out.no_passive] {
                    x[i] = f64::NAN;
                }
                if rigid_states[i].is_none() {
                    out.rigid[i] = f64::NAN;
                }
                continue;
            };
            out.full[i] += share * activation_sample(&p, f[i], s, v[i]).value();
            out.isometric[i] += share * activation_sample(&p, f[i], s, 0.0).value();
            out.no_passive[i] += share * zero_passive(&p, f[i], s, v[i]);
            out.rigid[i] += rigid_states[i].map_or(f64::NAN, |r| share * activation_sample(&p, f[i], r, vr[i]).value());
        }
    }
    out
}

/// r of `values` (per frame from `v.start` at `v.rate`) with the envelope of `series` (t, a, e).
fn r_with(v: &Variants, values: &[f64], series: &[(f64, f64, f64)]) -> f64 {
    let (mut a, mut e) = (Vec::new(), Vec::new());
    for (t, _, env) in series {
        let k = ((t - v.start) * v.rate).round();
        if k >= 0.0 && (k as usize) < values.len() {
            a.push(values[k as usize]);
            e.push(*env);
        }
    }
    common::finite_pearson(&a, &e)
}

/// Per head of `muscle` (e.g. `right/lower_leg/SOL`): (head, min, max of l_M/l0 over the frames
/// with a force, frames out of the fitted range or without a fibre).
fn fibre_ranges(session: &biomcap::session::Session, d: &Derived, key: &str) -> Vec<(String, f64, f64, usize)> {
    let forces = d.muscle_forces.as_ref().unwrap();
    let Some(set) = forces.sets.first() else { return Vec::new() };
    let Some(trace) = set.traces.iter().find(|t| t.muscle.key() == key) else { return Vec::new() };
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
    let mut inputs = Vec::new();
    for head in &heads {
        let mut coordinates = Vec::new();
        for c in &head.muscle.coordinates {
            let Some(values) = mc.on(&sided(c, trace.muscle.side), set.time).unwrap() else { return Vec::new() };
            coordinates.push(values);
        }
        inputs.push(HeadInput { head: head.clone(), coordinates });
    }
    let inv = lumped_activation(
        &inputs,
        &trace.values,
        set.time.rate,
        InverseOptions {
            velocity_cutoff: Some(Hz(6.0)),
            force: biomcap::muscle::hill::ForceMeaning::Contractile,
            velocity: biomcap::muscle::hill::FibreVelocity::Compliant,
        },
        DELP_COMPLIANT,
    )
    .unwrap();
    heads
        .iter()
        .zip(&inv.normalised_fibre_length)
        .map(|(h, l)| {
            let loaded: Vec<f64> =
                l.iter().zip(&trace.values).filter(|(_, f)| f.is_finite()).map(|(l, _)| *l).collect();
            let lost = loaded.iter().filter(|l| !l.is_finite()).count();
            let fin = loaded.iter().filter(|l| l.is_finite());
            let lo = fin.clone().copied().fold(f64::INFINITY, f64::min);
            let hi = fin.copied().fold(f64::NEG_INFINITY, f64::max);
            (h.muscle.name.clone(), lo, hi, lost)
        })
        .collect()
}

/// Issue 14 item 3, do the stuck or clamped activations come from scaling to the subject? The
/// inverse of `key`'s shared force (`model`) redone with the heads as scaled (lengths by the
/// segment ratios, forces by the mass ratio^(2/3)), with the model's forces, with the model's
/// lengths, and with neither: per variant the share of frames with force above 5 % of the
/// subject's F_max whose activation sits at 0 or 1, and the fibre range (l_M/l0, min–max over
/// the heads and those frames).
fn stuck_by_scaling(session: &biomcap::session::Session, d: &Derived, model: &str, key: &str) -> Vec<(f64, f64, f64)> {
    let forces = d.muscle_forces.as_ref().unwrap();
    let Some(set) = forces.sets.iter().find(|s| s.model.as_str() == model) else { return Vec::new() };
    let Some(trace) = set.traces.iter().find(|t| t.muscle.key() == key) else { return Vec::new() };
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
    let mut coordinates = Vec::new();
    for head in &heads {
        let mut c = Vec::new();
        for name in &head.muscle.coordinates {
            let Some(values) = mc.on(&sided(name, trace.muscle.side), set.time).unwrap() else { return Vec::new() };
            c.push(values);
        }
        coordinates.push(c);
    }
    let threshold = 0.05 * heads.iter().map(|h| h.f_max()).sum::<f64>();
    let mut out = Vec::new();
    for (model_forces, model_lengths) in [(false, false), (true, false), (false, true), (true, true)] {
        let inputs: Vec<HeadInput> = heads
            .iter()
            .zip(&coordinates)
            .map(|(h, c)| {
                let mut head = h.clone();
                if model_forces {
                    head.force_scale = 1.0;
                }
                if model_lengths {
                    head.length_scale = 1.0;
                }
                HeadInput { head, coordinates: c.clone() }
            })
            .collect();
        let inv = lumped_activation(
            &inputs,
            &trace.values,
            set.time.rate,
            InverseOptions {
                velocity_cutoff: Some(Hz(6.0)),
                force: biomcap::muscle::hill::ForceMeaning::Contractile,
                velocity: biomcap::muscle::hill::FibreVelocity::Compliant,
            },
            biomcap::muscle::heads::HeadChoices {
                max_velocity_factor: 10.0,
                model_curves: false,
                tendon: biomcap::muscle::hill::TendonCompliance::RigidShort,
            },
        )
        .unwrap();
        let (mut strong, mut stuck) = (0usize, 0usize);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (f, force) in trace.values.iter().enumerate() {
            let a = inv.activation[f];
            if !(force.is_finite() && *force > threshold && a.is_finite()) {
                continue;
            }
            strong += 1;
            stuck += usize::from(a <= 0.0 || a >= 1.0);
            for l in inv.normalised_fibre_length.iter().map(|h| h[f]).filter(|l| l.is_finite()) {
                lo = lo.min(l);
                hi = hi.max(l);
            }
        }
        out.push((stuck as f64 / strong.max(1) as f64, lo, hi));
    }
    out
}

/// One printed row per connected channel and model; returns (model, activation r, force r).
fn table(name: &str, session: &biomcap::session::Session, d: &Derived, v: &EmgValidation) -> Vec<(String, f64, f64)> {
    let mut out = Vec::new();
    println!(
        "{name}: {:<26} {:<22} {:>5} | activation r0 / best (lead) | force r0 / best (lead) | at 0 / at 1 | r0, shared force read as tendon force: as before, isometric, no passive, rigid tendon | l_M/l0 per head",
        "channel", "model", "n"
    );
    for row in v.rows.iter().filter(|r| !r.flagged()) {
        for act in row.cells_of(Quantity::Activation) {
            let force = row.cells_of(Quantity::Force).find(|c| c.model == act.model);
            let (fr, fb, fl) = force.map_or((f64::NAN, f64::NAN, f64::NAN), |f| (f.r, f.r_best, f.lead_s));
            let n = act.series.len().max(1) as f64;
            let zero = act.series.iter().filter(|s| s.1 == 0.0).count() as f64 / n;
            let one = act.series.iter().filter(|s| s.1 == 1.0).count() as f64 / n;
            let heads = fibre_ranges(session, d, &act.muscle_key)
                .iter()
                .map(|(h, lo, hi, lost)| {
                    format!("{h} {lo:.2}-{hi:.2}{}", if *lost > 0 { format!(" ({lost} lost)") } else { String::new() })
                })
                .collect::<Vec<_>>()
                .join(", ");
            let var = variants(session, d, &act.model, &act.muscle_key);
            let rv = [&var.full, &var.isometric, &var.no_passive, &var.rigid]
                .map(|x| format!("{:+.2}", r_with(&var, x, &act.series)))
                .join(" ");
            println!(
                "{name}: {:<26} {:<22} {:>5} | {:+.2} / {:+.2} ({:>3.0} ms) | {:+.2} / {:+.2} ({:>3.0} ms) | {:>3.0} % / {:>3.0} % | {rv} | {heads}",
                row.channel,
                act.model,
                act.samples,
                act.r,
                act.r_best,
                act.lead_s * 1000.0,
                fr,
                fb,
                fl * 1000.0,
                zero * 100.0,
                one * 100.0,
            );
            let by_scaling = stuck_by_scaling(session, d, &act.model, &act.muscle_key)
                .iter()
                .zip(["as scaled", "model forces", "model lengths", "neither scaled"])
                .map(|((share, lo, hi), what)| format!("{what} {:.0} % ({lo:.2}-{hi:.2})", share * 100.0))
                .collect::<Vec<_>>()
                .join(", ");
            println!(
                "{name}: {} {}: stuck at 0 or 1 where force > 5 % F_max (l_M/l0 there): {by_scaling}",
                row.channel, act.model
            );
            out.push((act.model.clone(), act.r, fr));
        }
    }
    out
}

/// The configurations compared on the same kinematics and kinetics: the default, then one
/// change each (printed before/after as pooled medians).
fn stage_variants(base: Config) -> Vec<(&'static str, Config)> {
    use biomcap::muscle::hill::FibreVelocity;
    use biomcap::pipeline::config::MusculotendonGeometry;
    let mut velocity = base.clone();
    velocity.activation.fibre_velocity = FibreVelocity::Musculotendon;
    let mut arms = base.clone();
    arms.muscles.geometry = MusculotendonGeometry::Opensim;
    let mut both = arms.clone();
    both.activation.fibre_velocity = FibreVelocity::Musculotendon;
    let mut unfiltered = base.clone();
    unfiltered.activation.velocity_cutoff_hz = 20.0;
    vec![
        ("default", base),
        ("activation.velocity_cutoff_hz 20", unfiltered),
        ("activation.fibre_velocity musculotendon", velocity),
        ("muscles.geometry opensim", arms),
        ("both", both),
    ]
}

/// Per variant of [`stage_variants`]: stages `muscles` and `activation` re-run on `d`'s
/// kinematics and kinetics, and per compared channel (lab, variant and quantity, model, r).
fn variant_rows(
    session: &biomcap::session::Session,
    d: &Derived,
    static_trial: Option<&str>,
    lab: &str,
    walk: &str,
) -> Vec<(String, String, String, f64, f64)> {
    use biomcap::pipeline::Stage;
    let mut out = Vec::new();
    let mut base = Config::default();
    if let Some(st) = static_trial {
        base.kinematics.static_trial = common::data(st).to_string_lossy().into_owned();
    }
    for (label, config) in stage_variants(base) {
        let mut dv = d.clone();
        let stages: [&dyn Stage; 2] =
            [&biomcap::stages::muscles::Muscles, &biomcap::stages::activation::ActivationStage];
        for stage in stages {
            let o = stage.run(session, &dv, &biomcap::pipeline::StageInputs::default(), &config).unwrap();
            dv.absorb(o.derived);
        }
        let v = validate(&signals_of(&dv), &ChannelMap::builtin());
        if label == "default" || label == "muscles.geometry opensim" {
            // Per channel and model: activation r and force r at lag 0 (issue 14, act3).
            for row in v.rows.iter().filter(|r| !r.flagged()) {
                for a in row.cells_of(Quantity::Activation) {
                    let f = row.cells_of(Quantity::Force).find(|c| c.model == a.model).map_or(f64::NAN, |c| c.r);
                    println!(
                        "{lab}: {walk}: variant {label}: {:<26} {:<22} activation r {:+.2}, force r {:+.2}",
                        row.channel, a.model, a.r, f
                    );
                }
            }
        }
        for row in v.rows.iter().filter(|r| !r.flagged()) {
            for (q, what) in
                [(Quantity::Activation, "activation"), (Quantity::Excitation, "excitation"), (Quantity::Force, "force")]
            {
                for c in row.cells_of(q) {
                    out.push((lab.to_string(), format!("{label}: {what}"), c.model.clone(), c.r, c.lead_s));
                }
            }
        }
    }
    out
}

/// The per-channel diagnosis table of the 8 other-lab walks, and the per-session medians.
#[test]
fn other_lab_walks_activation_against_emg_per_channel() {
    let mut pooled: Vec<(String, String, f64, f64)> = Vec::new();
    let mut by_variant: Vec<(String, String, String, f64, f64)> = Vec::new();
    // Activations clamped below 0 (asserted after the figures are printed) of how many samples.
    let mut below_zero: Vec<(String, usize)> = Vec::new();
    let mut compared_samples = 0usize;
    for (trial, st) in WALKS {
        let name = std::path::Path::new(trial).file_stem().unwrap().to_string_lossy().into_owned();
        let (session, d, messages) = processed(trial, st);
        // The subject's scales (issue 14, item 3): length ratio per segment and side, force ratio.
        let g = ModelGeometry::new(d.segments.as_deref(), session.meta.subject.body_mass).unwrap();
        println!(
            "{name}: body mass {:?} kg; force scale leg {:.3}; length ratios left {:?}, right {:?}",
            session.meta.subject.body_mass, g.force_scale_leg, g.segment_ratio[0], g.segment_ratio[1]
        );
        let lab = if trial.contains("schreiber") { "schreiber" } else { "biomechzoo" };
        by_variant.extend(variant_rows(&session, &d, st, lab, &name));
        for m in messages.iter().filter(|m| m.contains("ground reaction") || m.contains("frames with plane")) {
            println!("{name}: {m}");
        }
        let v = validate(&signals_of(&d), &ChannelMap::builtin());
        let rows = table(&name, &session, &d, &v);
        // The shared force is the contractile force (passive force added on top): almost no
        // compared sample computes an activation below 0 any more (before: 40-80 % of the soleus
        // and gastrocnemius frames, the passive force exceeding the shared force). Since the
        // model pelvis lost the generic markers' 5.87° tilt (hip flexion ~6° larger, closer to
        // OpenSim's), one sample of 2014001_C5_01's semimembranosus (coordination control) is:
        // the longer hamstring's passive force exceeds its shared force there.
        let acts = d.muscle_activations.as_ref().unwrap();
        for row in v.rows.iter().filter(|r| !r.flagged()) {
            for c in row.cells_of(Quantity::Activation) {
                compared_samples += c.samples;
                let clamp = acts.clamped.iter().find(|k| k.model.as_str() == c.model && k.muscle.key() == c.muscle_key);
                let below = clamp.map_or(0, |k| k.below);
                if below > 0 {
                    println!("{name}: {} {}: {below} samples below 0", c.model, c.muscle_key);
                    below_zero.push((format!("{name}: {} {}", c.model, c.muscle_key), below));
                }
            }
        }
        for (model, a, f) in rows {
            pooled.push((lab.into(), model, a, f));
        }
        for m in &v.models {
            let act: Vec<f64> = v
                .rows
                .iter()
                .filter(|r| !r.flagged())
                .flat_map(|r| r.cells_of(Quantity::Activation))
                .filter(|c| &c.model == m)
                .map(|c| c.r)
                .collect();
            println!("{name}: {m}: median activation r {:.3} over {} channels", common::median(act.clone()), act.len());
        }
    }
    for lab in ["schreiber", "biomechzoo"] {
        let mut labels: Vec<&str> = Vec::new();
        for p in &by_variant {
            if !labels.contains(&p.1.as_str()) {
                labels.push(&p.1);
            }
        }
        for label in labels {
            let med = |m: &str, lead: bool| {
                common::median(
                    by_variant
                        .iter()
                        .filter(|p| p.0 == lab && p.1 == label && p.2 == m)
                        .map(|p| if lead { p.4 * 1000.0 } else { p.3 })
                        .collect(),
                )
            };
            println!(
                "{lab}: variant {label}: pooled median r coordination control {:.3} / static optimisation {:.3} (median best EMG lead {:.0} / {:.0} ms)",
                med("coordination_control", false),
                med("static_optimisation", false),
                med("coordination_control", true),
                med("static_optimisation", true)
            );
        }
        for m in ["coordination_control", "static_optimisation"] {
            let sel: Vec<&(String, String, f64, f64)> = pooled.iter().filter(|p| p.0 == lab && p.1 == m).collect();
            let (a, f) =
                (common::median(sel.iter().map(|p| p.2).collect()), common::median(sel.iter().map(|p| p.3).collect()));
            println!("{lab}: {m}: pooled median activation r {a:.3}, force r {f:.3} ({} channels)", sel.len());
            // Measured before the model's own curves and the contractile reading: -0.11 / -0.06
            // (Schreiber-Moissenet), -0.10 / -0.05 (biomechZoo); now 0.14-0.27. Issue 14's
            // targets (0.6, 0.5) are not met: the force r (0.31-0.43) bounds what the inverse
            // can reach, and VAS, RF and the hamstrings' forces do not follow their EMG.
            assert!(a > 0.1, "{lab}: {m}: pooled median activation r {a}");
            assert!(sel.len() >= 17, "{lab}: {m}: {} channels", sel.len());
        }
    }
    let below: usize = below_zero.iter().map(|b| b.1).sum();
    println!("activations clamped below 0: {below} of {compared_samples} compared samples: {below_zero:?}");
    assert!(below * 1000 <= compared_samples, "{below} of {compared_samples} samples below 0: {below_zero:?}");
}

/// Per frame of one plantarflexor channel (the first coordination-control head): the shared
/// force, the path length and its speed, the compliant fibre length and velocity, the
/// force–length and force–velocity factors, the activation and the EMG envelope; to see where
/// the inverse's fibre velocity moves the activation off the force.
#[test]
fn plantarflexor_fibre_velocity_per_frame() {
    use biomcap::muscle::curves::DelpCurves;
    use biomcap::muscle::hill::{FibreVelocity, ForceMeaning};
    let cases = [
        ("gait/schreiber-moissenet-2019/2014004/2014004_C4_02.c3d", WALKS[2].1, "R_soleus"),
        ("gait/schreiber-moissenet-2019/2014004/2014004_C4_02.c3d", WALKS[2].1, "R_gastrocnemius_medialis"),
    ];
    for (trial, st, channel) in cases {
        let (session, d, _) = processed(trial, st);
        let v = validate(&signals_of(&d), &ChannelMap::builtin());
        let row = v.rows.iter().find(|r| r.channel == channel).unwrap();
        let cell = row.cells_of(Quantity::Activation).find(|c| c.model == "coordination_control").unwrap();
        let forces = d.muscle_forces.as_ref().unwrap();
        let set = forces.sets.iter().find(|s| s.model.as_str() == "coordination_control").unwrap();
        let trace = set.traces.iter().find(|t| t.muscle.key() == cell.muscle_key).unwrap();
        let geometry = ModelGeometry::new(d.segments.as_deref(), session.meta.subject.body_mass).unwrap();
        let heads = geometry.heads(&trace.muscle.name, trace.muscle.side).unwrap().unwrap();
        let (neutral, _) = ankle_neutrals(d.segments.as_deref(), &session);
        let mc = model_coordinates(
            d.segments.as_deref().unwrap_or_default(),
            d.filtered_markers.as_ref(),
            d.joint_angles.as_ref().unwrap(),
            neutral,
        );
        let head = &heads[0];
        let coordinates: Vec<Vec<f64>> = head
            .muscle
            .coordinates
            .iter()
            .map(|c| mc.on(&sided(c, trace.muscle.side), set.time).unwrap().unwrap())
            .collect();
        let input = HeadInput { head: head.clone(), coordinates };
        let p = input.hill(DELP_COMPLIANT);
        let total: f64 = heads.iter().map(|h| h.f_max()).sum();
        let f: Vec<f64> = trace.values.iter().map(|v| v * head.f_max() / total).collect();
        let l_mt = input.musculotendon_length();
        let run = |velocity| {
            biomcap::muscle::hill::activation_from_force(
                &p,
                &f,
                &l_mt,
                set.time.rate,
                InverseOptions { velocity_cutoff: Some(Hz(6.0)), force: ForceMeaning::Contractile, velocity },
            )
            .unwrap()
        };
        let (comp, path) = (run(FibreVelocity::Compliant), run(FibreVelocity::Musculotendon));
        // No sign or unit fault in the differenced velocity: where the path moves faster than
        // 0.05 v_max, the compliant fibre velocity has the path's sign on nearly every frame (the
        // tendon's stretch rate only takes part of the path's speed at these forces).
        let (mut fast, mut same) = (0usize, 0usize);
        for (vc, vp) in comp.fibre_velocity.iter().zip(&path.fibre_velocity) {
            if vc.is_finite() && vp.abs() > 0.05 * p.max_velocity() {
                fast += 1;
                same += usize::from(vc.signum() == vp.signum());
            }
        }
        println!("{channel}: compliant velocity with the path's sign on {same} of {fast} fast frames");
        assert!(fast >= 20 && same as f64 >= 0.9 * fast as f64, "{channel}: {same} of {fast}");
        let c = DelpCurves::get();
        println!(
            "{channel} {} F_max {:.0} N, l0 {:.4} m, ls {:.4} m; t, F/F_max, l_MT, l_M/l0, v_M/v_max compliant, path, f_l, f_v compliant, a compliant, a path, EMG",
            head.muscle.name, p.max_force, p.optimal_fibre_length, p.tendon_slack_length
        );
        for &(t, _, e) in &cell.series {
            let k = ((t - set.time.start.0) * set.time.rate.0).round() as usize;
            let lm = comp.fibre_length[k] / p.optimal_fibre_length;
            let vc = comp.fibre_velocity[k] / p.max_velocity();
            println!(
                "{t:.2} {:.3} {:.4} {lm:.3} {vc:+.3} {:+.3} {:.3} {:.3} {:.3} {:.3} {e:.3}",
                f[k] / p.max_force,
                l_mt[k],
                path.fibre_velocity[k] / p.max_velocity(),
                c.active_force_length(lm),
                c.force_velocity(vc),
                comp.activation[k],
                path.activation[k],
            );
        }
    }
}
