//! Full-file versions of the fixture tests, through the C3D importer (enable after the merge).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::Path;

use biomcap::body::marker_model::{builtin_models, compute, select_model};
use biomcap::import::ImportOptions;

fn run(rel: &str, expect_model: &str) {
    let path = Path::new("../shared/data").join(rel);
    let bytes = std::fs::read(&path).unwrap();
    let s = biomcap::import::c3d::import_bytes(&bytes, &path, &ImportOptions::default()).unwrap();
    let m = s.markers().unwrap();
    let models = builtin_models().unwrap();
    let model = select_model(&models, &m.names).unwrap();
    assert_eq!(model.name, expect_model);
    let k = compute(model, m, &s.meta.subject, &BTreeMap::new(), None).unwrap();
    for seg in ["thigh_l", "thigh_r", "shank_l", "shank_r"] {
        let l = k.segments.iter().find(|x| x.name == seg).unwrap().lengths();
        let mean = l.iter().sum::<f64>() / l.len() as f64;
        let sd = (l.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / l.len() as f64).sqrt();
        assert!(
            mean > 0.25 && mean < 0.5 && sd < 0.005,
            "{rel} {seg}: {mean} ± {sd}"
        );
    }
}

#[test]
#[ignore = "needs the C3D reader"]
fn pig_full_motion_file() {
    run(
        "c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d",
        "plug-in-gait-full",
    );
}

#[test]
#[ignore = "needs the C3D reader"]
fn biomechzoo_straight_walks() {
    for f in [
        "HC002D/Straight/HC002D06.c3d",
        "HC030A/Straight/HC030A05.c3d",
        "HC032A/Straight/HC032A03.c3d",
        "HC036A/Straight/HC036A10.c3d",
    ] {
        run(&format!("gait/biomechzoo/{f}"), "plug-in-gait-full");
    }
}

#[test]
#[ignore = "needs the C3D reader"]
fn opensim_walking_files() {
    run("gait/opensim-core/walking2.c3d", "fullbody-2009");
    run("gait/opensim-core/walking5.c3d", "fullbody-2009");
}
