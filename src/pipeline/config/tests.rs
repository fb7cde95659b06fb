//! Tests of the configuration: parsing, defaults, range checks.

use super::*;

#[test]
fn file_paths_are_relative_to_the_config_folder() {
    let mut c =
        Config::from_toml("[kinematics]\nstatic_trial = \"st.c3d\"\n[emg]\nmvc_session = \"/abs/mvc.mcap\"\n", "x")
            .unwrap();
    c.resolve_paths(Path::new("cfg"));
    assert_eq!(Path::new(&c.kinematics.static_trial), Path::new("cfg/st.c3d"));
    assert_eq!(c.emg.mvc_session, "/abs/mvc.mcap");
}

#[test]
fn default_text_is_the_default_config() {
    assert_eq!(Config::from_toml(DEFAULT_TOML, "default").unwrap(), Config::default());
}

#[test]
fn every_parameter_is_documented() {
    let full = Config {
        subject: SubjectOverrides {
            body_mass_kg: Some(1.0),
            height_m: Some(1.0),
            leg_length_left_m: Some(1.0),
            leg_length_right_m: Some(1.0),
            knee_width_left_m: Some(1.0),
            knee_width_right_m: Some(1.0),
            ankle_width_left_m: Some(1.0),
            ankle_width_right_m: Some(1.0),
            other: [("InterAsisDistance".to_string(), 1.0)].into(),
        },
        kinetics: KineticsConfig { segment_mass_kg: [("thigh".to_string(), 8.98)].into(), ..KineticsConfig::default() },
        fatigue: FatigueConfig {
            rates: [("knee".to_string(), JointRatesConfig { fatigue_per_s: 0.01, recovery_per_s: 0.001 })].into(),
            ..FatigueConfig::default()
        },
        ..Config::default()
    };
    let text = full.to_toml();
    for line in text.lines() {
        if let Some((key, _)) = line.split_once(" = ") {
            assert!(DEFAULT_TOML.contains(&format!("{key} = ")), "{key} is not in DEFAULT_TOML");
        }
    }
}

/// Every numeric key is range-checked where it enters, with the key named: values that made
/// `process` run for minutes (a fatigue gain of 1e9), non-finite subject values, absurd
/// frequencies and durations.
#[test]
fn numbers_out_of_range_name_their_key() {
    for (text, key) in [
        ("[fatigue]\ndevelopment_gain_per_s = 1e9\n", "fatigue.development_gain_per_s"),
        ("[fatigue]\nrelaxation_gain_per_s = 1e6\n", "fatigue.relaxation_gain_per_s"),
        ("[fatigue.rates.knee]\nfatigue_per_s = 1e7\nrecovery_per_s = 0.001\n", "fatigue.rates.knee.fatigue_per_s"),
        ("[fatigue]\nrest_between_s = 1e12\n", "fatigue.rest_between_s"),
        ("[kinematics]\ncutoff_hz = inf\n", "kinematics.cutoff_hz"),
        ("[kinematics]\ngap_fill_max_s = nan\n", "kinematics.gap_fill_max_s"),
        ("[emg]\nrate_hz = 1e9\n", "emg.rate_hz"),
        ("[grf_estimate]\nfloor_height_m = -1e9\n", "grf_estimate.floor_height_m"),
        ("[activation]\nvelocity_cutoff_hz = nan\n", "activation.velocity_cutoff_hz"),
        ("[subject]\nbody_mass_kg = 0.0\n", "subject.body_mass_kg"),
        ("[subject]\nbody_mass_kg = nan\n", "subject.body_mass_kg"),
        ("[subject]\nleg_length_left_m = -0.9\n", "subject.leg_length_left_m"),
        ("[subject]\nheight_m = inf\n", "subject.height_m"),
        ("[subject.other]\nInterAsisDistance = nan\n", "subject.other.InterAsisDistance"),
    ] {
        let e = Config::from_toml(text, "c.toml").unwrap_err().to_string();
        assert!(e.starts_with("c.toml:") && e.contains(key), "{text}: {e}");
    }
    // The published values and the defaults pass.
    let ok =
        "[fatigue]\ndevelopment_gain_per_s = 10.0\nrelaxation_gain_per_s = 100.0\n[subject]\nbody_mass_kg = 500.0\n";
    assert!(Config::from_toml(ok, "c.toml").is_ok());
}

/// Cut-offs at or above half the session's rate are refused with the key and the rate.
#[test]
fn cutoffs_are_checked_against_the_session_rates() {
    use crate::session::{PointKind, PointSeries, Session, TimeBase};
    use crate::units::{Hz, Seconds};
    let mut session = Session::default();
    let time = TimeBase::new(Hz(100.0), Seconds(0.0), 10);
    session.points.push(PointSeries::new_invalid(PointKind::Markers, time, vec!["A".into()], "m"));
    let c = Config { stages: Some(vec![StageName::Kinematics]), ..Config::default() };
    assert!(c.check_for_session(&session).is_ok());
    let c = Config {
        stages: Some(vec![StageName::Kinematics]),
        kinematics: KinematicsConfig { cutoff_hz: 50.0, ..KinematicsConfig::default() },
        ..Config::default()
    };
    let e = c.check_for_session(&session).unwrap_err().to_string();
    assert!(e.contains("kinematics.cutoff_hz") && e.contains("100 Hz"), "{e}");
    session.analogs.push(crate::session::AnalogChannel {
        name: "R_TA".into(),
        description: String::new(),
        unit: "V".into(),
        time: TimeBase::new(Hz(1000.0), Seconds(0.0), 10),
        samples: vec![0.0; 10],
    });
    let c = Config {
        stages: Some(vec![StageName::Emg]),
        emg: EmgConfig { cutoff_hz: 600.0, ..EmgConfig::default() },
        ..Config::default()
    };
    let e = c.check_for_session(&session).unwrap_err().to_string();
    assert!(e.contains("emg.cutoff_hz") && e.contains("1000 Hz"), "{e}");
    assert!(Config { stages: Some(vec![StageName::Emg]), ..Config::default() }.check_for_session(&session).is_ok());
}

