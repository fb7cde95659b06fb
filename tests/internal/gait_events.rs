//! Kinematic gait events against the plate events on every gait session of shared/data with
//! plates: straight and turning overground walks (biomechZoo, PiG, opensim-core, Rajagopal,
//! Schreiber & Moissenet) and the Gait2354 treadmill trial (walking in place: Zeni's method on
//! the feet relative to the pelvis). Default configuration (`event_method = "hybrid"`).
//!
//! A plate contact is a reference for a foot's events only where the foot stands wholly on the
//! plate (its ankle over the plate's outline at the onset, its toe at the end:
//! [`biomcap::gait::plate_events::foot_over_plate`]); the others are printed apart. Measured
//! (per stride, default hybrid method) on the contacts the feet stand on: touch-down n 22,
//! median −18.4 ms, worst 47.2 ms (turns); toe-off n 22, median +10.8 ms, worst 24.3 ms.
//!
//! "Before" is the trial-wide direction of the earlier detector (`Progression::Trial`, no
//! walking-in-place branch), run in the same test: the per-stride direction must not do worse.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use std::collections::BTreeMap;

use biomcap::body::marker_model::{SegmentFrames, builtin, calibrate, compute};
use biomcap::body::segments::SegmentId;
use biomcap::dynamics::Side;
use biomcap::gait::events::{EventKind, EventMethod, Progression, compare_events, detect_events_with, plate_contacts};
use biomcap::import::{ImportOptions, import_path, import_paths};
use biomcap::pipeline::{Config, run};
use biomcap::session::Session;
use biomcap::stages::grf_estimate::gait_events;
use biomcap::stages::kinematics::condition_markers;
use biomcap::units::{Hz, Seconds};

/// The overground C3D walks with plates (straight and turning), relative to shared/data.
pub const OVERGROUND: [&str; 13] = [
    "gait/biomechzoo/HC002D/Straight/HC002D06.c3d",
    "gait/biomechzoo/HC030A/Straight/HC030A05.c3d",
    "gait/biomechzoo/HC032A/Straight/HC032A03.c3d",
    "gait/biomechzoo/HC036A/Straight/HC036A10.c3d",
    "gait/biomechzoo/HC002D/Turn/HC002D25.c3d",
    "gait/biomechzoo/HC030A/Turn/HC030A22.c3d",
    "gait/biomechzoo/HC032A/Turn/HC032A18.c3d",
    "gait/biomechzoo/HC036A/Turn/HC036A23.c3d",
    "c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d",
    "gait/opensim-core/walking2.c3d",
    "gait/opensim-core/walking5.c3d",
    "gait/schreiber-moissenet-2019/2014001/2014001_C4_05.c3d",
    "gait/schreiber-moissenet-2019/2014004/2014004_C5_01.c3d",
];

/// A C3D session and the segments the gait events are built from by default (the markers at
/// `grf_estimate.marker_cutoff_hz`).
pub fn c3d_with_segments(rel: &str) -> (Session, Vec<SegmentFrames>) {
    use biomcap::pipeline::StageName;
    let s = import_path(&common::data(rel), &ImportOptions::default()).unwrap();
    let config = Config { stages: Some(vec![StageName::Kinematics, StageName::GaitEvents]), ..Config::default() };
    let o = run(&s, &config, &biomcap::stages::registry()).unwrap();
    let segs = o.derived.estimate_segments().unwrap_or_else(|| panic!("{rel}: no segments")).to_vec();
    (s, segs)
}

/// An OpenSim trial (TRC + GRF MOT) with its static trial's calibration of `model`.
pub fn opensim_with_segments(dir: &str, stat: &str, walk: &[&str], model: &str) -> (Session, Vec<SegmentFrames>) {
    let opts = ImportOptions::default();
    let g = |f: &str| common::data(&format!("gait/{dir}/{f}"));
    let stat = import_path(&g(stat), &opts).unwrap();
    let walk = import_paths(&walk.iter().map(|f| g(f)).collect::<Vec<_>>(), &opts).unwrap();
    let model = builtin(model).unwrap().unwrap();
    let none = BTreeMap::new();
    let cal = calibrate(&model, stat.markers().unwrap(), &walk.meta.subject, &none).unwrap();
    let (filtered, _) = condition_markers(walk.markers().unwrap(), Seconds(0.1), Hz(6.0)).unwrap();
    let body = compute(&model, &filtered, &walk.meta.subject, &none, Some(&cal)).unwrap();
    (walk, body.segments)
}

