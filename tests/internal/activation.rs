#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The Rajagopal 2016 walk's diagnostics that read the crate's internals (the part of
//! `tests/suite/activation.rs` that needs them): the kinematics computed by hand from the marker
//! model and its static-trial calibration, kinetics, muscles, activation and emg run stage by
//! stage on them; then the model coordinates the muscle geometry reads against OpenSim's inverse
//! kinematics, and each EMG channel's activation r beside its force r with the share of strong
//! frames stuck at 0 or 1 (issue 14's figures, printed). The suite's test runs the same walk
//! through the public pipeline and the CLI.

use super::common;

use std::path::{Path, PathBuf};

use biomcap::emg::ChannelMap;
use biomcap::validate::emg::{EmgValidation, Quantity, validate_file};

/// The Rajagopal marker model needs its static trial (knee and ankle centres from clusters),
/// which `process` cannot take: the kinematics are computed here with the calibration, then the
/// stages run in order on them and the derived file is written as `process` writes it.
pub(super) fn rajagopal_derived(
    dir: &Path,
    geometry: biomcap::pipeline::config::MusculotendonGeometry,
) -> (PathBuf, biomcap::pipeline::Derived, biomcap::session::Session) {
    use biomcap::body::marker_model::{builtin, calibrate, compute};
    use biomcap::mcap_io::channels::RawChannels;
    use biomcap::pipeline::{Config, Derived, Stage};
    use biomcap::stages::kinematics::{condition_markers_by, joint_angles};
    use biomcap::units::{Hz, Seconds};
    use std::collections::BTreeMap;

    let (walk, stat) = common::rajagopal_walk_and_static();
    let model = builtin("rajagopal").unwrap().unwrap();
    let none = BTreeMap::new();
    let cal = calibrate(&model, stat.markers().unwrap(), &walk.meta.subject, &none).unwrap();
    // The default marker filter (`[kinematics]` cutoff_hz, cutoff_method), as `process` uses it.
    let k = Config::default().kinematics;
    let (filtered, _) =
        condition_markers_by(walk.markers().unwrap(), Seconds(0.1), Hz(k.cutoff_hz), k.cutoff_method).unwrap();
    let body = compute(&model, &filtered, &walk.meta.subject, &none, Some(&cal)).unwrap();
    let mut derived = Derived {
        joint_angles: Some(joint_angles(&body.segments)),
        joint_centres: Some(body.joint_centres.clone()),
        segments: Some(body.segments.clone()),
        filtered_markers: Some(filtered),
        marker_model: Some("rajagopal".into()),
        ..Derived::default()
    };
    let mut config = Config::default();
    config.muscles.geometry = geometry;
    let stages: [&dyn Stage; 4] = [
        &biomcap::stages::kinetics::Kinetics,
        &biomcap::stages::muscles::Muscles,
        &biomcap::stages::activation::ActivationStage,
        &biomcap::stages::emg::EmgStage,
    ];
    for stage in stages {
        let o = stage
            .run(&walk, &derived, &biomcap::pipeline::StageInputs::default(), &config)
            .unwrap_or_else(|e| panic!("{}: {e}", stage.name()));
        for w in o.warnings.iter().chain(&o.notes) {
            println!("{}: {w}", stage.name());
        }
        derived.absorb(o.derived);
    }
    let out = dir.join(format!("rajagopal-{geometry:?}.derived.mcap"));
    let raw = RawChannels::new(&walk);
    let channels = biomcap::process::derived_channels(&walk, &derived);
    let mut sources = raw.sources();
    sources.extend(channels.iter().map(|b| b.as_ref()));
    let contents = biomcap::mcap_io::FileContents {
        start_time_ns: walk.meta.start_time_ns,
        metadata: BTreeMap::new(),
        attachments: Vec::new(),
    };
    biomcap::mcap_io::write_file(&out, &sources, &contents).unwrap();
    drop(sources);
    drop(channels);
    (out, derived, walk)
}