#[test]
fn typos_and_bad_values_are_errors() {
    let e = Config::from_toml("[kinematics]\ncutof_hz = 5.0\n", "x.toml").unwrap_err().to_string();
    assert!(e.starts_with("x.toml:") && e.contains("cutof_hz"), "{e}");
    let e = Config::from_toml("[kinematics]\ncutoff_hz = -5.0\n", "x.toml").unwrap_err().to_string();
    assert!(e.contains("kinematics.cutoff_hz"), "{e}");
    let c = Config::from_toml("stages = [\"kinematics\"]\n[subject]\nbody_mass_kg = 61.5\n", "x").unwrap();
    assert_eq!(c.subject.body_mass_kg, Some(61.5));
    assert_eq!(c.kinematics, KinematicsConfig::default());
    let e = Config::from_toml("[fatigue]\nrepetitions = 0\n", "x").unwrap_err().to_string();
    assert!(e.contains("fatigue.repetitions"), "{e}");
    let e = Config::from_toml("[fatigue.rates.hip]\nfatigue_per_s = 0.01\nrecovery_per_s = 0.001\n", "x")
        .unwrap_err()
        .to_string();
    assert!(e.contains("fatigue.rates.hip"), "{e}");
    let c = Config::from_toml("[fatigue.rates.knee]\nfatigue_per_s = 0.02\nrecovery_per_s = 0.002\n", "x").unwrap();
    assert_eq!(c.fatigue.rates["knee"], JointRatesConfig { fatigue_per_s: 0.02, recovery_per_s: 0.002 });
}

/// Every choice is an enum: each spelling of `config --default` parses, a value outside the list
/// is refused naming the key's line and listing the accepted values.
#[test]
fn choices_parse_and_refuse_with_the_accepted_values() {
    let c = Config::from_toml(
        "stages = [\"kinematics\", \"fatigue_emg\"]\n[kinetics]\nsegment_table = \"deleva1996\"\n\
         [grf_estimate]\nsplit = \"cop_lever\"\nevent_method = \"zeni\"\n\
         [muscles]\nmodels = [\"static_optimisation\"]\nlimbs = [\"lower_leg\"]\n",
        "c.toml",
    )
    .unwrap();
    assert_eq!(c.stages, Some(vec![StageName::Kinematics, StageName::FatigueEmg]));
    assert_eq!(c.kinetics.segment_table, SegmentTableChoice::Deleva1996);
    assert_eq!(c.grf_estimate.split, SplitMethod::CopLever);
    assert_eq!(c.grf_estimate.event_method, EventDetection::Zeni);
    assert_eq!(c.muscles.models, [SharingModel::StaticOptimisation]);
    assert_eq!(c.muscles.limbs, [LimbModel::LowerLeg]);
    // The spellings round-trip through the provenance's TOML.
    assert_eq!(Config::from_toml(&c.to_toml(), "provenance").unwrap(), c);
    for (text, key, accepted) in [
        ("[kinetics]\nsegment_table = \"dempster\"\n", "segment_table", "deleva1996"),
        ("[grf_estimate]\nsplit = \"half\"\n", "split", "cop_lever"),
        ("[grf_estimate]\nevent_method = \"plates\"\n", "event_method", "velocity"),
        ("[muscles]\nmodels = [\"emg_driven\"]\n", "models", "static_optimisation"),
        ("[muscles]\nlimbs = [\"hand\"]\n", "limbs", "lower_leg"),
        ("[activation]\ncurve_set = \"thelen2003\"\n", "curve_set", "millard2012"),
        ("[activation]\ntendon = \"stiff\"\n", "tendon", "rigid_short"),
        ("stages = [\"kinematic\"]\n", "stages", "gait_cycles"),
    ] {
        let e = Config::from_toml(text, "c.toml").unwrap_err().to_string();
        assert!(e.starts_with("c.toml:") && e.contains(key) && e.contains(accepted), "{text}: {e}");
    }
}

/// Unset, `stages` is the default list and optional; the default text leaves it unset, so
/// `config --default` used as a file behaves as no file.
#[test]
fn stages_unset_are_the_default_list() {
    let c = Config::from_toml(DEFAULT_TOML, "default").unwrap();
    assert_eq!(c.stages, None);
    assert_eq!(c.stage_list(), StageName::DEFAULT);
    assert!(c.runs(StageName::Kinetics) && !c.runs(StageName::FatigueEmg));
    let c = Config { stages: Some(vec![StageName::FatigueEmg]), ..Config::default() };
    assert!(!c.runs(StageName::Kinetics) && c.runs(StageName::FatigueEmg));
}

/// A stage's provenance holds exactly the sections it reads, each under its header.
#[test]
fn sections_toml_holds_the_sections_asked() {
    let c = Config::default();
    let t = c.sections_toml(&[Section::GrfEstimate, Section::Kinetics]);
    let table: toml::Table = toml::from_str(&t).unwrap();
    assert_eq!(table.keys().collect::<Vec<_>>(), ["grf_estimate", "kinetics"]);
    assert!(t.contains("split = \"pivot\"") && t.contains("segment_table = \"ae1992\""), "{t}");
    assert_eq!(c.sections_toml(&[]), "");
}
