//! Issue 16, item 2: where the sagittal moments solved from the kinematic GRF estimate lose their
//! agreement with the plate-based ones, per plate stance, and how the estimate's centre of
//! pressure moves along the foot against the plates'. On the walks of
//! [`super::kinetics_grf_source`] (4 biomechZoo, walking2, walking5, Rajagopal).
//!
//! Figures printed, per foot stance on a plate (raw plates, vertical ≥ 20 N, ≥ 0.3 s): Pearson r
//! of the hip, knee and ankle flexion moments against the plate-based ones with (c) the estimate
//! as it is, (a) the estimated force (and free moment) moved to the plates' CoP, (b) the plates'
//! force (and free moment) at the estimated CoP, (d) the estimate with the plates' free moment;
//! then the median per joint and case; and per stance the CoP's place along the foot (0 at the
//! heel point, 1 at the toe point: `foot_cop`'s points) in fifths of the stance, plates against
//! estimate, with the plates' CoP height above the configured floor.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;
use super::kinetics_grf_source::{env_config, stances, walks};

use std::collections::BTreeMap;

use biomcap::body::marker_model::SegmentFrames;
use biomcap::dynamics::Wrench;
use biomcap::dynamics::body_model::segment_by_id;
use biomcap::dynamics::{SegmentId, Side};
use biomcap::gait::split::Phase;
use biomcap::pipeline::config::GrfSource;
use biomcap::stages::grf_estimate::{estimate_grf, gait_events};
use biomcap::stages::kinetics::inverse_dynamics_both;
use biomcap::validate::grf::{measured_feet_checked, pearson};

const JOINTS: [&str; 3] = ["hip", "knee", "ankle"];

/// (trial, session, the kinematics' segments, the estimate's segments).
type Walk = (String, biomcap::session::Session, Vec<SegmentFrames>, Vec<SegmentFrames>);

#[test]
fn where_the_estimate_based_moments_err_per_stance() {
    per_stance(walks());
}

/// Held out (not in issue 16's target set, nothing chosen on them): the Schreiber–Moissenet
/// walks of shared/data, comfortable and fast, each with its static trial, processed as
/// `process` does.
#[test]
fn held_out_schreiber_moissenet_walks_per_stance() {
    use biomcap::pipeline::{Config, StageName, run};
    let mut out: Vec<Walk> = Vec::new();
    for (subject, trial) in [("2014001", "C4_05"), ("2014001", "C5_01"), ("2014004", "C4_02"), ("2014004", "C5_01")] {
        let dir = format!("gait/schreiber-moissenet-2019/{subject}");
        let rel = format!("{dir}/{subject}_{trial}.c3d");
        let s = biomcap::import::import_path(&common::data(&rel), &biomcap::import::ImportOptions::default()).unwrap();
        let mut config =
            Config { stages: Some(vec![StageName::Kinematics, StageName::GaitEvents]), ..Config::default() };
        config.kinematics.static_trial =
            common::data(&format!("{dir}/{subject}_ST.c3d")).to_string_lossy().into_owned();
        let d = run(&s, &config, &biomcap::stages::registry()).unwrap().derived;
        let (segs, est) = (d.segments.clone().unwrap(), d.estimate_segments().unwrap().to_vec());
        out.push((rel, s, segs, est));
    }
    per_stance(out);
}

