//! The configuration's closed choices as serde enums: each parses from the spelling the TOML
//! file uses (snake case) and is matched once, where it is used. A value outside the list is
//! refused when the file is read; the parser's message lists the accepted spellings and shows
//! the line of the key.
//!
//! Choices of a domain module keep their home there and derive serde themselves:
//! `grf_estimate.split` is [`crate::gait::split::SplitMethod`], `muscles.models`
//! [`crate::muscle::SharingModel`], `muscles.limbs` [`crate::muscle::LimbModel`].

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::body::segments::{SegmentTable, Sex, de_leva_omphalion_fraction};

/// `kinetics.segment_table`: the body-segment parameter table of inverse dynamics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentTableChoice {
    /// Ae, Tang & Yokoi 1992.
    #[default]
    Ae1992,
    /// de Leva 1996, the trunk split at the xiphion (mean omphalion).
    Deleva1996,
}

impl SegmentTableChoice {
    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            SegmentTableChoice::Ae1992 => "ae1992",
            SegmentTableChoice::Deleva1996 => "deleva1996",
        }
    }

    /// The table itself: de Leva's with the trunk split at the xiphion (mid(STRN, T10)) as the
    /// marker models split it (see [`SegmentTable::DeLeva1996Xiphion`] for the lower trunk's
    /// omphalion).
    pub fn table(self) -> SegmentTable {
        match self {
            SegmentTableChoice::Ae1992 => SegmentTable::Ae1992,
            SegmentTableChoice::Deleva1996 => {
                SegmentTable::DeLeva1996Xiphion { omphalion_fraction: de_leva_omphalion_fraction(Sex::Male) }
            }
        }
    }
}

/// `grf_estimate.event_method`: how touch-down and toe-off are found from the kinematics
/// ([`crate::gait::events::EventMethod`], which carries the speed threshold).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventDetection {
    /// Touch-down by foot speed, toe-off by Zeni.
    #[default]
    Hybrid,
    /// Foot against pelvis (Zeni 2008).
    Zeni,
    /// Foot speed below `grf_estimate.foot_speed_threshold_m_s`.
    Velocity,
}

impl EventDetection {
    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            EventDetection::Hybrid => "hybrid",
            EventDetection::Zeni => "zeni",
            EventDetection::Velocity => "velocity",
        }
    }
}

/// `grf_estimate.cop`: where each foot's estimated ground reaction acts, and its direction.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CopModel {
    /// Where the estimated wrench's horizontal moment vanishes: the whole-body moment balance
    /// taken down the leg; the force as the split gives it.
    Dynamics,
    /// Between a heel and a toe point by their lifts ([`crate::gait::foot_cop`]); the force as
    /// the split gives it, the moment about the point its vertical part only.
    FootContact,
    /// `foot_contact`'s CoP, the force's line through the virtual pivot above the centre of mass
    /// (the vertical force kept; in double support the lateral force stays the split's):
    /// [`crate::gait::foot_cop::through_pivot`].
    #[default]
    FootContactPivot,
}

/// `grf_estimate.foot_points`: the heel and toe points the foot-contact CoP lies between
/// ([`crate::stages::grf_cop`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FootPoints {
    /// On the ankle-to-toe axis: 0.2 of its length behind the ankle centre, and the toe point.
    #[default]
    Fixed,
    /// The foot's own heel and forefoot rockers: where it rotates about the floor early and late in
    /// its contacts ([`crate::gait::foot_cop::rocker_points`]), whatever the lab's toe marker.
    Rockers,
}

/// `grf_estimate.roll_over`: the foot-contact CoP's place between the heel and toe points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollOver {
    /// By the two points' lifts ([`crate::gait::foot_cop::roll_over_fraction`]).
    #[default]
    Lifts,
    /// The lifts at heel and forefoot rocker, moving on linearly from foot flat to heel off
    /// ([`crate::gait::foot_cop::three_rocker_fractions`]).
    ThreeRockers,
}

/// `grf_estimate.single_support_lateral`: the stance foot's mediolateral force in single support
/// with `cop = "foot_contact_pivot"`. The two estimates err differently: `pivot` through the CoP's
/// lateral place on the heel-to-toe line (which misses the CoP's medial shift to the forefoot
/// before the other foot's touch-down), `dynamics` through the centre of mass's second derivative
/// (marker noise, soft tissue); their mean weights them equally.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SingleSupportLateral {
    /// The force's line through the virtual pivot above the centre of mass.
    Pivot,
    /// The whole body's m·a_ML less the swing leg's, as the top-down dynamics give it.
    Dynamics,
    /// The mean of `pivot` and `dynamics`.
    #[default]
    Mean,
}