/// Issue 14's figures on one validated file: per channel and model the activation r and the
/// force r against the same envelope samples, and the share of frames with force above 5 % of
/// F_max where the activation sits at 0 or 1. Returns (worst activation-minus-force r, worst
/// stuck share).
pub(super) fn force_and_stuck(v: &EmgValidation, derived: &biomcap::pipeline::Derived) -> (f64, f64) {
    use biomcap::muscle::params::MuscleTable;
    let forces = derived.muscle_forces.as_ref().unwrap();
    let table = MuscleTable::default();
    let mut worst_gap = f64::INFINITY;
    let mut worst_stuck: f64 = 0.0;
    println!("{:<6} {:<22} {:>7} {:>7} {:>9}", "EMG", "model", "act r", "force r", "stuck %");
    for row in &v.rows {
        for c in row.cells_of(Quantity::Activation) {
            let Some(set) = forces.sets.iter().find(|s| s.model.as_str() == c.model) else { continue };
            let Some(trace) = set.traces.iter().find(|t| t.muscle.key() == c.muscle_key) else { continue };
            let f_max = table.muscle(&trace.muscle.name).unwrap().f_max.0;
            let (mut fx, mut ey, mut strong, mut stuck) = (Vec::new(), Vec::new(), 0usize, 0usize);
            for &(t, a, e) in &c.series {
                let k = ((t - set.time.start.0) * set.time.rate.0).round() as usize;
                let Some(&f) = trace.values.get(k) else { continue };
                if f.is_finite() {
                    fx.push(f);
                    ey.push(e);
                    if f > 0.05 * f_max {
                        strong += 1;
                        if a <= 0.0 || a >= 1.0 {
                            stuck += 1;
                        }
                    }
                }
            }
            let fr = pearson(&fx, &ey);
            let share = if strong > 0 { stuck as f64 / strong as f64 } else { 0.0 };
            println!("{:<6} {:<22} {:>7.3} {:>7.3} {:>8.1}%", row.channel, c.model, c.r, fr, 100.0 * share);
            if c.r.is_finite() && fr.is_finite() {
                worst_gap = worst_gap.min(c.r - fr);
            }
            worst_stuck = worst_stuck.max(share);
        }
    }
    println!("worst activation r − force r {worst_gap:.3}; worst stuck share {:.1}%", 100.0 * worst_stuck);
    (worst_gap, worst_stuck)
}

/// The model coordinates the geometry reads (biomcap::muscle::coordinates, right side) against
/// OpenSim's inverse kinematics of the same walk: Pearson r, mean offset and RMS about it (deg),
/// and the frames outside the fitted range of the Rajagopal table (ours and OpenSim's). Returns
/// the worst |mean offset| and the lowest r (deg, -).
fn coordinates_against_ik(
    derived: &biomcap::pipeline::Derived,
    walk: &biomcap::session::Session,
    pelvis_tilt: f64,
) -> (f64, f64) {
    use biomcap::muscle::coordinates::model_coordinates_tilted;
    use biomcap::muscle::geometry::GeometryTable;
    let (names, rows) = ik_rows();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let angles = derived.joint_angles.as_ref().unwrap();
    let segments = derived.segments.as_ref().unwrap();
    let (neutral, _) = biomcap::muscle::musculotendon::ankle_neutrals(Some(segments), walk);
    let mc = model_coordinates_tilted(segments, derived.filtered_markers.as_ref(), angles, neutral, pelvis_tilt);
    println!("{:?}", mc.notes);
    segments_against_ik(derived, pelvis_tilt, &names, &rows);
    let table = GeometryTable::rajagopal2016().unwrap();
    let (mut worst_offset, mut lowest_r) = (0.0f64, 1.0f64);
    for ik in [
        "hip_flexion_r",
        "hip_adduction_r",
        "hip_rotation_r",
        "knee_angle_r",
        "ankle_angle_r",
        "hip_flexion_l",
        "hip_adduction_l",
        "hip_rotation_l",
        "knee_angle_l",
        "ankle_angle_l",
    ] {
        let k = names.iter().position(|x| *x == ik).unwrap();
        let j = mc.names.iter().position(|x| x == ik).unwrap_or_else(|| panic!("no model coordinate {ik}"));
        let ours = &mc.values[j];
        let (lo, hi) = table
            .muscles
            .iter()
            .find_map(|m| {
                let c = m.coordinates.iter().position(|c| c == &ik.replace("_l", "_r"))?;
                Some(m.ranges[c])
            })
            .unwrap();
        let frames: Vec<usize> = (0..ours.len().min(rows.len())).filter(|f| ours[*f].is_finite()).collect();
        let x: Vec<f64> = frames.iter().map(|f| ours[*f].to_degrees()).collect();
        let y: Vec<f64> = frames.iter().map(|f| rows[*f][k]).collect();
        let d: Vec<f64> = x.iter().zip(&y).map(|(a, b)| a - b).collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let sd = (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64).sqrt();
        let r = pearson(&x, &y);
        let out = |v: &[f64]| v.iter().filter(|q| q.to_radians() < lo || q.to_radians() > hi).count();
        println!(
            "model coordinate {ik} vs OpenSim IK: r {r:.3}, mean offset {mean:+.1}°, RMS about it {sd:.1}° ({} frames); outside the fitted [{:.0}°, {:.0}°]: ours {}, OpenSim's {}",
            d.len(),
            lo.to_degrees(),
            hi.to_degrees(),
            out(&x),
            out(&y)
        );
        if ik.ends_with("_r") {
            worst_offset = worst_offset.max(mean.abs());
            lowest_r = lowest_r.min(r);
        }
    }
    (worst_offset, lowest_r)
}