fn per_stance(walks: Vec<Walk>) {
    type Put = fn(&Wrench, &Wrench) -> Wrench;
    let cases: [(&str, Put); 4] = [
        ("c as estimated", |e, _| *e),
        ("a est. force at plates' CoP", |e, m| Wrench::new(e.force, e.moment, m.point)),
        ("b plates' force at est. CoP", |e, m| Wrench::new(m.force, m.moment, e.point)),
        ("d est. with plates' free moment", |e, m| Wrench::new(e.force, m.moment, e.point)),
    ];
    let mut pooled: BTreeMap<(&str, String), Vec<f64>> = BTreeMap::new();
    let mut heel_bias: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (name, session, segments, est_segments) in walks {
        let config = env_config();
        let events = gait_events(&session, &est_segments, &config).unwrap();
        let mass = session.meta.subject.body_mass.unwrap();
        let est = estimate_grf(&session, &est_segments, &events, &config, mass).unwrap();
        let vertical = session.meta.lab.vertical;
        let floor = config.grf_estimate.floor_height_m;
        let mut raw = config.clone();
        raw.grf_estimate.plate_cutoff_hz = 0.0;
        let measured = measured_feet_checked(&session, &segments, &raw).unwrap();
        let solve = |e: &biomcap::stages::grf_estimate::EstimatedGrf, source| {
            let mut c = config.clone();
            c.kinetics.grf_source = source;
            inverse_dynamics_both(&session, &segments, &c, Some(e)).unwrap().0
        };
        let plates = solve(&est, GrfSource::Plates);
        let at = |w: Option<Wrench>| w.and_then(|w| w.at_centre_of_pressure(vertical, floor, 20.0));
        let mut solved = Vec::new();
        for (_, put) in &cases {
            let mut e2 = est.clone();
            for k in 0..2 {
                for f in 0..e2.time.len {
                    if let (Some(e), Some(m)) = (at(e2.feet[k][f]), at(measured.wrenches[k][f])) {
                        e2.feet[k][f] = Some(put(&e, &m));
                    }
                }
            }
            solved.push(solve(&e2, GrfSource::Estimated));
        }
        let nj = plates.names.len();
        let min = (0.3 * plates.time.rate.0).round() as usize;
        let up = vertical.unit();
        let d = est.directions;
        for (k, side) in [Side::Left, Side::Right].into_iter().enumerate() {
            let s = if k == 0 { "l" } else { "r" };
            let foot = segment_by_id(&est_segments, SegmentId::Foot(side)).unwrap();
            let on: Vec<bool> =
                measured.wrenches[k].iter().map(|w| w.is_some_and(|w| w.force.dot(&up) >= 20.0)).collect();
            for st in stances(&on, min) {
                let double = st.clone().filter(|f| matches!(est.phase[*f], Phase::Double { .. })).count();
                let mut line = format!(
                    "{name} {s} {:.2}-{:.2} s ({} frames, {double} double support):",
                    plates.time.time(st.start).0,
                    plates.time.time(st.end - 1).0,
                    st.len()
                );
                for (ci, (case, _)) in cases.iter().enumerate() {
                    line += &format!("\n   {case:<32}");
                    for j in JOINTS {
                        let c = plates.names.iter().position(|x| *x == format!("{j}_{s}")).unwrap();
                        let (mut a, mut b) = (Vec::new(), Vec::new());
                        for f in st.clone() {
                            let i = f * nj + c;
                            if plates.valid[i] && solved[ci].valid[i] {
                                a.push(plates.moment_local[i].x);
                                b.push(solved[ci].moment_local[i].x);
                            }
                        }
                        let r = if a.len() >= min { pearson(&a, &b) } else { f64::NAN };
                        line += &format!(" {j} {r:>6.3}");
                        pooled.entry((case, format!("{j}_{s}"))).or_default().push(r);
                    }
                }
                // The CoP along the foot: heel point (foot_cop's, 0.2 of the ankle-to-toe length
                // behind the ankle) to the toe, on the floor; fifths of the stance.
                let along = |p: biomcap::session::Vec3, f: usize| -> f64 {
                    let a = foot.proximal[f];
                    let heel = a + (foot.distal[f] - a) * -0.2;
                    let axis = foot.distal[f] - heel;
                    let axis = axis - d.up * axis.dot(&d.up);
                    (p - heel).dot(&axis) / axis.norm_squared()
                };
                let (mut fp, mut fe, mut heights) = (vec![Vec::new(); 5], vec![Vec::new(); 5], Vec::new());
                for f in st.clone() {
                    let bin = ((f - st.start) * 5 / st.len()).min(4);
                    if let (Some(e), Some(m)) = (at(est.feet[k][f]), at(measured.wrenches[k][f]))
                        && foot.valid[f]
                    {
                        fp[bin].push(along(m.point, f));
                        fe[bin].push(along(e.point, f));
                    }
                    if let Some(w) = measured.wrenches[k][f]
                        && let Some(c) = w.at_centre_of_pressure(vertical, 0.0, 20.0)
                    {
                        heights.push(c.point.dot(&up) - floor);
                    }
                }
                let mean = |v: &Vec<f64>| v.iter().sum::<f64>() / v.len().max(1) as f64;
                line += "\n   CoP along foot, fifths (plates / estimate):";
                for b in 0..5 {
                    line += &format!(" {:.2}/{:.2}", mean(&fp[b]), mean(&fe[b]));
                    heel_bias.entry(format!("fifth {b}")).or_default().push(mean(&fe[b]) - mean(&fp[b]));
                }
                line += &format!("; plate CoP height above the floor {:+.1} mm", 1000.0 * mean(&heights));
                println!("{line}");
            }
        }
    }
    println!("median r over stances per case and joint:");
    for ((case, j), v) in &pooled {
        println!("  {case:<32} {j:<8} {:.3} (n {})", common::median(v.clone()), v.len());
    }
    println!("median CoP error along the foot (estimate − plates, foot lengths) per fifth of the stance:");
    for (b, v) in &heel_bias {
        println!("  {b}: {:+.3}", common::median(v.clone()));
    }
}
