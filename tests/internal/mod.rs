//! The tests on real recordings that reach the crate's internals (stages, domain modules,
//! channel codecs). They are compiled into the library's own test build, where `pub(crate)`
//! items are visible, and keep their `use biomcap::…` lines through the crate's
//! `extern crate self as biomcap` (test builds only). `cargo test --lib internal::AREA::` runs one
//! area. Tests that run the `biomcap` command (they need `CARGO_BIN_EXE_biomcap`, which Cargo
//! sets only for integration tests) and tests of the public API alone are in `tests/suite/`.

#[path = "../suite/common/mod.rs"]
mod common;
mod marker_model_util;
#[allow(dead_code)]
mod opensim_model;

mod activation;
mod activation_emg;
mod activation_factors;
mod activation_velocity;
mod c3d_corpus;
mod c3d_fuzz;
mod c3d_gait;
mod c3d_plates;
mod c3d_session;
mod c3d_to_mcap;
mod c3d_type4;
mod c3d_variants;
mod chunked_writer;
mod dynamics_body;
mod dynamics_props;
mod dynamics_real;
mod dynamics_segment;
mod emg_description;
mod emg_stage;
mod emg_sync;
mod events_on_plates;
#[cfg(feature = "cli")]
mod fatigue_cli;
mod fatigue_fit;
mod fatigue_liu;
mod fatigue_props;
mod fatigue_real_emg;
mod fatigue_stage;
mod fatigue_thesis;
mod fatigue_three_compartment;
mod gait_cycles;
mod gait_events;
mod grf_com_ml;
mod grf_estimate;
mod grf_turns;
mod import_dynamometer;
mod import_malformed;
mod import_nexus_csv;
mod import_opensim;
mod kinetics_cop;
mod kinetics_grf_source;
mod kinetics_opensim;
mod kinetics_options;
mod kinetics_pig;
mod lab_variants;
mod marker_model_c3d;
mod marker_model_cast;
mod marker_model_format;
mod marker_model_real;
mod mcap_roundtrip;
mod muscle_geometry;
mod muscles;
mod process_reuse;
mod raw_copy;
mod report_grf;
mod sagittal_2d;
mod scene;
mod signal_emg;
mod signal_filters;
mod signal_gaps;
mod signal_residual;
mod static_opt_solvers;
mod static_trial;
mod subject_layouts;
mod synth_lifting;
