//! Curved walks (issue 16 item 4): the anteroposterior and mediolateral axes of the ground
//! reaction estimated from kinematics, and of its validation against the plates, follow the
//! progression of each stride ([`biomcap::gait::events::stride_directions`]) where the walk turns;
//! a straight walk keeps its one direction (the trial's travel), so its figures are those of one
//! direction exactly.
//!
//! "One direction" is the estimate and the validation with the trial's direction at every frame
//! ([`biomcap::stages::grf_estimate::estimate_along`] with no per-frame direction), run in the same test. The four
//! biomechZoo Turn trials turn by about 90°; the trial's direction (first to last pelvis sample)
//! is the diagonal, 20–60° off the heading at the plates.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use super::common;
use super::gait_events::{OVERGROUND, c3d_with_segments, gait2354, rajagopal};

use biomcap::gait::events::{largest_turn_deg, local_forward, pelvis_track, stride_directions};
use biomcap::pipeline::Config;
use biomcap::stages::grf_estimate::{EstimatedGrf, estimate_along, estimate_grf, gait_events};
use biomcap::validate::grf::{
    GrfValidation, StancePhase, flag_doubtful, format_table, measured_feet_checked, validate,
};

/// The biomechZoo Turn trials, relative to shared/data.
const TURNS: [&str; 4] = [
    "gait/biomechzoo/HC002D/Turn/HC002D25.c3d",
    "gait/biomechzoo/HC030A/Turn/HC030A22.c3d",
    "gait/biomechzoo/HC032A/Turn/HC032A18.c3d",
    "gait/biomechzoo/HC036A/Turn/HC036A23.c3d",
];

#[test]
fn straight_walks_keep_one_direction_and_turns_follow_each_stride() {
    let mut all: Vec<(String, _, _)> = OVERGROUND
        .iter()
        .map(|r| {
            let (s, g) = c3d_with_segments(r);
            (r.to_string(), s, g)
        })
        .collect();
    let (s, g) = rajagopal();
    all.push(("gait/rajagopal".into(), s, g));
    let (s, g) = gait2354();
    all.push(("gait/gait2354 (treadmill)".into(), s, g));
    for (name, session, segments) in &all {
        let events = gait_events(session, segments, &Config::default()).unwrap();
        let (pelvis, valid) = pelvis_track(segments).unwrap();
        let local = local_forward(&pelvis, &valid, &events.time, &events.directions);
        let turn = largest_turn_deg(&local, &events.directions);
        let curved = stride_directions(&pelvis, &valid, &events.time, &events.directions);
        println!(
            "{name}: walking {}, stride heading up to {turn:.1}° from the trial's, {}",
            events.directions.forward_axis_name(),
            if curved.is_some() { "curved (axes per stride)" } else { "straight (one direction)" }
        );
        assert_eq!(curved.is_some(), name.contains("/Turn/"), "{name}: {turn:.1}°");
        // A straight walk's estimate is the one-direction estimate, to the bit.
        if let (None, Some(m)) = (&curved, session.meta.subject.body_mass) {
            let a = estimate_grf(session, segments, &events, &Config::default(), m).unwrap();
            let b = estimate_along(session, segments, &events, &Config::default(), m, Vec::new()).unwrap().0;
            assert!(a.forward.is_empty());
            // (Debug text: NaN fields compare equal there.)
            assert!(format!("{a:?}") == format!("{b:?}"), "{name}: the estimate differs from one direction's");
        }
    }
}

/// `est` validated against the plates as `validate grf` does (raw plates, stances ≥ 0.3 s,
/// stances next to doubtful plate frames flagged).
fn scored(
    session: &biomcap::session::Session,
    segments: &[biomcap::body::marker_model::SegmentFrames],
    est: &EstimatedGrf,
    mass: f64,
) -> GrfValidation {
    let config = Config::default();
    let checked = measured_feet_checked(session, segments, &config).unwrap();
    let mut v = validate(est, &checked.wrenches, mass, config.grf_estimate.plate_threshold_n, 0.3);
    v.plate_cutoff_hz = Some(config.grf_estimate.plate_cutoff_hz);
    flag_doubtful(&mut v, &checked, &est.time);
    v
}

/// Whole-stance (r AP, r ML, r V, RMS V %BW) per stance, and whether it is doubtful.
fn stance_figures(v: &GrfValidation) -> Vec<([f64; 4], bool)> {
    v.stances
        .iter()
        .filter_map(|st| {
            let row = st.rows.iter().find(|r| r.phase == StancePhase::Stance)?;
            Some(([row.axes[0].r, row.axes[1].r, row.axes[2].r, row.axes[2].rms_pct_bw], st.doubtful))
        })
        .collect()
}

