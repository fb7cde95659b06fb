//! `process` reuses the `kinematics` stage that estimating a missing body mass ran (issue #19):
//! on a walk without a mass (opensim-core walking2), the run that takes that output is the run
//! that computes the stage again, product for product, warning for warning and note for note.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use biomcap::import::{ImportOptions, import_path};
use biomcap::pipeline::{Config, StageInputs, run_with, run_with_prior};
use biomcap::process::estimate_missing_subject;

#[test]
fn reused_kinematics_give_the_same_run() {
    let mut session = import_path(&common::data("gait/opensim-core/walking2.c3d"), &ImportOptions::default()).unwrap();
    assert!(session.meta.subject.body_mass.is_none(), "the test needs a walk without a body mass");
    let (config, inputs, registry) = (Config::default(), StageInputs::default(), biomcap::stages::registry());
    let (warnings, prior) = estimate_missing_subject(&mut session, None, &inputs, &config, &registry);
    let prior = prior.expect("the mass estimate ran the kinematics stage");
    let mass = session.meta.subject.body_mass.expect("a mass estimated from the plates");
    eprintln!("walking2: {mass:.2} kg estimated; {warnings:?}");
    let reused = run_with_prior(&session, &inputs, &config, &registry, Some(prior)).unwrap();
    let again = run_with(&session, &inputs, &config, &registry).unwrap();
    eprintln!("stages {:?}; {} warnings, {} notes", reused.stages, reused.warnings.len(), reused.notes.len());
    assert_eq!(reused.stages, again.stages);
    assert!(reused.stages.contains(&"kinematics") && reused.stages.contains(&"activation"));
    assert_eq!(reused.warnings, again.warnings);
    assert_eq!(reused.notes, again.notes);
    // Debug text: every number written to round-trip (the same text is the same bits), NaN
    // equal to NaN, which `==` would not say.
    let (a, b) = (format!("{:?}", reused.derived), format!("{:?}", again.derived));
    eprintln!("products: {} characters of Debug text each", a.len());
    assert!(a == b, "the products differ");
}
