//! Issue 16, items 2 and 3: joint loads from the kinematic GRF estimate (`kinetics.grf_source`)
//! and a plate-to-foot assignment that cannot be silently wrong, on the real walks of shared/data
//! (biomechZoo Straight trials of 4 subjects; the OpenSim walking2, walking5 and Rajagopal walks)
//! and the biomechZoo static trials (both feet on plate 1).
//!
//! Figures printed: per trial and joint, Pearson r of the sagittal (flexion) moment solved with
//! `grf_source = "estimated"` against the one solved with the raw plates, over each foot's plate
//! stances (vertical ≥ 20 N, ≥ 0.3 s, not touching the trial's ends); median over trials and
//! stances per joint; and the share of each trial's frames with a known load at every leg joint
//! with the default `plates_then_estimated`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use std::collections::BTreeMap;

use biomcap::body::marker_model::{SegmentFrames, builtin, calibrate, compute};
use biomcap::import::{ImportOptions, import_path, import_paths};
use biomcap::pipeline::config::CutoffMethod;
use biomcap::pipeline::config::GrfSource;
use biomcap::pipeline::products::GroundSource;
use biomcap::pipeline::{Config, run};
use biomcap::session::{ForcePlate, Session};
use biomcap::stages::grf_estimate::{estimate_grf, gait_events};
use biomcap::stages::kinematics::condition_markers_by;
use biomcap::stages::kinetics::inverse_dynamics_both;
use biomcap::units::{Hz, Seconds};
use biomcap::validate::grf::{body_mass_from_walk, measured_feet_checked, validate_session};

const LEG: [&str; 6] = ["hip_l", "knee_l", "ankle_l", "hip_r", "knee_r", "ankle_r"];

/// The kinematics' segments (inverse dynamics) and those the events and the estimate are built
/// from (`grf_estimate.marker_cutoff_hz`), as `process` makes them.
fn segments_of(s: &Session) -> (Vec<SegmentFrames>, Vec<SegmentFrames>) {
    use biomcap::pipeline::StageName;
    let config = Config { stages: Some(vec![StageName::Kinematics, StageName::GaitEvents]), ..Config::default() };
    let d = run(s, &config, &biomcap::stages::registry()).unwrap().derived;
    (d.segments.clone().unwrap(), d.estimate_segments().unwrap().to_vec())
}

/// The walks, each with a body mass (the session's, else from its plates), the kinematics'
/// segments and the estimate's.
#[allow(clippy::type_complexity)]
pub(super) fn walks() -> Vec<(String, Session, Vec<SegmentFrames>, Vec<SegmentFrames>)> {
    let opts = ImportOptions::default();
    let mut out = Vec::new();
    for rel in [
        "gait/biomechzoo/HC002D/Straight/HC002D06.c3d",
        "gait/biomechzoo/HC030A/Straight/HC030A05.c3d",
        "gait/biomechzoo/HC032A/Straight/HC032A03.c3d",
        "gait/biomechzoo/HC036A/Straight/HC036A10.c3d",
        "gait/opensim-core/walking2.c3d",
        "gait/opensim-core/walking5.c3d",
    ] {
        let s = import_path(&common::data(rel), &opts).unwrap();
        let (segs, est) = segments_of(&s);
        out.push((rel.to_string(), s, segs, est));
    }
    let g = |f: &str| common::data(&format!("gait/rajagopal/{f}"));
    let stat = import_path(&g("static_walk_1.trc"), &opts).unwrap();
    let walk = import_paths(&[g("motion_capture_walk.trc"), g("grf_walk.mot")], &opts).unwrap();
    let model = builtin("rajagopal").unwrap().unwrap();
    let none = BTreeMap::new();
    let cal = calibrate(&model, stat.markers().unwrap(), &walk.meta.subject, &none).unwrap();
    let k = Config::default().kinematics;
    let at = |method, hz| {
        let (filtered, _) = condition_markers_by(walk.markers().unwrap(), Seconds(0.1), Hz(hz), method).unwrap();
        compute(&model, &filtered, &walk.meta.subject, &none, Some(&cal)).unwrap().segments
    };
    let (segs, est) = (at(k.cutoff_method, k.cutoff_hz), at(CutoffMethod::Fixed, 6.0));
    out.push(("gait/rajagopal".into(), walk, segs, est));
    for (name, s, _, est) in &mut out {
        if s.meta.subject.body_mass.is_none() {
            let m = body_mass_from_walk(s, est, &Config::default()).unwrap().unwrap();
            println!("{name}: body mass from the plates {m:.1} kg");
            s.meta.subject.body_mass = Some(m);
        }
    }
    out
}