pub fn gait2354() -> (Session, Vec<SegmentFrames>) {
    opensim_with_segments(
        "gait2354",
        "subject01_static.trc",
        &["subject01_walk1.trc", "subject01_walk1_grf.mot"],
        "gait2354",
    )
}

pub fn rajagopal() -> (Session, Vec<SegmentFrames>) {
    opensim_with_segments("rajagopal", "static_walk_1.trc", &["motion_capture_walk.trc", "grf_walk.mot"], "rajagopal")
}

/// Kinematic − plate differences (ms) per event kind, printed; `None` if no events.
fn differences(
    name: &str,
    session: &Session,
    segments: &[SegmentFrames],
    progression: Progression,
) -> Option<BTreeMap<&'static str, Vec<f64>>> {
    let config = Config::default();
    // The stage's events (directions, and the configuration's method), re-detected with the
    // progression asked for.
    let stage = match gait_events(session, segments, &config) {
        Ok(e) => e,
        Err(e) => {
            println!("{name}: no events ({e})");
            return None;
        }
    };
    let seg = |id: SegmentId| segments.iter().find(|s| SegmentId::from_short_name(&s.name) == Some(id)).unwrap();
    let pelvis = seg(SegmentId::LowerTrunk);
    let track: Vec<_> = (0..pelvis.time.len).map(|f| (pelvis.proximal[f] + pelvis.distal[f]) / 2.0).collect();
    let method = EventMethod::Hybrid { speed_m_s: config.grf_estimate.foot_speed_threshold_m_s };
    let events = detect_events_with(
        [seg(SegmentId::Foot(Side::Left)), seg(SegmentId::Foot(Side::Right))],
        &track,
        &pelvis.valid,
        stage.directions,
        method,
        progression,
    );
    if progression == Progression::PerStride {
        assert_eq!(events, stage, "{name}: the stage detects per stride");
    }
    let mut contacts = Vec::new();
    for p in &session.force_plates {
        contacts.extend(plate_contacts(p, session.meta.lab.vertical, config.grf_estimate.plate_threshold_n));
    }
    let feet = [seg(SegmentId::Foot(Side::Left)), seg(SegmentId::Foot(Side::Right))];
    let diffs = compare_events(&events, &contacts, 0.15, Some(feet));
    println!(
        "{name} ({progression:?}): walking {}, {} events, {} plate contacts, Δ ms {:?}",
        events.directions.forward_axis_name(),
        events.events.len(),
        contacts.len(),
        diffs
            .iter()
            .map(|d| format!(
                "{:?} {:?} {:+.1}{}",
                d.side,
                d.kind,
                d.difference_ms,
                if d.foot_on_plate { "" } else { " (foot off the plate's edge)" }
            ))
            .collect::<Vec<_>>()
    );
    // A contact the foot does not stand wholly on (its ankle off the plate at the onset or its
    // toe at the end) is no reference for the foot's events: kept apart.
    let mut out: BTreeMap<&'static str, Vec<f64>> = BTreeMap::new();
    for d in diffs {
        let key = match (d.kind, d.foot_on_plate) {
            (EventKind::TouchDown, true) => "touch-down",
            (EventKind::ToeOff, true) => "toe-off",
            (EventKind::TouchDown, false) => "touch-down, foot off the plate's edge",
            (EventKind::ToeOff, false) => "toe-off, foot off the plate's edge",
        };
        out.entry(key).or_default().push(d.difference_ms);
    }
    Some(out)
}