/// OpenSim's inverse kinematics of the walk: column names and rows (degrees, time first).
fn ik_rows() -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(common::data("gait/rajagopal/opensim-4.6/ik_output_walk.mot")).unwrap();
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let names: Vec<String> = lines.next().unwrap().split_whitespace().map(str::to_string).collect();
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect();
    (names, rows)
}

/// Where a hip-flexion or knee offset comes from: the model pelvis (turned by `pelvis_tilt`) and
/// the model femur in the lab against OpenSim's pelvis and femur in its ground (the same axes:
/// the walk's TRC is Y up, walking along +X), body-fixed Z–X–Y angles (tilt/flexion first),
/// mean offset (ours − OpenSim's, deg), RMS about it and r.
fn segments_against_ik(derived: &biomcap::pipeline::Derived, pelvis_tilt: f64, names: &[&str], rows: &[Vec<f64>]) {
    use biomcap::body::joint_angles::cardan_zxy;
    use biomcap::muscle::coordinates::{model_femur, model_pelvis_tilted};
    use nalgebra::{Matrix3, Rotation3, Vector3};
    let col = |n: &str| names.iter().position(|x| *x == n).unwrap();
    let rot = |axis: Vector3<f64>, deg: f64| {
        *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians()).matrix()
    };
    let zxy = |a: [f64; 3], sign: f64| {
        rot(Vector3::z(), a[0]) * rot(Vector3::x() * sign, a[1]) * rot(Vector3::y() * sign, a[2])
    };
    let markers = derived.filtered_markers.as_ref().unwrap();
    let (pelvis, _) = model_pelvis_tilted(markers, pelvis_tilt).unwrap();
    let segments = derived.segments.as_ref().unwrap();
    let seg = |n: &str| segments.iter().find(|s| s.name == n).unwrap();
    // Our sessions are Z-up: the Y-up TRC was turned (x, y, z) → (x, −z, y) on import.
    let to_z_up = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let report = |what: &str, ours: &[Option<Matrix3<f64>>], theirs: &dyn Fn(&[f64]) -> Matrix3<f64>| {
        let mut d: [Vec<(f64, f64)>; 3] = Default::default();
        for (f, r) in ours.iter().enumerate().take(rows.len()) {
            let ground = |m: Matrix3<f64>| to_z_up.transpose() * m;
            let (Some(r), Some(o)) = (r.and_then(|r| cardan_zxy(&ground(r))), cardan_zxy(&ground(theirs(&rows[f]))))
            else {
                continue;
            };
            for (k, (a, b)) in [(r.0, o.0), (r.1, o.1), (r.2, o.2)].into_iter().enumerate() {
                d[k].push((a.to_degrees(), b.to_degrees()));
            }
        }
        for (k, axis) in ["z (tilt/flexion)", "x (list/adduction)", "y (rotation)"].iter().enumerate() {
            let (x, y): (Vec<f64>, Vec<f64>) = d[k].iter().copied().unzip();
            let diff: Vec<f64> = d[k].iter().map(|(a, b)| a - b).collect();
            let mean = diff.iter().sum::<f64>() / diff.len() as f64;
            let sd = (diff.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / diff.len() as f64).sqrt();
            println!(
                "pelvis tilt constant {:.2}°: {what} in the lab vs OpenSim, {axis}: mean offset {mean:+.1}°, RMS about it {sd:.1}°, r {:.3} ({} frames)",
                pelvis_tilt.to_degrees(),
                pearson(&x, &y),
                diff.len()
            );
        }
    };
    let ik_pelvis =
        |r: &[f64]| to_z_up * zxy([r[col("pelvis_tilt")], r[col("pelvis_list")], r[col("pelvis_rotation")]], 1.0);
    report("pelvis", &pelvis, &ik_pelvis);
    for (s, sign) in [("r", 1.0), ("l", -1.0)] {
        let Some((femur, _, _)) = model_femur(seg(&format!("thigh_{s}")), seg(&format!("shank_{s}"))) else { continue };
        let ik_femur = |r: &[f64]| {
            ik_pelvis(r)
                * zxy(
                    [
                        r[col(&format!("hip_flexion_{s}"))],
                        r[col(&format!("hip_adduction_{s}"))],
                        r[col(&format!("hip_rotation_{s}"))],
                    ],
                    sign,
                )
        };
        report(&format!("femur_{s}"), &femur, &ik_femur);
    }
}