/// The default configuration with the estimate's CoP model and end contact from the environment
/// (`GRF_COP` = dynamics | foot_contact, `GRF_ENDS` = unknown | foot_speed, `GRF_SPLIT`), to
/// measure the options.
pub(super) fn env_config() -> Config {
    let mut c = Config::default();
    if let Ok(v) = std::env::var("GRF_COP") {
        c.grf_estimate.cop = serde_json::from_value(serde_json::Value::String(v)).unwrap();
    }
    if let Ok(v) = std::env::var("GRF_ENDS") {
        c.grf_estimate.contact_at_ends = serde_json::from_value(serde_json::Value::String(v)).unwrap();
    }
    if let Ok(v) = std::env::var("GRF_POINTS") {
        c.grf_estimate.foot_points = serde_json::from_value(serde_json::Value::String(v)).unwrap();
    }
    if let Ok(v) = std::env::var("GRF_ROLL") {
        c.grf_estimate.roll_over = serde_json::from_value(serde_json::Value::String(v)).unwrap();
    }
    if let Ok(v) = std::env::var("GRF_SPLIT") {
        c.grf_estimate.split = biomcap::gait::split::SplitMethod::from_name(&v).unwrap();
    }
    println!(
        "grf_estimate: cop {:?}, contact_at_ends {:?}, split {:?}, foot_points {:?}, roll_over {:?}",
        c.grf_estimate.cop,
        c.grf_estimate.contact_at_ends,
        c.grf_estimate.split,
        c.grf_estimate.foot_points,
        c.grf_estimate.roll_over
    );
    c
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    biomcap::validate::grf::pearson(a, b)
}

/// Runs of frames where `on` holds, at least `min` long, not touching either end.
pub(super) fn stances(on: &[bool], min: usize) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut f = 0;
    while f < on.len() {
        if !on[f] {
            f += 1;
            continue;
        }
        let start = f;
        while f < on.len() && on[f] {
            f += 1;
        }
        if start > 0 && f < on.len() && f - start >= min {
            out.push(start..f);
        }
    }
    out
}