/// `grf_estimate.contact_at_ends`: a foot's contact before its first and after its last event.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndContact {
    /// Unknown: those frames get no estimate.
    #[default]
    Unknown,
    /// From the foot's speed (below `foot_speed_threshold_m_s`: in contact), relative to the
    /// belt when walking in place; unknown where the foot is not tracked.
    FootSpeed,
    /// The state the nearest event implies (before a first touch-down: swing, before a first
    /// toe-off: contact; after the last event: its state), kept outward while the foot's speed
    /// agrees or has not yet agreed with it; once the speed has agreed, each crossing of
    /// `foot_speed_threshold_m_s` by the slower of the ankle centre and the toe flips it (an
    /// event outside the detected ones: the toe stays still until toe-off). Unlike
    /// `foot_speed`, the speed's lag behind an event does not flip the state for a few frames
    /// next to it. Unknown from the first untracked frame outward.
    NearestEvent,
    /// The state the nearest event implies, then the other phase and so on, each lasting the
    /// foot's median stance or swing over its complete phases (the other foot's when it has
    /// none): the unseen events at a record's end fall where the foot's own rhythm puts them,
    /// with no speed threshold ([`crate::gait::end_contact`]). Unknown from the first untracked
    /// frame outward.
    StrideTiming,
}

/// `gait_cycles.events`: which gait events the cycles are cut at.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CycleEvents {
    /// The file's own events when they make at least one stride, else ours (stage
    /// `gait_events`).
    File,
    /// As `file`, with each stance on a force plate timed by the plate instead: its touch-down
    /// and toe-off where the vertical force crosses `grf_estimate.plate_threshold_n`
    /// ([`crate::gait::plate_events`]; never from a contact the plate assignment flags doubtful).
    #[default]
    PlatesThenFile,
    /// Ours from the kinematics, whatever the file has.
    Kinematic,
    /// Ours, with each stance on a force plate timed by the plate.
    PlatesThenKinematic,
}

impl CycleEvents {
    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            CycleEvents::File => "file",
            CycleEvents::PlatesThenFile => "plates_then_file",
            CycleEvents::Kinematic => "kinematic",
            CycleEvents::PlatesThenKinematic => "plates_then_kinematic",
        }
    }

    /// Whether stances on plates take the plates' events.
    pub fn uses_plates(self) -> bool {
        matches!(self, CycleEvents::PlatesThenFile | CycleEvents::PlatesThenKinematic)
    }

    /// Whether the file's events are used (when they make a stride).
    pub fn uses_file(self) -> bool {
        matches!(self, CycleEvents::File | CycleEvents::PlatesThenFile)
    }
}

/// `kinematics.cutoff_method`: how the cut-off of the markers' zero-lag low-pass is chosen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CutoffMethod {
    /// `kinematics.cutoff_hz` for every marker of every trial.
    Fixed,
    /// Winter's residual analysis per marker ([`crate::signal::residual`]), the default: each
    /// marker's cut-off where its residual meets its noise line; `cutoff_hz` only for a marker
    /// the analysis cannot score (too short). On the 14 Plug-in Gait walks of shared/data (median
    /// cut-offs 8.5–9.6 Hz) it lifts the lowest sagittal moment r against Vicon's from 0.887
    /// (fixed 6 Hz) to 0.963 (`tests/suite/conventions_pig_filter.rs`). The kinematic GRF
    /// estimate and the gait events keep their own fixed low-pass
    /// (`grf_estimate.marker_cutoff_hz`): residual analysis had lowered the estimate's accuracy.
    #[default]
    Residual,
    /// Residual analysis per marker, then one cut-off for the whole trial (the median of the
    /// markers'), so the markers of a segment keep the same bandwidth.
    ResidualTrial,
}

impl CutoffMethod {
    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            CutoffMethod::Fixed => "fixed",
            CutoffMethod::Residual => "residual",
            CutoffMethod::ResidualTrial => "residual_trial",
        }
    }
}