fn pearson(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    if x.len() < 3 {
        return f64::NAN;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx).powi(2);
        syy += (b - my).powi(2);
    }
    sxy / (sxx * syy).sqrt()
}

#[test]
fn rajagopal_walk_model_coordinates_and_forces_against_emg() {
    let dir = tempfile::tempdir().unwrap();
    let (out, derived, walk) = rajagopal_derived(dir.path(), biomcap::pipeline::Config::default().muscles.geometry);
    let v = validate_file(&out, &ChannelMap::builtin()).unwrap();
    assert!(!v.models.is_empty(), "rajagopal: no models");
    println!("rajagopal median r (kinematics by hand): {:?}", v.median_r);
    use biomcap::muscle::coordinates::{GENERIC_MARKERS_ASIS_PSIS_TILT_RAD, PELVIS_ASIS_PSIS_TILT_RAD};
    for tilt in [PELVIS_ASIS_PSIS_TILT_RAD, GENERIC_MARKERS_ASIS_PSIS_TILT_RAD] {
        let (offset, r) = coordinates_against_ik(&derived, &walk, tilt);
        println!(
            "pelvis tilt constant {:.2}°: model coordinates vs OpenSim IK, right side: worst |mean offset| {offset:.1}°, lowest r {r:.3}",
            tilt.to_degrees()
        );
    }
    force_and_stuck(&v, &derived);
    // The sharing on the model paths too (muscles.geometry = opensim), against the default.
    let (out_os, derived_os, _) =
        rajagopal_derived(dir.path(), biomcap::pipeline::config::MusculotendonGeometry::Opensim);
    let v_os = validate_file(&out_os, &ChannelMap::builtin()).unwrap();
    println!("rajagopal, muscles.geometry opensim: median r {:?}", v_os.median_r);
    force_and_stuck(&v_os, &derived_os);
    // The inverse's fibre velocity, each source on the same forces (before/after figures).
    use biomcap::muscle::hill::FibreVelocity;
    use biomcap::pipeline::Stage;
    for velocity in [FibreVelocity::Compliant, FibreVelocity::Musculotendon] {
        let mut config = biomcap::pipeline::Config::default();
        config.activation.fibre_velocity = velocity;
        let o = biomcap::stages::activation::ActivationStage
            .run(&walk, &derived, &biomcap::pipeline::StageInputs::default(), &config)
            .unwrap();
        let mut d = derived.clone();
        d.absorb(o.derived);
        let v = biomcap::validate::emg::validate(&biomcap::validate::emg::signals_of(&d), &ChannelMap::builtin());
        println!("rajagopal, fibre velocity {velocity:?}: median r {:?}", v.median_r);
        force_and_stuck(&v, &d);
    }
}
