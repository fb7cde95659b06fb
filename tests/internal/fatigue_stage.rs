#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Stages `fatigue` and `fatigue_emg`: constant activations fail at the three-compartment
//! endurance (closed form and simulation), repetitions accumulate fatigue exactly as one long
//! series would, gaps hold the target and are flagged, `/fatigue/<model>` passes both MCAP
//! checkers, and the EMG-driven stage alone says what it needs. The runs on a real walking
//! session through the CLI are in the integration suite (`fatigue_stage`).

use super::common;

use std::collections::BTreeMap;

use biomcap::body::segments::Side;
use biomcap::fatigue::three_compartment::{
    Compartments, Joint, JointRateTable, ThreeCompartmentParams, controller_endurance, integrate_activation,
    published_endurance, simulated_endurance,
};
use biomcap::mcap_io::fatigue_channels::FatigueChannel;
use biomcap::mcap_io::{ChannelSource, FileContents, write_file};
use biomcap::muscle::{LimbModel, MuscleActivations, MuscleId, MuscleSet, MuscleTrace, SharingModel};
use biomcap::pipeline::{Config, Derived, Stage};
use biomcap::session::{Session, TimeBase};
use biomcap::stages::fatigue::{FatigueDrive, FatigueEmgStage, FatigueSet, FatigueStage, FatigueStates};
use biomcap::units::{Hz, Seconds};

const MODEL: SharingModel = SharingModel::StaticOptimisation;

fn id(name: &str, limb: LimbModel) -> MuscleId {
    MuscleId { name: name.into(), side: Side::Right, limb }
}

fn activations(rate: f64, traces: Vec<(MuscleId, Vec<f64>)>) -> Derived {
    let len = traces.first().map_or(0, |t| t.1.len());
    let set = MuscleSet {
        time: TimeBase::new(Hz(rate), Seconds(0.0), len),
        model: MODEL,
        traces: traces.into_iter().map(|(muscle, values)| MuscleTrace { muscle, values }).collect(),
    };
    Derived {
        muscle_activations: Some(MuscleActivations { sets: vec![set], ..MuscleActivations::default() }),
        ..Derived::default()
    }
}

fn run(config: &Config, d: &Derived) -> (FatigueStates, Vec<String>) {
    let out = FatigueStage.run(&Session::default(), d, &biomcap::pipeline::StageInputs::default(), config).unwrap();
    for n in &out.notes {
        println!("note: {n}");
    }
    (out.derived.fatigue.unwrap(), out.warnings)
}

/// Constant activations at 30, 50, 70 % on knee (RF), knee (VAS) and ankle (SOL) muscles: the
/// residual capacity crosses the target load at the controller model's exact endurance, within
/// one sample; the compartments stay a partition of the pool.
#[test]
fn constant_loads_fail_at_the_endurance_time() {
    let rate = 10.0;
    let n = 3000; // 300 s
    let cases = [
        ("RF", LimbModel::Thigh, 0.3, Joint::Knee),
        ("VAS", LimbModel::LowerLeg, 0.5, Joint::Knee),
        ("SOL", LimbModel::LowerLeg, 0.7, Joint::Ankle),
    ];
    let d = activations(rate, cases.iter().map(|(m, l, tl, _)| (id(m, *l), vec![*tl; n])).collect());
    let (states, warnings) = run(&Config::default(), &d);
    assert!(warnings.is_empty(), "{warnings:?}");
    let set = states.set(FatigueDrive::Activation(MODEL)).unwrap();
    assert_eq!(set.len(), n);
    let table = JointRateTable::frey_law_2012();
    for (m, l, tl, joint) in cases {
        let t = set.trace(&id(m, l)).unwrap();
        assert_eq!(t.joint, joint);
        let p = ThreeCompartmentParams::with_default_gains(table.get(joint)).unwrap();
        assert_eq!(t.params, p);
        let exact = controller_endurance(&p, tl).unwrap().unwrap().0;
        let published = published_endurance(p.rates, tl).unwrap().unwrap().0;
        let simulated = simulated_endurance(&p, tl, Hz(rate), Seconds(1000.0)).unwrap().unwrap().0;
        // Sample j is the state at (j + 1)/rate.
        let first_below = t.residual_capacity.iter().position(|rc| *rc < tl).unwrap();
        let t_fail = (first_below + 1) as f64 / rate;
        println!(
            "{m} at {tl}: stage fails at {t_fail:.2} s, controller ET {exact:.3} s, simulated {simulated:.3} s, \
             published {published:.3} s"
        );
        assert!(t_fail >= exact && t_fail - exact <= 1.0 / rate + 1e-9, "{t_fail} vs {exact}");
        assert!((simulated - exact).abs() < 0.01, "{simulated} vs {exact}");
        assert!(exact > published && exact - published < 0.5);
        // Monotone decline of the capacity while loaded, and conservation of the pool.
        assert!(t.residual_capacity.windows(2).all(|w| w[1] <= w[0] + 1e-12));
        for i in 0..n {
            let sum = t.active[i] + t.fatigued[i] + t.resting[i];
            assert!((sum - 1.0).abs() < 1e-9, "{i}: {sum}");
            assert!((t.residual_capacity[i] - (1.0 - t.fatigued[i])).abs() < 1e-9);
            assert_eq!(t.target_load[i], tl);
        }
    }
    // Higher load, earlier failure on the same joint: 30 % knee outlasts 50 % knee.
    let fail = |m: &str, l| {
        let t = set.trace(&id(m, l)).unwrap();
        let tl = t.target_load[0];
        t.residual_capacity.iter().position(|rc| *rc < tl).unwrap()
    };
    assert!(fail("RF", LimbModel::Thigh) > fail("VAS", LimbModel::LowerLeg));
}