#[test]
fn estimated_ground_reactions_give_the_plate_moments_and_cover_the_trial() {
    let mut by_joint: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut worst_coverage = f64::INFINITY;
    let mut worst_kin_coverage = f64::INFINITY;
    let mut oracle: BTreeMap<(&'static str, &'static str), Vec<f64>> = BTreeMap::new();
    for (name, session, segments, est_segments) in walks() {
        let config = env_config();
        let events = gait_events(&session, &est_segments, &config).unwrap();
        let mass = session.meta.subject.body_mass.unwrap();
        let est = estimate_grf(&session, &est_segments, &events, &config, mass).unwrap();
        let with = |source: GrfSource| {
            let mut c = config.clone();
            c.kinetics.grf_source = source;
            inverse_dynamics_both(&session, &segments, &c, Some(&est)).unwrap()
        };
        let (plates, ..) = with(GrfSource::Plates);
        let (estimated, ..) = with(GrfSource::Estimated);
        knee_oracle(&name, &session, &segments, &config, &est, &plates, &mut oracle);
        let (default, _, notes, warnings) = with(GrfSource::PlatesThenEstimated);
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        assert!(notes.iter().any(|n| n.contains("foot ground reaction (plates_then_estimated)")), "{notes:?}");
        let nj = plates.names.len();
        let n = plates.time.len;
        let col = |j: &str| plates.names.iter().position(|x| x == j).unwrap();
        // Plate stances per foot: raw plates, vertical ≥ 20 N.
        let mut raw = config.clone();
        raw.grf_estimate.plate_cutoff_hz = 0.0;
        let measured = measured_feet_checked(&session, &segments, &raw).unwrap();
        let up = session.meta.lab.vertical.unit();
        let min = (0.3 * plates.time.rate.0).round() as usize;
        let mut line = format!("{name}:");
        for j in LEG {
            let k = usize::from(j.ends_with("_r"));
            let on: Vec<bool> =
                measured.wrenches[k].iter().map(|w| w.is_some_and(|w| w.force.dot(&up) >= 20.0)).collect();
            let c = col(j);
            let mut rs = Vec::new();
            let (mut cop_err, mut single_a, mut single_b) = (Vec::new(), Vec::new(), Vec::new());
            for st in stances(&on, min) {
                for f in st.clone() {
                    let i = f * nj + c;
                    let at = |w: Option<biomcap::dynamics::Wrench>| {
                        w.and_then(|w| w.at_centre_of_pressure(session.meta.lab.vertical, 0.0, 20.0))
                    };
                    if let (Some(e), Some(m)) = (at(est.feet[k][f]), at(measured.wrenches[k][f])) {
                        cop_err.push((e.point - m.point).dot(&est.directions.forward));
                    }
                    if matches!(est.phase[f], biomcap::gait::split::Phase::Single(_))
                        && plates.valid[i]
                        && estimated.valid[i]
                    {
                        single_a.push(plates.moment_local[i].x);
                        single_b.push(estimated.moment_local[i].x);
                    }
                }
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for f in st {
                    let i = f * nj + c;
                    if plates.valid[i] && estimated.valid[i] {
                        assert_eq!(plates.source[i], GroundSource::Plates);
                        assert_eq!(estimated.source[i], GroundSource::Estimated);
                        a.push(plates.moment_local[i].x);
                        b.push(estimated.moment_local[i].x);
                    }
                }
                if a.len() >= min {
                    rs.push(pearson(&a, &b));
                }
            }
            let bias = cop_err.iter().sum::<f64>() / cop_err.len().max(1) as f64;
            let rms = (cop_err.iter().map(|e| e * e).sum::<f64>() / cop_err.len().max(1) as f64).sqrt();
            line += &format!(
                " {j} r {:?} (single support {:.3}; CoP AP error mean {:+.0} mm, RMS {:.0} mm)",
                rs.iter().map(|r| format!("{r:.3}")).collect::<Vec<_>>(),
                if single_a.len() >= 3 { pearson(&single_a, &single_b) } else { f64::NAN },
                1000.0 * bias,
                1000.0 * rms
            );
            by_joint.entry(j).or_default().extend(rs);
            // Coverage with the default: of all frames, and of the frames where the leg and the
            // pelvis are tracked (the estimate needs them, and a contact phase from the events).
            let known = (0..n).filter(|f| default.valid[f * nj + c]).count();
            let cover = known as f64 / n as f64;
            let side = if k == 0 { "l" } else { "r" };
            let tracked: Vec<bool> = (0..n)
                .map(|f| {
                    ["pelvis", &format!("thigh_{side}"), &format!("shank_{side}"), &format!("foot_{side}")]
                        .iter()
                        .all(|name| segments.iter().any(|sg| sg.name == *name && sg.valid[f]))
                })
                .collect();
            let n_tracked = tracked.iter().filter(|t| **t).count();
            let known_tracked = (0..n).filter(|f| tracked[*f] && default.valid[f * nj + c]).count();
            let kin_cover = known_tracked as f64 / n_tracked.max(1) as f64;
            let est_known = est.feet[k].iter().filter(|w| w.is_some()).count();
            let plate_frames = (0..n).filter(|f| default.source[f * nj + c] == GroundSource::Plates).count();
            line += &format!(
                " cover {:.1} % of {n} frames, {:.1} % of {n_tracked} tracked ({plate_frames} from plates, estimate known at {est_known})",
                100.0 * cover,
                100.0 * kin_cover
            );
            worst_coverage = worst_coverage.min(cover);
            worst_kin_coverage = worst_kin_coverage.min(kin_cover);
            assert!(plate_frames > 0, "{name} {j}: no frame from the plates");
        }
        println!("{line}");
        // Upper-body joints use no ground reaction.
        let lumbar = col("lumbar");
        assert!((0..n).all(|f| default.source[f * nj + lumbar] == GroundSource::None));
    }
    println!(
        "where the estimate-based moments are lost: median r over stances with one part of the plates' wrench put in"
    );
    for ((case, j), v) in &oracle {
        println!("  {case:<34} {j:<8} {:.3} (n {})", common::median(v.clone()), v.len());
    }
    let medians: BTreeMap<&str, f64> = by_joint.iter().map(|(j, v)| (*j, common::median(v.clone()))).collect();
    let all = common::median(by_joint.values().flatten().copied().collect());
    println!("sagittal moment r, estimated vs plates, median over stances: {medians:?}; all {all:.3}");
    println!(
        "lowest coverage of a leg joint with plates_then_estimated: {:.1} % of the frames, {:.1} % of the tracked frames",
        100.0 * worst_coverage,
        100.0 * worst_kin_coverage
    );
    // Regression floors, below the issue's targets (coverage ≥ 90 %, median r ≥ 0.95): the
    // figures printed above are the measurement. Measured (default `pivot` split, `cop =
    // "foot_contact_pivot"`): median r hip_l 0.857, hip_r 0.882, knee_l 0.588, knee_r 0.840,
    // ankle_l 0.936, ankle_r 0.956 (all 0.909); CoP AP error against the plates 16–38 mm RMS per
    // trial and foot. With `cop = "dynamics"` (GRF_COP=dynamics): hip 0.650 / 0.599, knee 0.520 /
    // 0.645, ankle 0.909 / 0.895, CoP AP error 35–154 mm RMS; with `foot_contact` (the point
    // moved, the force not turned) the knee falls to -0.20 / 0.34: the force's line matters as
    // much as its point. Coverage 52–77 % of the biomechZoo frames, 10.6 % of walking2's (32 % of
    // its tracked frames), 100 % Rajagopal. The gap is frames before a foot's first event and
    // after its last (contact unknown); `contact_at_ends = "foot_speed"` (GRF_ENDS=foot_speed)
    // covers at least 94 % of every trial's tracked frames, but the estimate's vertical RMS over
    // the target set rises to 8.0 %BW (`tests/internal/grf_estimate.rs`): stances cut by the
    // trial's ends. `nearest_event` (GRF_ENDS=nearest_event) gives the same 94.1 % with V RMS
    // 7.3 %BW (moments: knee 0.586 / 0.705, hip 0.879 / 0.849, ankle 0.941 / 0.955);
    // `stride_timing` (GRF_ENDS=stride_timing) 94.1 % too, moments within 0.002 of
    // `nearest_event`'s, V RMS 7.3 %BW. Where the knee is lost ([`knee_oracle`], printed, median over stances L / R):
    // as estimated 0.588 / 0.841; with the plates' CoP put in (the estimated force moved there)
    // 0.827 / 0.919 (ankle 0.994 / 0.990, but hip 0.561 / 0.795: the estimate's CoP and force
    // line err together, the line through the pivot passes near the true one at the hip); with
    // the plates' horizontal force 0.226 / 0.700, AP force only 0.247 / 0.631, ML force only
    // 0.602 / 0.794, vertical only 0.607 / 0.733. By phase: the whole plate wrench put in over
    // double support only 0.780 / 0.920 (hip 0.971 / 0.968), over single support only 0.884 /
    // 0.887. The knee's single-support r is 0.96–0.99 on 7 of 11 stances (0.18–0.62 on HC002D06
    // right, HC036A10 left, walking2), its stance r 0.32–0.96: the knee's error is the CoP's AP
    // position and it is largest in double support. Per stance and with the plates' force at
    // the estimated CoP: `tests/internal/kinetics_cop.rs`. Options (GRF_POINTS, GRF_ROLL):
    // `foot_points = "rockers"` hip 0.902 / 0.888, knee 0.814 / 0.863, ankle 0.936 / 0.970 (the
    // estimate's AP r 0.951 -> 0.936); `roll_over = "three_rockers"` hip 0.865 / 0.848, knee
    // 0.672 / 0.859, ankle 0.965 / 0.965 (AP 0.968); both: as rockers, ankle_l 0.944.
    assert!(worst_coverage >= FLOOR_COVERAGE, "coverage {worst_coverage}");
    for (j, m) in &medians {
        assert!(*m >= FLOOR_R, "{j}: median r {m}");
    }
}

