//! Issue 16 item 3: plate contacts whose foot stands only partly on the plate
//! ([`biomcap::dynamics::foot_outline`]) on the real walks of shared/data. Printed per contact:
//! the plate, the foot, its span, the outline point furthest beyond the plate's edge and how far
//! (the third-largest distance over the contact's frames; negative: that far inside). The
//! contacts the lab's own material names as heels landing off the plate (walking2 and walking5
//! left, PiG FlatFoot right, HC032A18 left, 2014004_C5_01 left) are withheld with a warning, the
//! loads there come from the estimate (`plates_then_estimated`) and `validate grf` scores none of
//! their frames; a contact wholly on its plate (HC030A05) gives no warning.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use biomcap::body::segments::SegmentId;
use biomcap::dynamics::Side;
use biomcap::dynamics::foot_outline::{foot_outline, off_plate};
use biomcap::import::{ImportOptions, import_path};
use biomcap::pipeline::config::GrfSource;
use biomcap::pipeline::products::GroundSource;
use biomcap::pipeline::{Config, StageName, run};
use biomcap::session::Session;
use biomcap::validate::grf::{measured_feet_checked, validate_session};

/// The contacts on which the foot stands partly off its plate: (trial, foot, plate). The first
/// five are those the events' ankle-at-onset/toe-at-end rule finds; the outline also finds
/// HC002D25's right heel (21 mm beyond plate 2's edge) and walking2's right heel (33 mm beyond
/// plate 1's), whose plates' first CoP lies 14 and 54 mm outside their outline (at the edge).
const PARTIAL: [(&str, Side, &str); 7] = [
    ("gait/opensim-core/walking2.c3d", Side::Left, "2"),
    ("gait/opensim-core/walking5.c3d", Side::Left, "1"),
    ("c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d", Side::Right, "1"),
    ("gait/biomechzoo/HC032A/Turn/HC032A18.c3d", Side::Left, "1"),
    ("gait/schreiber-moissenet-2019/2014004/2014004_C5_01.c3d", Side::Left, "2"),
    ("gait/biomechzoo/HC002D/Turn/HC002D25.c3d", Side::Right, "2"),
    ("gait/opensim-core/walking2.c3d", Side::Right, "1"),
];

fn import(rel: &str) -> Session {
    import_path(&common::data(rel), &ImportOptions::default()).unwrap()
}

/// Kinematics, events, estimate and kinetics over `s`; without a body mass in the file, the one
/// `process` estimates from the walk's plates.
fn stages(s: &Session, grf_source: GrfSource) -> biomcap::pipeline::PipelineRun {
    let mut s = s.clone();
    if s.meta.subject.body_mass.is_none() {
        let k = Config { stages: Some(vec![StageName::Kinematics]), ..Config::default() };
        let segments = run(&s, &k, &biomcap::stages::registry()).unwrap().derived.segments.unwrap();
        let m = biomcap::validate::grf::body_mass_from_walk(&s, &segments, &Config::default()).unwrap().unwrap();
        println!("body mass from the plates {:.1} kg (from partial contacts only: {})", m.kg, m.from_partial_contacts);
        s.meta.subject.body_mass = Some(m.kg);
    }
    let s = &s;
    let mut config = Config {
        stages: Some(vec![StageName::Kinematics, StageName::GaitEvents, StageName::GrfEstimate, StageName::Kinetics]),
        ..Config::default()
    };
    config.kinetics.grf_source = grf_source;
    run(s, &config, &biomcap::stages::registry()).unwrap()
}