/// `activation.curve_set`: the normalised Hill curves of the activation stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurveSet {
    /// Delp 1990 / Zajac 1989 spline points (PARAMETERS.md 4a).
    #[default]
    Delp1990,
    /// Each model's own active force–length and force–velocity curves: OpenSim's Millard 2012
    /// curves as Rajagopal 2016 sets them for its heads; Delp 1990's for arm26 and the
    /// constant-arm muscle table.
    Millard2012,
}

impl CurveSet {
    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            CurveSet::Delp1990 => "delp1990",
            CurveSet::Millard2012 => "millard2012",
        }
    }
}

impl fmt::Display for CurveSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A stage name, as `stages` and `--stages` spell it (each is one [`crate::pipeline::Stage`]
/// of [`crate::stages::registry`], whose `name()` is [`StageName::as_str`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageName {
    Kinematics,
    Kinetics,
    GaitEvents,
    GrfEstimate,
    Muscles,
    Activation,
    Fatigue,
    FatigueEmg,
    Emg,
    GaitCycles,
}

impl StageName {
    /// Every stage name.
    pub const ALL: [StageName; 10] = [
        StageName::Kinematics,
        StageName::Kinetics,
        StageName::GaitEvents,
        StageName::GrfEstimate,
        StageName::Muscles,
        StageName::Activation,
        StageName::Fatigue,
        StageName::FatigueEmg,
        StageName::Emg,
        StageName::GaitCycles,
    ];

    /// The stages run when the configuration names none, in the order `config --default` lists
    /// them (the runner orders them by what each needs).
    pub const DEFAULT: [StageName; 9] = [
        StageName::Kinematics,
        StageName::Kinetics,
        StageName::GaitEvents,
        StageName::GrfEstimate,
        StageName::Muscles,
        StageName::Activation,
        StageName::Fatigue,
        StageName::Emg,
        StageName::GaitCycles,
    ];

    /// The configuration's spelling (the stage's `name()`).
    pub fn as_str(self) -> &'static str {
        match self {
            StageName::Kinematics => "kinematics",
            StageName::Kinetics => "kinetics",
            StageName::GaitEvents => "gait_events",
            StageName::GrfEstimate => "grf_estimate",
            StageName::Muscles => "muscles",
            StageName::Activation => "activation",
            StageName::Fatigue => "fatigue",
            StageName::FatigueEmg => "fatigue_emg",
            StageName::Emg => "emg",
            StageName::GaitCycles => "gait_cycles",
        }
    }
}

impl fmt::Display for StageName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A name that is no stage (`--stages`), with the list of stages.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown stage `{0}`; stages: {known}", known = StageName::ALL.map(StageName::as_str).join(", "))]
pub struct UnknownStage(pub String);

impl FromStr for StageName {
    type Err = UnknownStage;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StageName::ALL.into_iter().find(|n| n.as_str() == s).ok_or_else(|| UnknownStage(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The serde spelling of each choice is its `as_str` (what the error messages and the
    /// provenance show).
    #[test]
    fn serde_names_are_the_config_spellings() {
        fn name<T: Serialize>(v: T) -> String {
            serde_json::to_value(v).unwrap().as_str().unwrap().to_string()
        }
        for n in StageName::ALL {
            assert_eq!(name(n), n.as_str());
            assert_eq!(n.as_str().parse::<StageName>(), Ok(n));
        }
        for t in [SegmentTableChoice::Ae1992, SegmentTableChoice::Deleva1996] {
            assert_eq!(name(t), t.as_str());
        }
        for e in [EventDetection::Hybrid, EventDetection::Zeni, EventDetection::Velocity] {
            assert_eq!(name(e), e.as_str());
        }
        for c in [CutoffMethod::Fixed, CutoffMethod::Residual, CutoffMethod::ResidualTrial] {
            assert_eq!(name(c), c.as_str());
        }
        for c in
            [CycleEvents::File, CycleEvents::PlatesThenFile, CycleEvents::Kinematic, CycleEvents::PlatesThenKinematic]
        {
            assert_eq!(name(c), c.as_str());
        }
        assert_eq!(name(CurveSet::Delp1990), "delp1990");
        let e = "muscle".parse::<StageName>().unwrap_err().to_string();
        assert!(e.starts_with("unknown stage `muscle`; stages: kinematics, kinetics"), "{e}");
    }
}
