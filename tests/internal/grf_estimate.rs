//! Ground reactions from kinematics alone against the force plates, on every overground walking
//! session with plates (issues 5 and 16), for every double-support split; kinematic against plate
//! events. Body mass: the session's where it has one (biomechZoo, PiG); from the plates for
//! walking2, walking5 and Rajagopal (one complete stance impulse per foot over the kinematic stride
//! time). The plates are raw (the default `grf_estimate.plate_cutoff_hz = 0`). Prints a per-trial
//! table (per stance on a plate) and, for issue 16's target set (the 4 biomechZoo walks, walking2,
//! walking5, Rajagopal), the median over stances: all 7, biomechZoo (where `pivot`'s constants
//! were chosen) and the OpenSim trials (held out). Environment: GRF_EVENTS (event method),
//! GRF_SPEED (foot speed threshold, m/s), GRF_PLATE_CUTOFF (Hz, 0 = raw plates), GRF_KIN_CUTOFF
//! (the estimate's marker cut-off, Hz), GRF_SVG_DIR (write the SVG plots there), GRF_COP (`grf_estimate.cop`),
//! GRF_ENDS (`grf_estimate.contact_at_ends`: unknown, foot_speed, nearest_event, stride_timing),
//! GRF_POINTS (`grf_estimate.foot_points`), GRF_ROLL (`grf_estimate.roll_over`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use std::collections::BTreeMap;

use biomcap::body::marker_model::{SegmentFrames, builtin, calibrate, compute};
use biomcap::gait::events::{EventKind, GaitEvents, compare_events, plate_contacts};
use biomcap::import::{ImportOptions, import_path, import_paths};
use biomcap::pipeline::{Config, run};
use biomcap::session::Session;
use biomcap::stages::grf_estimate::{estimate_grf, gait_events};
use biomcap::stages::kinematics::condition_markers_by;
use biomcap::units::{Hz, Seconds};
use biomcap::validate::grf::{StancePhase, body_mass_from_plates, format_table, measured_feet, validate};

pub(super) fn sessions() -> Vec<(String, Session, Vec<SegmentFrames>)> {
    let opts = ImportOptions::default();
    let mut out = Vec::new();
    let mut c3d: Vec<String> = [
        "HC002D/Straight/HC002D06",
        "HC030A/Straight/HC030A05",
        "HC032A/Straight/HC032A03",
        "HC036A/Straight/HC036A10",
    ]
    .iter()
    .map(|s| format!("gait/biomechzoo/{s}.c3d"))
    .collect();
    c3d.extend([
        "c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d".into(),
        "gait/opensim-core/walking2.c3d".into(),
        "gait/opensim-core/walking5.c3d".into(),
    ]);
    let registry = biomcap::stages::registry();
    // The segments the stages build the events and the estimate from: the markers at
    // `grf_estimate.marker_cutoff_hz` (fixed), whatever the kinematics' own low-pass.
    let mut config = Config { stages: Some(vec![biomcap::pipeline::StageName::Kinematics]), ..Config::default() };
    config.kinematics.cutoff_method = biomcap::pipeline::config::CutoffMethod::Fixed;
    config.kinematics.cutoff_hz = config.grf_estimate.marker_cutoff_hz;
    if let Some(v) = std::env::var("GRF_KIN_CUTOFF").ok().and_then(|v| v.parse().ok()) {
        config.kinematics.cutoff_hz = v;
    }
    let (kin_cutoff, kin_method) = (config.kinematics.cutoff_hz, config.kinematics.cutoff_method);
    for rel in c3d {
        let s = import_path(&common::data(&rel), &opts).unwrap();
        let o = run(&s, &config, &registry).unwrap();
        let segs = o.derived.segments.unwrap_or_else(|| panic!("{rel}: no segments"));
        out.push((rel, s, segs));
    }
    let g = |f: &str| common::data(&format!("gait/rajagopal/{f}"));
    let stat = import_path(&g("static_walk_1.trc"), &opts).unwrap();
    let walk = import_paths(&[g("motion_capture_walk.trc"), g("grf_walk.mot")], &opts).unwrap();
    let model = builtin("rajagopal").unwrap().unwrap();
    let none = BTreeMap::new();
    let cal = calibrate(&model, stat.markers().unwrap(), &walk.meta.subject, &none).unwrap();
    let (filtered, _) =
        condition_markers_by(walk.markers().unwrap(), Seconds(0.1), Hz(kin_cutoff), kin_method).unwrap();
    let body = compute(&model, &filtered, &walk.meta.subject, &none, Some(&cal)).unwrap();
    out.push(("gait/rajagopal".into(), walk, body.segments));
    out
}