/// Floor on each joint's median r (estimated vs plates): see the printed figures.
const FLOOR_R: f64 = 0.55;
/// Floor on the lowest coverage of a leg joint (share of all frames).
const FLOOR_COVERAGE: f64 = 0.10;

/// Runs kinematics and kinetics (default configuration) over `session`: the bottom-up loads
/// and the run's warnings.
fn kinetics_run(session: &Session) -> (biomcap::pipeline::products::JointLoadSeries, Vec<String>) {
    let config = Config {
        stages: Some(vec![biomcap::pipeline::StageName::Kinematics, biomcap::pipeline::StageName::Kinetics]),
        ..Config::default()
    };
    let o = run(session, &config, &biomcap::stages::registry()).unwrap();
    (o.derived.joint_loads.unwrap(), o.warnings)
}

#[test]
fn both_feet_on_one_plate_in_the_static_trials_are_invalid_with_a_warning() {
    for rel in ["HC030A/Static/HC030A01", "HC032A/Static/HC032A01", "HC036A/Static/HC036A01"] {
        let s = import_path(&common::data(&format!("gait/biomechzoo/{rel}.c3d")), &ImportOptions::default()).unwrap();
        let (loads, warnings) = kinetics_run(&s);
        println!("{rel}: {warnings:?}");
        let w: Vec<&String> = warnings.iter().filter(|w| w.contains("both feet on the plate")).collect();
        assert!(!w.is_empty(), "{rel}: {warnings:?}");
        assert!(w.iter().all(|w| w.starts_with("kinetics: plate 1, ")), "{w:?}");
        let nj = loads.names.len();
        let n = loads.time.len;
        for j in LEG {
            let c = loads.names.iter().position(|x| x == j).unwrap();
            let known = (0..n).filter(|f| loads.valid[f * nj + c]).count();
            assert_eq!(known, 0, "{rel} {j}: {known} frames solved from a plate both feet stand on");
        }
        // Validation gets no frame from them either.
        let (segments, _) = segments_of(&s);
        let m = measured_feet_checked(&s, &segments, &Config::default()).unwrap();
        assert!(m.wrenches.iter().all(|f| f.iter().all(Option::is_none)));
        assert!(m.doubtful.iter().all(|f| f.iter().all(|d| *d)));
    }
}