#[test]
fn every_plate_contact_against_the_foot_outline() {
    let mut trials: Vec<&str> = super::gait_events::OVERGROUND.to_vec();
    trials.push("gait/schreiber-moissenet-2019/2014001/2014001_C5_01.c3d");
    trials.push("gait/schreiber-moissenet-2019/2014004/2014004_C4_02.c3d");
    let config = Config::default();
    let tolerance = config.kinetics.plate_edge_tolerance_m;
    let mut found = Vec::new();
    let (mut partial_margins, mut whole_margins) = (Vec::new(), Vec::new());
    for rel in trials {
        let s = import(rel);
        let o = run(
            &s,
            &Config { stages: Some(vec![StageName::Kinematics]), ..Config::default() },
            &biomcap::stages::registry(),
        )
        .unwrap();
        let segments = o.derived.segments.unwrap();
        let checked = measured_feet_checked(&s, &segments, &config).unwrap();
        let up = s.meta.lab.vertical.unit();
        for c in &checked.contacts {
            let (Some(foot), Some(plate)) = (c.foot, s.force_plates.get(c.plate)) else { continue };
            let Some(corners) = plate.corners.as_ref() else { continue };
            let seg =
                segments.iter().find(|g| SegmentId::from_short_name(&g.name) == Some(SegmentId::Foot(foot))).unwrap();
            let outline = foot_outline(s.markers(), seg, foot);
            // Tolerance far below any distance: the point furthest out, wherever it is.
            let time = segments[0].time;
            // Every point's distance (the third largest over the contact), and the plate's CoP
            // at the contact's first frame against its edge (a heel landing off the plate loads
            // it first at the edge): evidence beside the outline, not part of the rule.
            let each: Vec<String> = outline
                .points
                .iter()
                .map(|p| {
                    let one = biomcap::dynamics::foot_outline::FootOutline { points: vec![p.clone()] };
                    off_plate(&one, corners, up, c.frames.clone(), f64::NEG_INFINITY).map_or("?".into(), |o| {
                        format!("{} {:+.0}", p.name.split(' ').next().unwrap_or(""), 1000.0 * o.outside_m)
                    })
                })
                .collect();
            let k = ((time.time(c.frames.start).0 - plate.time.start.0) * plate.time.rate.0).round() as usize;
            let first_cop = biomcap::dynamics::foot_outline::outside_distance(corners, plate.cop[k], up);
            let on_old_rule = old_rule(&s, plate, seg, time.time(c.frames.start).0, time.time(c.frames.end - 1).0);
            println!(
                "    points (mm beyond the edge) {each:?}; first CoP {:+.0} mm; ankle-at-onset/toe-at-end rule: {}",
                1000.0 * first_cop,
                if on_old_rule { "on" } else { "off" }
            );
            let Some(worst) = off_plate(&outline, corners, up, c.frames.clone(), f64::NEG_INFINITY) else {
                println!(
                    "{rel}: plate {} {} foot: {} frames, too few known to tell",
                    plate.name,
                    foot.name(),
                    c.frames.len()
                );
                assert!(!c.partial);
                continue;
            };
            println!(
                "{rel}: plate {} {} foot {:.3}–{:.3} s{}: outline {:?}; furthest {} {:+.0} mm{}",
                plate.name,
                foot.name(),
                time.time(c.frames.start).0,
                time.time(c.frames.end - 1).0,
                if c.doubtful { " (doubtful)" } else { "" },
                outline.points.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(),
                worst.point,
                1000.0 * worst.outside_m,
                if c.partial { " PARTIAL" } else { "" }
            );
            if c.partial {
                found.push((rel, foot, plate.name.clone()));
                partial_margins.push(worst.outside_m);
            } else if !c.doubtful {
                whole_margins.push(worst.outside_m);
            }
            assert_eq!(c.partial, !c.doubtful && worst.outside_m > tolerance, "{rel} plate {}", plate.name);
        }
    }
    let fold = |v: &[f64], f: fn(f64, f64) -> f64, init: f64| v.iter().fold(init, |a, b| f(a, *b));
    println!(
        "partial contacts {}: nearest {:.0} mm beyond the edge; contacts wholly on the plate {}: furthest {:+.0} mm (tolerance {:.0} mm)",
        partial_margins.len(),
        1000.0 * fold(&partial_margins, f64::min, f64::INFINITY),
        whole_margins.len(),
        1000.0 * fold(&whole_margins, f64::max, f64::NEG_INFINITY),
        1000.0 * tolerance
    );
    for (rel, foot, plate) in PARTIAL {
        assert!(
            found.iter().any(|f| f.0 == rel && f.1 == foot && f.2 == plate),
            "{rel}: {foot:?} on plate {plate} not found: {found:?}"
        );
    }
    assert_eq!(found.len(), PARTIAL.len(), "{found:?}");
}

/// The events' rule ([`biomcap::gait::plate_events::foot_over_plate`]: ankle over the plate at
/// the onset, toe at the end) on the plate's 20 N contact overlapping `t0..t1` most.
fn old_rule(
    s: &Session,
    plate: &biomcap::session::ForcePlate,
    foot: &biomcap::body::marker_model::SegmentFrames,
    t0: f64,
    t1: f64,
) -> bool {
    let contacts = biomcap::gait::events::plate_contacts(plate, s.meta.lab.vertical, 20.0);
    let best = contacts.iter().max_by(|a, b| {
        let o = |c: &biomcap::gait::events::PlateContact| c.off.min(t1) - c.on.max(t0);
        o(a).total_cmp(&o(b))
    });
    best.is_none_or(|c| {
        biomcap::gait::plate_events::foot_over_plate(c.corners.as_ref(), foot, c.on, c.off, s.meta.lab.vertical.unit())
    })
}