#[test]
fn treadmill_events_match_the_plates_within_20_ms() {
    let (s, segs) = gait2354();
    let d = differences("gait2354 (treadmill)", &s, &segs, Progression::PerStride).expect("treadmill events");
    for kind in ["touch-down", "toe-off"] {
        let v = d.get(kind).cloned().unwrap_or_default();
        assert!(!v.is_empty(), "no {kind} matched to a plate event");
        let worst = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        println!("gait2354 {kind}: n {}, worst |Δ| {worst:.1} ms", v.len());
        // Issue 16's target. With the belt velocity taken as a plain median of the feet's
        // velocities (−0.82 m/s, biased to the swing) the touch-downs were −11.3 and −20.3 ms.
        assert!(worst <= 20.0, "{kind}: {v:?}");
    }
}

/// The opensim-core walks' left touch-downs, 67 and 72 ms before their plates' onsets, are not
/// early: the left heel lands off the plate (walking2: the ankle 7 cm behind plate 2's edge at
/// the onset, walking5: 5 cm beyond plate 1's), the force rises slowly as the foot rolls onto it
/// (82 N 10 ms after the onset where a heel strike on the plate gives 100–260 N) with the CoP at
/// the edge, so the plate's onset is late. Every event of those walks on a plate the foot stands
/// on is within 20 ms (walking5's right foot: +6.2 and +14.8 ms).
#[test]
fn opensim_walks_early_touch_downs_are_heels_off_the_plate() {
    for rel in ["gait/opensim-core/walking2.c3d", "gait/opensim-core/walking5.c3d"] {
        let (s, segs) = c3d_with_segments(rel);
        let d = differences(rel, &s, &segs, Progression::PerStride).expect("events");
        let off = d.get("touch-down, foot off the plate's edge").cloned().unwrap_or_default();
        assert!(off.iter().any(|x| *x < -60.0), "{rel}: the early touch-down is not on an off-edge contact: {d:?}");
        for kind in ["touch-down", "toe-off"] {
            for x in d.get(kind).cloned().unwrap_or_default() {
                assert!(x.abs() <= 20.0, "{rel} {kind}: {x:+.1} ms on a plate the foot stands on");
            }
        }
    }
}

#[test]
fn overground_events_do_not_get_worse() {
    let mut sessions: Vec<(String, Session, Vec<SegmentFrames>)> = OVERGROUND
        .iter()
        .map(|r| {
            let (s, g) = c3d_with_segments(r);
            (r.to_string(), s, g)
        })
        .collect();
    let (s, g) = rajagopal();
    sessions.push(("gait/rajagopal".into(), s, g));
    // (progression, subset, kind) → (n, median |Δ|)
    let mut med = BTreeMap::new();
    for progression in [Progression::Trial, Progression::PerStride] {
        let mut all: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        let mut turns: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
        for (name, s, segs) in &sessions {
            let d = differences(name, s, segs, progression).unwrap_or_else(|| panic!("{name}: no events"));
            for (k, v) in d {
                all.entry(k).or_default().extend(v.iter().copied());
                if name.contains("/Turn/") {
                    turns.entry(k).or_default().extend(v);
                }
            }
        }
        for (label, set) in [("all", &all), ("turns", &turns)] {
            for (k, v) in set {
                let abs: Vec<f64> = v.iter().map(|x| x.abs()).collect();
                println!(
                    "{progression:?} {label} {k}: n {}, median Δ {:+.1} ms, median |Δ| {:.1} ms, worst |Δ| {:.1} ms",
                    v.len(),
                    common::median(v.clone()),
                    common::median(abs.clone()),
                    abs.iter().fold(0.0f64, |m, x| m.max(*x))
                );
                med.insert((progression == Progression::PerStride, label, *k), (v.len(), common::median(abs)));
            }
        }
    }
    for label in ["all", "turns"] {
        for k in ["touch-down", "toe-off"] {
            let (n0, before) = med[&(false, label, k)];
            let (n1, after) = med[&(true, label, k)];
            println!("{label} {k}: before n {n0} median |Δ| {before:.1} ms, after n {n1} median |Δ| {after:.1} ms");
            assert!(n1 >= n0, "{label} {k}: fewer plate events matched ({n1} < {n0})");
            assert!(after <= before + 0.5, "{label} {k}: worse ({after:.1} > {before:.1} ms)");
        }
    }
}