/// A 10 s cycle (4 s at 50 %, 6 s at 0), three repetitions with 2 s rest: each repetition ends
/// more fatigued than the one before, and the result equals one long series (trial, rest zeros,
/// trial, ...) integrated in one go: the state carries over exactly.
#[test]
fn repetitions_accumulate_fatigue() {
    let rate = 20.0;
    let cycle: Vec<f64> = (0..200).map(|i| if i < 80 { 0.5 } else { 0.0 }).collect();
    let mut config = Config::default();
    config.fatigue.repetitions = 3;
    config.fatigue.rest_between_s = 2.0;
    let d = activations(rate, vec![(id("GAS", LimbModel::LowerLeg), cycle.clone())]);
    let (states, _) = run(&config, &d);
    let set = states.set(FatigueDrive::Activation(MODEL)).unwrap();
    assert_eq!((set.repetitions, set.rest_samples, set.len()), (3, 40, 600));
    assert!((set.period().0 - 12.0).abs() < 1e-12);
    let t = &set.traces[0];
    let end = |k: usize| t.fatigued[(k + 1) * 200 - 1];
    println!("M_F at the end of repetitions 1-3: {:.5} {:.5} {:.5}", end(0), end(1), end(2));
    assert!(end(1) > end(0) + 1e-4 && end(2) > end(1) + 1e-4);
    let peak = |k: usize| t.fatigued[k * 200 + 79];
    assert!(peak(1) > peak(0) && peak(2) > peak(1));

    let mut long = Vec::new();
    for k in 0..3 {
        long.extend_from_slice(&cycle);
        if k < 2 {
            long.extend(std::iter::repeat_n(0.0, 40));
        }
    }
    let p = ThreeCompartmentParams::with_default_gains(JointRateTable::frey_law_2012().get(Joint::Ankle)).unwrap();
    let whole = integrate_activation(&p, Hz(rate), &long, Compartments::fresh()).unwrap();
    for k in 0..3 {
        for j in 0..200 {
            let a = t.fatigued[k * 200 + j];
            let b = whole.fatigued[k * 240 + j];
            assert!((a - b).abs() < 1e-14, "rep {k} sample {j}: {a} vs {b}");
        }
    }
    assert!((t.final_state.fatigued - whole.final_state.fatigued).abs() < 1e-14);
    // Log times: strictly increasing, repetition k from k × 12 s.
    let ch = FatigueChannel::new(set);
    assert!((1..ch.len()).all(|i| ch.time(i).0 > ch.time(i - 1).0));
    assert!((ch.time(400).0 - 24.0).abs() < 1e-12 && (ch.time(599).0 - (24.0 + 199.0 / 20.0)).abs() < 1e-12);
}

/// NaN activations: flagged invalid (all outputs NaN), the model runs on with the last valid
/// target held, so the samples after the gap equal those of the gap-free series; never zero.
#[test]
fn nan_activations_hold_the_target() {
    let rate = 10.0;
    let clean = vec![0.6; 300];
    let mut gappy = clean.clone();
    for v in &mut gappy[100..130] {
        *v = f64::NAN;
    }
    let mut zeroed = gappy.clone();
    for v in &mut zeroed[100..130] {
        *v = 0.0;
    }
    let d = activations(
        rate,
        vec![
            (id("RF", LimbModel::Thigh), clean),
            (id("SM", LimbModel::Thigh), gappy),
            (id("VAS", LimbModel::LowerLeg), zeroed),
        ],
    );
    let (states, _) = run(&Config::default(), &d);
    let set = states.set(FatigueDrive::Activation(MODEL)).unwrap();
    let (c, g, z) = (
        set.trace(&id("RF", LimbModel::Thigh)).unwrap(),
        set.trace(&id("SM", LimbModel::Thigh)).unwrap(),
        set.trace(&id("VAS", LimbModel::LowerLeg)).unwrap(),
    );
    assert_eq!(g.invalid_samples, 30);
    for i in 100..130 {
        assert!(!g.valid[i]);
        assert!(g.residual_capacity[i].is_nan() && g.fatigued[i].is_nan() && g.target_load[i].is_nan());
    }
    for i in (0..100).chain(130..300) {
        assert!(g.valid[i]);
        assert!((g.fatigued[i] - c.fatigued[i]).abs() < 1e-15);
    }
    // Reading the gap as zero would have let the muscle recover: visibly less fatigue.
    println!("M_F at 30 s: held {:.5}, zero-filled {:.5}", g.fatigued[299], z.fatigued[299]);
    assert!(z.fatigued[299] < g.fatigued[299] - 1e-3);
}