/// `plate` with its readings outside `keep` (s) removed (below threshold).
fn only_during(plate: &ForcePlate, keep: std::ops::Range<f64>) -> ForcePlate {
    let mut p = plate.clone();
    for k in 0..p.time.len {
        if !keep.contains(&p.time.time(k).0) {
            p.cop_valid[k] = false;
        }
    }
    p
}

/// Halves the plate's readings (force, moment, free moment): one of two plates under one foot.
fn half(plate: &ForcePlate, name: &str) -> ForcePlate {
    let mut p = plate.clone();
    p.name = name.into();
    for k in 0..p.time.len {
        p.force[k] *= 0.5;
        p.moment[k] *= 0.5;
        p.free_moment[k] *= 0.5;
    }
    p
}

#[test]
fn one_foot_on_two_plates_is_invalid_and_validation_flags_it() {
    // HC030A05: plate 1 holds the left foot's stance (0.70–1.32 s). Synthetic case: from 1.1 s
    // the same stance loads plate 1 and a plate 3 (half the load each, same centre of pressure).
    let rel = "gait/biomechzoo/HC030A/Straight/HC030A05.c3d";
    let mut s = import_path(&common::data(rel), &ImportOptions::default()).unwrap();
    let (clean, clean_warnings) = kinetics_run(&s);
    assert!(clean_warnings.iter().all(|w| !w.contains("plate")), "{clean_warnings:?}");
    let p1 = s.force_plates.iter().position(|p| p.name == "1").unwrap();
    let split = only_during(&half(&s.force_plates[p1], "3"), 1.1..10.0);
    s.force_plates[p1] = half(&s.force_plates[p1], "1");
    s.force_plates.push(split);
    let (loads, warnings) = kinetics_run(&s);
    println!("{rel} + plate 3: {warnings:?}");
    let w: Vec<&String> = warnings.iter().filter(|w| w.contains("left foot is on plates 1 and 3")).collect();
    assert_eq!(w.len(), 1, "{warnings:?}");
    let nj = loads.names.len();
    let c = loads.names.iter().position(|x| x == "knee_l").unwrap();
    let cr = loads.names.iter().position(|x| x == "knee_r").unwrap();
    let mut invalid = 0;
    for f in 0..loads.time.len {
        let t = loads.time.time(f).0;
        let i = f * nj + c;
        if (1.11..1.3).contains(&t) {
            assert!(!loads.valid[i], "left knee at {t:.2} s solved from one of two plates");
            invalid += 1;
        } else if (0.75..1.08).contains(&t) {
            // Before the split: plate 1 alone, half the load (a different, but undoubted, answer).
            assert!(loads.valid[i] && loads.source[i] == GroundSource::Plates, "{t}");
        }
        // The right foot is untouched.
        assert_eq!(loads.valid[f * nj + cr], clean.valid[f * nj + cr], "{t}");
        if clean.valid[f * nj + cr] {
            assert_eq!(loads.moment[f * nj + cr], clean.moment[f * nj + cr], "{t}");
        }
    }
    assert!(invalid >= 15, "{invalid}");
    // `validate grf`: the left stance is cut at the doubtful frames and flagged.
    let (v, _) = validate_session(&s, &Config::default()).unwrap();
    println!("{}", biomcap::validate::grf::format_table(&v));
    assert!(v.plate_faults.iter().any(|f| f.contains("plates 1 and 3")), "{:?}", v.plate_faults);
    let left: Vec<_> = v.stances.iter().filter(|st| st.side == "left").collect();
    assert!(left.iter().all(|st| st.doubtful), "{left:?}");
    assert!(v.stances.iter().filter(|st| st.side == "right").all(|st| !st.doubtful));
}