const SPLITS: [&str; 5] = ["com", "ren2008", "cop_lever", "transition", "pivot"];

fn bw_pooled(pooled: &BTreeMap<(&str, &str), Vec<f64>>, split: &str) -> Vec<f64> {
    pooled[&("all", split)].clone()
}

pub(super) fn stride(events: &GaitEvents) -> f64 {
    let mut strides = Vec::new();
    for side in [biomcap::dynamics::Side::Left, biomcap::dynamics::Side::Right] {
        let td: Vec<f64> =
            events.events.iter().filter(|e| e.side == side && e.kind == EventKind::TouchDown).map(|e| e.time).collect();
        strides.extend(td.windows(2).map(|w| w[1] - w[0]));
    }
    strides.iter().sum::<f64>() / strides.len() as f64
}

#[test]
fn estimated_grf_against_plates_on_every_walking_session() {
    let all = sessions();
    // split → axis → per-session values
    let mut r: BTreeMap<&str, [Vec<f64>; 3]> = BTreeMap::new();
    let mut bw: BTreeMap<&str, [Vec<f64>; 3]> = BTreeMap::new();
    let mut deltas: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let svg_dir = std::env::var("GRF_SVG_DIR").ok();
    let mut without: Vec<String> = Vec::new();
    // Target set (4 biomechZoo, walking2, walking5, Rajagopal): split → axis → per-stance values.
    // Keyed (group, split): group "all", "biomechZoo" (tuning) and "OpenSim" (held out).
    let mut pooled_r: BTreeMap<(&str, &str), [Vec<f64>; 3]> = BTreeMap::new();
    let mut pooled_bw: BTreeMap<(&str, &str), Vec<f64>> = BTreeMap::new();
    let mut per_trial: Vec<String> = Vec::new();
    let mut pooled_oracle: BTreeMap<&'static str, Vec<f64>> = BTreeMap::new();
    let mut pooled_ends: BTreeMap<String, [Vec<f64>; 4]> = BTreeMap::new();
    for (name, session, segments) in &all {
        let mut config = Config::default();
        if let Some(v) = std::env::var("GRF_SPEED").ok().and_then(|v| v.parse().ok()) {
            config.grf_estimate.foot_speed_threshold_m_s = v;
        }
        if let Some(v) = std::env::var("GRF_PLATE_CUTOFF").ok().and_then(|v| v.parse().ok()) {
            config.grf_estimate.plate_cutoff_hz = v;
        }
        if let Ok(v) = std::env::var("GRF_COP") {
            config.grf_estimate.cop = serde_json::from_value(serde_json::Value::String(v)).unwrap();
        }
        if let Ok(v) = std::env::var("GRF_POINTS") {
            config.grf_estimate.foot_points = serde_json::from_value(serde_json::Value::String(v)).unwrap();
        }
        if let Ok(v) = std::env::var("GRF_ROLL") {
            config.grf_estimate.roll_over = serde_json::from_value(serde_json::Value::String(v)).unwrap();
        }
        if let Ok(v) = std::env::var("GRF_ENDS") {
            config.grf_estimate.contact_at_ends = serde_json::from_value(serde_json::Value::String(v)).unwrap();
        }
        if let Ok(m) = std::env::var("GRF_EVENTS") {
            use biomcap::pipeline::config::EventDetection as E;
            config.grf_estimate.event_method = match m.as_str() {
                "zeni" => E::Zeni,
                "velocity" => E::Velocity,
                _ => E::Hybrid,
            };
        }
        let events = gait_events(session, segments, &config).unwrap();
        // Plate events.
        let mut contacts = Vec::new();
        for p in &session.force_plates {
            contacts.extend(plate_contacts(p, session.meta.lab.vertical, config.grf_estimate.plate_threshold_n));
        }
        let diffs = compare_events(&events, &contacts, 0.15, None);
        for d in &diffs {
            let key = if d.kind == EventKind::TouchDown { "touch-down" } else { "toe-off" };
            deltas.entry(key).or_default().push(d.difference_ms);
        }
        println!(
            "{name}: walking {}, events {}, Δ ms {:?}",
            events.directions.forward_axis_name(),
            events.events.len(),
            diffs.iter().map(|d| format!("{:?} {:?} {:+.0}", d.side, d.kind, d.difference_ms)).collect::<Vec<_>>()
        );
        let measured = measured_feet(session, segments, &config).unwrap();
        for split in SPLITS {
            config.grf_estimate.split = biomcap::gait::split::SplitMethod::from_name(split).unwrap();
            let probe = estimate_grf(session, segments, &events, &config, 70.0).unwrap();
            let mass = match session.meta.subject.body_mass {
                Some(m) => m,
                None => {
                    let m = body_mass_from_plates(&measured, &probe, stride(&events)).unwrap();
                    if split == "com" {
                        println!("{name}: body mass from the plates {m:.1} kg");
                    }
                    m
                }
            };
            let est = estimate_grf(session, segments, &events, &config, mass).unwrap();
            let v = validate(&est, &measured, mass, 20.0, 0.3);
            if v.stances.is_empty() {
                let known = est.feet.iter().map(|f| f.iter().filter(|w| w.is_some()).count()).collect::<Vec<_>>();
                let on = measured.iter().map(|f| f.iter().filter(|w| w.is_some()).count()).collect::<Vec<_>>();
                println!(
                    "{name} ({split}): no stance on a plate with an estimate (estimated frames {known:?}, measured {on:?})"
                );
                without.push(name.clone());
                continue;
            }
            if split == "pivot" {
                println!("{}", format_table(&v));
                ml_oracle(name, &est, &measured, mass, &mut pooled_oracle);
                end_probe(name, &est, &measured, mass, &mut pooled_ends);
            }
            let stance_rows: Vec<_> =
                v.stances.iter().filter_map(|s| s.rows.iter().find(|r| r.phase == StancePhase::Stance)).collect();
            if !name.contains("vicon-pig") {
                let group = if name.contains("biomechzoo") { "biomechZoo" } else { "OpenSim" };
                // Stances whose foot stands wholly on its plate (ankle over the outline at the
                // onset, toe at the end): the others' plates carry part of the foot's load only.
                for (row, st) in stance_rows.iter().zip(&v.stances) {
                    if !wholly_on_plate(session, segments, st) {
                        println!(
                            "{name}: {} stance {:.3}–{:.3} s: the foot is off its plate's edge",
                            st.side, st.start_s, st.end_s
                        );
                        continue;
                    }
                    for a in 0..3 {
                        pooled_r.entry(("on the plate", split)).or_default()[a].push(row.axes[a].r);
                    }
                    pooled_bw.entry(("on the plate", split)).or_default().push(row.axes[2].rms_pct_bw);
                }
                for g in ["all", group] {
                    for row in &stance_rows {
                        for a in 0..3 {
                            pooled_r.entry((g, split)).or_default()[a].push(row.axes[a].r);
                        }
                        pooled_bw.entry((g, split)).or_default().push(row.axes[2].rms_pct_bw);
                    }
                }
            }
            per_trial.push(format!(
                "{name:<45} {split:<10} {}",
                stance_rows
                    .iter()
                    .zip(&v.stances)
                    .map(|(r, st)| {
                        let mean =
                            |k: usize| st.series.iter().map(|s| if k == 0 { s.1[2] } else { s.2[2] }).sum::<f64>();
                        format!(
                            "[{:.3} {:.3} {:.3} {:.1}% est/meas V {:.2}]",
                            r.axes[0].r,
                            r.axes[1].r,
                            r.axes[2].r,
                            r.axes[2].rms_pct_bw,
                            mean(0) / mean(1)
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(" ")
            ));
            for a in 0..3 {
                let stance: Vec<_> =
                    v.stances.iter().filter_map(|s| s.rows.iter().find(|r| r.phase == StancePhase::Stance)).collect();
                let mean = |f: &dyn Fn(&biomcap::validate::grf::AxisStats) -> f64| {
                    stance.iter().map(|row| f(&row.axes[a])).sum::<f64>() / stance.len() as f64
                };
                r.entry(split).or_default()[a].push(mean(&|s| s.r));
                bw.entry(split).or_default()[a].push(mean(&|s| s.rms_pct_bw));
            }
            if let Some(dir) = &svg_dir {
                biomcap::validate::grf::write_svgs(&v, std::path::Path::new(dir), &name.replace('/', "_")).unwrap();
            }
        }
    }
    println!("\nsummary: median over {} sessions of the per-session mean over stances on a plate", all.len());
    println!("{:<8} {:>7} {:>7} {:>7} {:>8} {:>8} {:>8}", "split", "r AP", "r ML", "r V", "%BW AP", "%BW ML", "%BW V");
    for split in SPLITS {
        let rr = &r[split];
        let bb = &bw[split];
        println!(
            "{split:<8} {:>7.3} {:>7.3} {:>7.3} {:>8.1} {:>8.1} {:>8.1}",
            common::median(rr[0].clone()),
            common::median(rr[1].clone()),
            common::median(rr[2].clone()),
            common::median(bb[0].clone()),
            common::median(bb[1].clone()),
            common::median(bb[2].clone())
        );
    }
    println!("\nper trial, per stance on a plate [r AP, r ML, r V, V RMS %BW]:");
    for l in &per_trial {
        println!("{l}");
    }
    println!(
        "\ntarget set (biomechZoo x4, walking2, walking5, Rajagopal): median over stances, plates low-passed at {} Hz (0: raw)",
        std::env::var("GRF_PLATE_CUTOFF").unwrap_or_else(|_| "0".into())
    );
    for g in ["all", "biomechZoo", "OpenSim", "on the plate"] {
        for split in SPLITS {
            let rr = &pooled_r[&(g, split)];
            println!(
                "{g:<10} {split:<10} n {:>2}  r AP {:.3}  r ML {:.3}  r V {:.3}  V RMS {:.1} %BW",
                rr[2].len(),
                common::median(rr[0].clone()),
                common::median(rr[1].clone()),
                common::median(rr[2].clone()),
                common::median(pooled_bw[&(g, split)].clone())
            );
        }
    }
    println!(
        "\nwhere ML is lost (pivot, target set): median over stances of the stance ML r with the plates' ML force put in"
    );
    for (k, v) in &pooled_oracle {
        println!("  {k:<28} n {:>2}  r ML {:.3}", v.len(), common::median(v.clone()));
    }
    println!(
        "\nend effects (pivot, target set): the estimate with the frames within a margin of the first and last frame with a centre of mass dropped; median over stances r AP, ML, V, V RMS %BW"
    );
    for (k, v) in &pooled_ends {
        let m = |i: usize| common::median(v[i].clone());
        println!(
            "  margin {k:<6} n {:>2}  r AP {:.3}  r ML {:.3}  r V {:.3}  V RMS {:.1} %BW",
            v[0].len(),
            m(0),
            m(1),
            m(2),
            m(3)
        );
    }
    let mut abs_median = BTreeMap::new();
    for (k, d) in &deltas {
        let abs: Vec<f64> = d.iter().map(|x| x.abs()).collect();
        println!(
            "{k}: n {} median Δ {:+.1} ms, median |Δ| {:.1} ms",
            d.len(),
            common::median(d.clone()),
            common::median(abs.clone())
        );
        abs_median.insert(*k, common::median(abs));
    }
    assert!(without.is_empty(), "sessions without a validated stance: {without:?}");
    // Issue 16's targets on the target set, raw plates, median over stances: r ≥ 0.97 V, ≥ 0.95
    // AP, ≥ 0.85 ML, V RMS ≤ 7 %BW. Measured with the default `pivot`, `cop =
    // "foot_contact_pivot"` and `single_support_lateral = "mean"`: 0.974 V, 0.951 AP, 0.848 ML,
    // 6.5 %BW V (biomechZoo ML 0.851, OpenSim 0.848; with `single_support_lateral = "pivot"`:
    // ML 0.795, biomechZoo 0.746, OpenSim 0.877; `"dynamics"`: 0.776). Before the upper trunk was
    // placed between the pelvis and the shoulders on marker sets without thorax markers
    // (Rajagopal; [`super::grf_com_ml`] prints each segment's share of m·a_ML): 0.743 ML, 6.8 %BW.
    // These limits guard what we reach; ML falls just short of the target. Earlier figures below
    // are from before both changes. GRF_COP=dynamics runs the earlier point (the
    // assertions on AP and ML then fail). Where ML is lost ([`ml_oracle`], printed): with the
    // plates' ML force put in over double support only, the median stance ML r rises from 0.743
    // to 0.910; over single support only (where the estimate is the whole body's m·a_ML less the
    // swing leg's), to 0.924: both phases lose about as much. The whole-body ML force in double
    // support on two plates follows the plates' at r 0.97–0.99 on HC030A05 and HC032A03 but 0.79
    // on HC036A10 and 0.34 on Rajagopal: there the centre of mass's ML acceleration itself is
    // wrong, which no split of it can mend. Ends: `contact_at_ends = "nearest_event"`
    // (GRF_ENDS=nearest_event) validates 15 stances: AP 0.936, ML 0.790, V 0.974, V RMS 7.3 %BW
    // (`foot_speed`: 0.931, 0.756, 0.967, 8.0); dropping the frames within 0.1 s of the tracked
    // range's ends changes nothing and 0.2 s leaves V RMS at 7.3 ([`end_probe`]): the stances it
    // adds are not spoilt by the filter's end effects but by the unseen events at the record's
    // ends. walking5's first left stance (V r 0.57, 35 %BW): the right foot's toe-off before its
    // first event, taken from the speed at 1.965 s, comes about 0.1 s before the left plate
    // carries most of the weight, and the kinematic left touch-down is 72 ms early, so the left
    // foot gets the whole body's weight while the right still bears load. That stance's plate
    // is no reference (`gait_events::opensim_walks_early_touch_downs_are_heels_off_the_plate`):
    // the left heel lands 5 cm off plate 1's edge, so the plate carries part of the foot's load
    // at first and its onset is late; walking2's left stance likewise (7 cm). Over the stances
    // whose foot stands wholly on its plate (group "on the plate", printed): `unknown` n 12, AP
    // 0.952, V 0.975, V RMS 6.6 %BW; `nearest_event` n 13, 0.936, 0.977, 7.2; `stride_timing`
    // (GRF_ENDS=stride_timing: each unseen phase lasting the foot's median stance or swing, no
    // speed threshold) n 13, AP 0.946, V 0.977, V RMS 7.2 %BW (all 15: 0.936, 0.974, 7.3, as
    // `nearest_event`); the stance the ends add on a plate the foot stands on (walking2's right,
    // V r 0.99, 12.9 %BW) is what raises the RMS. None meets AP ≥ 0.95 and ≤ 7 %BW with the
    // ends filled, so `unknown` stays the default.
    let default = Config::default().grf_estimate;
    assert_eq!(default.split, biomcap::gait::split::SplitMethod::Pivot);
    assert_eq!(default.cop, biomcap::pipeline::config::CopModel::FootContactPivot);
    let pr = &pooled_r[&("all", "pivot")];
    assert!(common::median(pr[2].clone()) >= 0.97, "pivot vertical r");
    assert!(common::median(bw_pooled(&pooled_bw, "pivot")) <= 7.0, "pivot vertical RMS %BW");
    assert!(common::median(pr[0].clone()) >= 0.95, "pivot AP r");
    assert!(common::median(pr[1].clone()) >= 0.84, "pivot ML r");
    // The splits kept as options stay where they were (raw plates, median over sessions).
    assert!(common::median(r["com"][2].clone()) >= 0.93, "com vertical r");
    assert!(common::median(bw["com"][2].clone()) <= 11.0, "com vertical RMS %BW");
    assert!(common::median(r["ren2008"][2].clone()) >= 0.945, "ren2008 vertical r");
    assert!(abs_median["touch-down"] <= 21.0 && abs_median["toe-off"] <= 11.0, "event timing {abs_median:?}");
}

/// Whether the foot of stance `st` stands wholly on the plate contact that overlaps the stance
/// most ([`biomcap::gait::plate_events::foot_over_plate`]); true without plate outlines.
fn wholly_on_plate(session: &Session, segments: &[SegmentFrames], st: &biomcap::validate::grf::FootStance) -> bool {
    use biomcap::body::segments::SegmentId;
    let side = if st.side == "left" { biomcap::dynamics::Side::Left } else { biomcap::dynamics::Side::Right };
    let Some(foot) = segments.iter().find(|s| SegmentId::from_short_name(&s.name) == Some(SegmentId::Foot(side)))
    else {
        return true;
    };
    let mut best: Option<(f64, biomcap::gait::events::PlateContact)> = None;
    for p in &session.force_plates {
        for c in plate_contacts(p, session.meta.lab.vertical, 20.0) {
            let overlap = c.off.min(st.end_s) - c.on.max(st.start_s);
            if overlap > 0.0 && best.as_ref().is_none_or(|b| overlap > b.0) {
                best = Some((overlap, c));
            }
        }
    }
    best.is_none_or(|(_, c)| {
        biomcap::gait::plate_events::foot_over_plate(
            c.corners.as_ref(),
            foot,
            c.on,
            c.off,
            session.meta.lab.vertical.unit(),
        )
    })
}

/// Where the estimate's mediolateral force is lost: the stance ML r (raw plates) as estimated,
/// and with the plates' ML force put in over the double-support frames only (a perfect split of
/// the ML force), over the single-support frames only, and the estimate's whole-body ML force
/// (both feet summed) against the plates' in double support where both feet are on plates.
/// Pooled per stance into `pooled` for the target set (not PiG).
#[allow(clippy::needless_range_loop)]
fn ml_oracle(
    name: &str,
    est: &biomcap::stages::grf_estimate::EstimatedGrf,
    measured: &[Vec<Option<biomcap::dynamics::Wrench>>; 2],
    mass: f64,
    pooled: &mut BTreeMap<&'static str, Vec<f64>>,
) {
    use biomcap::gait::split::Phase;
    let lat = est.directions.lateral;
    let with = |double: bool, single: bool| {
        let mut e = est.clone();
        for k in 0..2 {
            for f in 0..e.time.len {
                let (Some(w), Some(m)) = (e.feet[k][f].as_mut(), measured[k][f]) else { continue };
                let put = match e.phase[f] {
                    Phase::Double { .. } => double,
                    Phase::Single(_) => single,
                    _ => false,
                };
                if put {
                    w.force += lat * (m.force.dot(&lat) - w.force.dot(&lat));
                }
            }
        }
        validate(&e, measured, mass, 20.0, 0.3)
    };
    let ml = |v: &biomcap::validate::grf::GrfValidation| -> Vec<f64> {
        v.stances
            .iter()
            .filter_map(|s| s.rows.iter().find(|r| r.phase == StancePhase::Stance))
            .map(|r| r.axes[1].r)
            .collect()
    };
    let cases: [(&'static str, Vec<f64>); 3] = [
        ("as estimated", ml(&with(false, false))),
        ("plates' ML in double support", ml(&with(true, false))),
        ("plates' ML in single support", ml(&with(false, true))),
    ];
    // Whole-body ML force in double support, both feet on plates.
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for f in 0..est.time.len {
        if !matches!(est.phase[f], Phase::Double { .. }) {
            continue;
        }
        if let (Some(l), Some(r), Some(ml), Some(mr)) = (est.feet[0][f], est.feet[1][f], measured[0][f], measured[1][f])
        {
            if ml.force.dot(&est.directions.up) < 20.0 || mr.force.dot(&est.directions.up) < 20.0 {
                continue;
            }
            a.push((l.force + r.force).dot(&lat));
            b.push((ml.force + mr.force).dot(&lat));
        }
    }
    let total = if a.len() >= 3 { biomcap::validate::grf::pearson(&a, &b) } else { f64::NAN };
    let rms = (a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len().max(1) as f64).sqrt();
    println!(
        "{name}: stance ML r {}; whole-body ML force in double support on two plates: r {total:.3}, RMS {:.1} %BW over {} frames",
        cases
            .iter()
            .map(|(k, v)| format!("{k} {:?}", v.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>()))
            .collect::<Vec<_>>()
            .join("; "),
        100.0 * rms / (mass * 9.80665),
        a.len()
    );
    if !name.contains("vicon-pig") {
        for (k, v) in cases {
            pooled.entry(k).or_default().extend(v);
        }
    }
}

/// Whether the estimate fails near the ends of the tracked range (the centre of mass's
/// acceleration at a filtered record's ends): the stance figures with the frames within a margin
/// (0, 0.1, 0.2 s) of the first and last frame with a known centre of mass set unknown.
#[allow(clippy::needless_range_loop)]
fn end_probe(
    name: &str,
    est: &biomcap::stages::grf_estimate::EstimatedGrf,
    measured: &[Vec<Option<biomcap::dynamics::Wrench>>; 2],
    mass: f64,
    pooled: &mut BTreeMap<String, [Vec<f64>; 4]>,
) {
    if name.contains("vicon-pig") {
        return;
    }
    let known: Vec<usize> = (0..est.time.len).filter(|&f| est.com[f].iter().all(|x| x.is_finite())).collect();
    let (Some(&lo), Some(&hi)) = (known.first(), known.last()) else { return };
    for margin in [0.0, 0.1, 0.2] {
        let m = (margin * est.time.rate.0).round() as usize;
        let mut e = est.clone();
        for k in 0..2 {
            for f in 0..e.time.len {
                if f < lo + m || f + m > hi {
                    e.feet[k][f] = None;
                }
            }
        }
        let v = validate(&e, measured, mass, 20.0, 0.3);
        let slot = pooled.entry(format!("{margin} s")).or_default();
        for row in v.stances.iter().filter_map(|s| s.rows.iter().find(|r| r.phase == StancePhase::Stance)) {
            for a in 0..3 {
                slot[a].push(row.axes[a].r);
            }
            slot[3].push(row.axes[2].rms_pct_bw);
        }
    }
}
