//! The processing stages, each a pure function over the session (see [`crate::pipeline::Stage`]).

pub(crate) mod activation;
pub(crate) mod emg;
pub(crate) mod fatigue;
pub(crate) mod gait_cycles;
pub(crate) mod grf_cop;
pub(crate) mod grf_estimate;
pub(crate) mod kinematics;
pub(crate) mod kinetics;
pub(crate) mod muscles;

use crate::pipeline::Stage;

/// Every stage the pipeline knows, in no particular order (the runner orders them).
pub fn registry() -> Vec<&'static dyn Stage> {
    vec![
        &kinematics::Kinematics,
        &kinetics::Kinetics,
        &grf_estimate::GaitEventsStage,
        &grf_estimate::GrfEstimate,
        &gait_cycles::GaitCyclesStage,
        &emg::EmgStage,
        &fatigue::FatigueStage,
        &fatigue::FatigueEmgStage,
        &muscles::Muscles,
        &activation::ActivationStage,
    ]
}