#[test]
fn turn_trials_ground_reaction_axes_follow_each_stride() {
    // (one direction?, subset) → per figure, the stances' values.
    let mut pooled: BTreeMap<(bool, &str), [Vec<f64>; 4]> = BTreeMap::new();
    let mut on_stride_axes: BTreeMap<bool, [Vec<f64>; 2]> = BTreeMap::new();
    for rel in TURNS {
        let (session, segments) = c3d_with_segments(rel);
        let config = Config::default();
        let events = gait_events(&session, &segments, &config).unwrap();
        let mass = session.meta.subject.body_mass.unwrap();
        let per_stride = estimate_grf(&session, &segments, &events, &config, mass).unwrap();
        assert!(!per_stride.forward.is_empty(), "{rel}: not taken as a curved walk");
        let one = estimate_along(&session, &segments, &events, &config, mass, Vec::new()).unwrap().0;
        // The two estimates scored on the stride's axes, the walker's own anteroposterior and
        // mediolateral: on the trial's one (diagonal) axis part of the well-estimated AP force
        // is scored as ML, which flatters the ML figure.
        let mut one_on_stride_axes = one.clone();
        one_on_stride_axes.forward = per_stride.forward.clone();
        for (est, label) in [(&one_on_stride_axes, "one direction"), (&per_stride, "per stride")] {
            let v = scored(&session, &segments, est, mass);
            for (fig, _) in stance_figures(&v) {
                println!(
                    "{rel} (estimate {label}, scored on the stride's axes) stance: AP r {:.3}, ML r {:.3}",
                    fig[0], fig[1]
                );
                let e = on_stride_axes.entry(label == "one direction").or_default();
                e[0].push(fig[0]);
                e[1].push(fig[1]);
            }
        }
        for (one_direction, est) in [(true, &one), (false, &per_stride)] {
            let v = scored(&session, &segments, est, mass);
            let label = if one_direction { "one direction" } else { "per stride" };
            println!("{rel} ({label}):\n{}", format_table(&v));
            for (fig, doubtful) in stance_figures(&v) {
                let line = format!(
                    "{rel} ({label}) stance: AP r {:.3}, ML r {:.3}, V r {:.3}, V RMS {:.1} %BW{}",
                    fig[0],
                    fig[1],
                    fig[2],
                    fig[3],
                    if doubtful { " (doubtful plate frames)" } else { "" }
                );
                println!("{line}");
                for subset in ["all", "not doubtful"] {
                    if subset == "not doubtful" && doubtful {
                        continue;
                    }
                    let e = pooled.entry((one_direction, subset)).or_default();
                    for (k, x) in fig.iter().enumerate() {
                        e[k].push(*x);
                    }
                }
            }
            if !one_direction {
                assert!(v.walking.contains("turning to"), "{rel}: {}", v.walking);
            }
        }
    }
    let med = |one: bool, subset: &str, k: usize| common::median(pooled[&(one, subset)][k].clone());
    for subset in ["all", "not doubtful"] {
        for one in [true, false] {
            println!(
                "turns, {subset} stances ({}): n {}, median AP r {:.3}, ML r {:.3}, V r {:.3}, V RMS {:.1} %BW",
                if one { "one direction" } else { "per stride" },
                pooled[&(one, subset)][0].len(),
                med(one, subset, 0),
                med(one, subset, 1),
                med(one, subset, 2),
                med(one, subset, 3)
            );
        }
    }
    let (one, stride) = (&on_stride_axes[&true], &on_stride_axes[&false]);
    let m = |v: &Vec<f64>| common::median(v.clone());
    println!(
        "turns, scored on the stride's axes: n {}, median AP r {:.3} -> {:.3}, ML r {:.3} -> {:.3} (estimate one \
         direction -> per stride)",
        one[0].len(),
        m(&one[0]),
        m(&stride[0]),
        m(&one[1]),
        m(&stride[1])
    );
    // The estimate per stride against the one-direction estimate, both on the walker's axes: ML
    // better, AP not worse; and as `validate grf` reports each (its own axes), ML better too.
    assert!(m(&stride[1]) > m(&one[1]) + 0.02, "ML r not better per stride on the stride's axes");
    assert!(m(&stride[0]) >= m(&one[0]), "AP r worse per stride on the stride's axes");
    assert!(med(false, "all", 1) > med(true, "all", 1) + 0.02, "ML r not better per stride");
    assert!(med(false, "all", 0) >= med(true, "all", 0), "AP r worse per stride");
}