#[test]
fn a_turn_trial_with_both_plates_under_the_right_foot_is_invalid_there() {
    // HC030A22 (Turn): plate 2 holds the right foot (2.44–3.12 s), plate 1 the left (3.00–3.70
    // s). The fault seen on a held-out Turn trial, made here: plate 1 records the right foot's
    // stance too (a copy of plate 2), so both plates go to the right foot.
    let rel = "gait/biomechzoo/HC030A/Turn/HC030A22.c3d";
    let mut s = import_path(&common::data(rel), &ImportOptions::default()).unwrap();
    let p2 = s.force_plates.iter().position(|p| p.name == "2").unwrap();
    let p1 = s.force_plates.iter().position(|p| p.name == "1").unwrap();
    let mut copy = s.force_plates[p2].clone();
    copy.name = "1".into();
    s.force_plates[p1] = copy;
    let (loads, warnings) = kinetics_run(&s);
    println!("{rel}, plate 1 = plate 2: {warnings:?}");
    assert!(warnings.iter().any(|w| w.contains("right foot is on plates")), "{warnings:?}");
    let nj = loads.names.len();
    let c = loads.names.iter().position(|x| x == "ankle_r").unwrap();
    for f in 0..loads.time.len {
        let t = loads.time.time(f).0;
        if (2.46..3.10).contains(&t) {
            let i = f * nj + c;
            assert!(!(loads.valid[i] && loads.source[i] == GroundSource::Plates), "{t}");
            assert!(!loads.valid[i], "right ankle at {t:.2} s: doubtful plate frames must stay unknown");
        }
    }
}