#[test]
fn partial_plate_contacts_are_withheld_with_a_warning_and_the_estimate_stands_in() {
    let mut estimated_total = 0;
    for (rel, foot, plate) in PARTIAL {
        let s = import(rel);
        let o = stages(&s, GrfSource::PlatesThenEstimated);
        let side = foot.name();
        let w: Vec<&String> =
            o.warnings.iter().filter(|w| w.contains(&format!("the {side} foot stands partly off the plate"))).collect();
        println!("{rel}: {w:?}");
        let prefix = format!("kinetics: plate {plate}, ");
        let warning = w.iter().find(|w| w.starts_with(&prefix)).unwrap_or_else(|| panic!("{rel}: {:?}", o.warnings));
        // The span the warning names.
        let span = warning[prefix.len()..].split(" s:").next().unwrap();
        let (t0, t1) = span.split_once('–').unwrap();
        let (t0, t1): (f64, f64) = (t0.parse().unwrap(), t1.parse().unwrap());
        let loads = o.derived.joint_loads.unwrap();
        let nj = loads.names.len();
        let col = |j: &str| loads.names.iter().position(|x| x == j).unwrap();
        let suffix = if foot == Side::Left { "_l" } else { "_r" };
        let (mut estimated, mut frames) = (0, 0);
        for f in 0..loads.time.len {
            let t = loads.time.time(f).0;
            if !(t0..=t1).contains(&t) {
                continue;
            }
            frames += 1;
            for j in ["hip", "knee", "ankle"] {
                let i = f * nj + col(&format!("{j}{suffix}"));
                assert_ne!(loads.source[i], GroundSource::Plates, "{rel} {j}{suffix} at {t:.3} s from a partial plate");
                if j == "ankle" && loads.valid[i] {
                    assert_eq!(loads.source[i], GroundSource::Estimated);
                    estimated += 1;
                }
            }
        }
        println!("{rel}: {side} foot {t0:.3}–{t1:.3} s: {frames} frames, ankle load from the estimate at {estimated}");
        // Where the estimate is known (walking5's left contact precedes its first kinematic event:
        // contact unknown there with the default `contact_at_ends = "unknown"`) it stands in.
        assert!(frames >= 20, "{rel}: {frames} frames");
        estimated_total += estimated;
        // With the plates only, the foot is unknown there.
        let plates_only = stages(&s, GrfSource::Plates).derived.joint_loads.unwrap();
        for f in 0..plates_only.time.len {
            let t = plates_only.time.time(f).0;
            if (t0..=t1).contains(&t) {
                assert!(!plates_only.valid[f * nj + col(&format!("ankle{suffix}"))], "{rel} at {t:.3} s");
            }
        }
        // `validate grf` scores none of its frames and names the span.
        let (v, _) = validate_session(&s, &Config::default()).unwrap();
        assert!(
            v.plate_faults.iter().any(|f| f.starts_with(&format!("plate {plate}, {span} s: the {side} foot"))),
            "{:?}",
            v.plate_faults
        );
        for st in v.stances.iter().filter(|st| st.side == side) {
            assert!(st.end_s < t0 || st.start_s > t1, "{rel}: stance {:.3}–{:.3} s scored", st.start_s, st.end_s);
        }
        println!("{rel}: validate grf: {} stances scored, faults {:?}", v.stances.len(), v.plate_faults);
    }
    println!("ankle loads from the estimate over the partial contacts: {estimated_total} frames");
    assert!(estimated_total > 100, "{estimated_total}");
}

#[test]
fn a_foot_wholly_on_its_plate_gives_no_warning() {
    let rel = "gait/biomechzoo/HC030A/Straight/HC030A05.c3d";
    let s = import(rel);
    let o = stages(&s, GrfSource::PlatesThenEstimated);
    println!("{rel}: warnings {:?}", o.warnings);
    assert!(o.warnings.iter().all(|w| !w.contains("plate")), "{:?}", o.warnings);
    let loads = o.derived.joint_loads.unwrap();
    let nj = loads.names.len();
    for j in ["ankle_l", "ankle_r"] {
        let c = loads.names.iter().position(|x| x == j).unwrap();
        let plates = (0..loads.time.len).filter(|f| loads.source[f * nj + c] == GroundSource::Plates).count();
        println!("{rel}: {j} from the plates at {plates} frames");
        assert!(plates >= 40, "{j}: {plates}");
    }
}