/// Rate overrides and gains from the configuration reach the model; an unknown muscle is a
/// warning and gets no series.
#[test]
fn config_overrides_and_unknown_muscles() {
    let text =
        "[fatigue]\ndevelopment_gain_per_s = 5.0\n[fatigue.rates.knee]\nfatigue_per_s = 0.03\nrecovery_per_s = 0.003\n";
    let config = Config::from_toml(text, "test").unwrap();
    let d = activations(
        10.0,
        vec![
            (id("RF", LimbModel::Thigh), vec![0.4; 50]),
            (id("TA", LimbModel::LowerLeg), vec![0.4; 50]),
            (id("Quux", LimbModel::Thigh), vec![0.4; 50]),
        ],
    );
    let (states, warnings) = run(&config, &d);
    let set = &states.sets[0];
    assert_eq!(set.traces.len(), 2);
    let rf = set.trace(&id("RF", LimbModel::Thigh)).unwrap();
    assert_eq!((rf.params.rates.f, rf.params.rates.r, rf.params.l_d, rf.params.l_r), (0.03, 0.003, 5.0, 10.0));
    let ta = set.trace(&id("TA", LimbModel::LowerLeg)).unwrap();
    assert_eq!(ta.params.rates, JointRateTable::frey_law_2012().get(Joint::Ankle));
    assert!(warnings.iter().any(|w| w.contains("right/thigh/Quux")), "{warnings:?}");
    // Missing activations: the stage says so.
    let e = FatigueStage
        .run(&Session::default(), &Derived::default(), &biomcap::pipeline::StageInputs::default(), &config)
        .unwrap_err()
        .to_string();
    assert!(e.contains("activation"), "{e}");
}

/// `/fatigue/static_optimisation` with two repetitions and a gap, written to MCAP: both checkers
/// pass and the loader lists the channel.
#[test]
fn fatigue_channel_passes_both_checkers() {
    let mut values = vec![0.5; 100];
    values[10] = f64::NAN;
    let mut config = Config::default();
    config.fatigue.repetitions = 2;
    config.fatigue.rest_between_s = 1.0;
    let d = activations(
        50.0,
        vec![(id("GMAX", LimbModel::Thigh), values.clone()), (id("IL", LimbModel::Thigh), vec![0.2; 100])],
    );
    let (states, _) = run(&config, &d);
    let set: &FatigueSet = &states.sets[0];
    let ch = FatigueChannel::new(set);
    assert_eq!(ch.topic(), "/fatigue/static_optimisation");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fatigue.mcap");
    let sources: Vec<&dyn ChannelSource> = vec![&ch];
    let contents = FileContents { start_time_ns: 0, metadata: BTreeMap::new(), attachments: Vec::new() };
    let summary = write_file(&out, &sources, &contents).unwrap();
    assert_eq!(summary.messages, 200);
    common::check_both(&out, &["/fatigue/static_optimisation"]);
    // Read back as written: every state, parameter and the time base; the clamp count, which the
    // file does not hold, is 0; the final state is the last sample's (valid here).
    let back = biomcap::load_derived(&std::fs::read(&out).unwrap()).unwrap().fatigue.unwrap();
    assert_eq!(back.sets.len(), 1);
    let mut want = set.clone();
    for t in &mut want.traces {
        t.clamped_samples = 0;
    }
    assert_eq!(format!("{:?}", back.sets[0]), format!("{want:?}"));
    assert_eq!(back.sets[0].traces[0].invalid_samples, 1);
}

/// The EMG-driven stage run alone, with no EMG envelopes, says what it needs.
#[test]
fn fatigue_emg_stage_alone_names_what_it_needs() {
    let e = FatigueEmgStage
        .run(&Session::default(), &Derived::default(), &biomcap::pipeline::StageInputs::default(), &Config::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("EMG envelopes"), "{e}");
}