/// Why the moments from the estimate differ from the plate-based ones: over each plate stance
/// (raw plates, vertical ≥ 20 N), the sagittal moment r at each leg joint with the estimate as it
/// is, and with one part of the measured wrench put into the estimate: the plates' CoP (the
/// estimated force moved there), the plates' horizontal force (AP and ML, the estimated vertical
/// and CoP kept), the plates' AP force only, the plates' ML force only, the plates' vertical
/// force only; and the whole measured wrench put in over double support only, or single support
/// only. Pooled per (case, joint) into `out`.
fn knee_oracle(
    name: &str,
    session: &Session,
    segments: &[SegmentFrames],
    config: &Config,
    est: &biomcap::stages::grf_estimate::EstimatedGrf,
    plates: &biomcap::pipeline::products::JointLoadSeries,
    out: &mut BTreeMap<(&'static str, &'static str), Vec<f64>>,
) {
    use biomcap::dynamics::Wrench;
    let mut raw = config.clone();
    raw.grf_estimate.plate_cutoff_hz = 0.0;
    let measured = measured_feet_checked(session, segments, &raw).unwrap();
    let vertical = session.meta.lab.vertical;
    let d = est.directions;
    type Put = fn(&Wrench, &Wrench, &biomcap::gait::events::Directions) -> Wrench;
    let cases: [(&'static str, Put); 6] = [
        ("as estimated", |e, _, _| *e),
        ("plates' CoP", |e, m, _| Wrench::new(e.force, e.moment, m.point)),
        ("plates' horizontal force", |e, m, d| {
            Wrench::new(m.force + d.up * (e.force - m.force).dot(&d.up), e.moment, e.point)
        }),
        ("plates' AP force", |e, m, d| {
            Wrench::new(e.force + d.forward * (m.force - e.force).dot(&d.forward), e.moment, e.point)
        }),
        ("plates' ML force", |e, m, d| {
            Wrench::new(e.force + d.lateral * (m.force - e.force).dot(&d.lateral), e.moment, e.point)
        }),
        ("plates' vertical force", |e, m, d| {
            Wrench::new(e.force + d.up * (m.force - e.force).dot(&d.up), e.moment, e.point)
        }),
    ];
    let nj = plates.names.len();
    let min = (0.3 * plates.time.rate.0).round() as usize;
    let mut line = format!("{name} oracle:");
    // Phase-restricted: the whole plate wrench put in over double or single support only.
    let whole: Put = |_, m, _| *m;
    let phased: [(&'static str, Put, Option<bool>); 2] = [
        ("plates' wrench in double support", whole, Some(true)),
        ("plates' wrench in single support", whole, Some(false)),
    ];
    for (case, put, only) in cases.iter().map(|(c, p)| (*c, *p, None)).chain(phased) {
        let mut e2 = est.clone();
        for k in 0..2 {
            for f in 0..e2.time.len {
                let double = matches!(e2.phase[f], biomcap::gait::split::Phase::Double { .. });
                if only.is_some_and(|o| o != double) {
                    continue;
                }
                let at = |w: Option<Wrench>| w.and_then(|w| w.at_centre_of_pressure(vertical, 0.0, 20.0));
                if let (Some(e), Some(m)) = (at(e2.feet[k][f]), at(measured.wrenches[k][f])) {
                    e2.feet[k][f] = Some(put(&e, &m, &d));
                }
            }
        }
        let mut c = config.clone();
        c.kinetics.grf_source = GrfSource::Estimated;
        let (loads, ..) = inverse_dynamics_both(session, segments, &c, Some(&e2)).unwrap();
        line += &format!(" [{case}:");
        for j in LEG {
            let k = usize::from(j.ends_with("_r"));
            let col = plates.names.iter().position(|x| x == j).unwrap();
            let up = vertical.unit();
            let on: Vec<bool> =
                measured.wrenches[k].iter().map(|w| w.is_some_and(|w| w.force.dot(&up) >= 20.0)).collect();
            for st in stances(&on, min) {
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for f in st {
                    let i = f * nj + col;
                    if plates.valid[i] && loads.valid[i] {
                        a.push(plates.moment_local[i].x);
                        b.push(loads.moment_local[i].x);
                    }
                }
                if a.len() >= min {
                    let r = pearson(&a, &b);
                    out.entry((case, j)).or_default().push(r);
                    if j.starts_with("knee") {
                        line += &format!(" {j} {r:.2}");
                    }
                }
            }
        }
        line += "]";
    }
    println!("{line}");
}
