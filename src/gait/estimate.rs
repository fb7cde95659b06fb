//! Ground reactions estimated from kinematics alone (stage `grf_estimate`, METHODS.md 2.20–2.21):
//! the product, a domain type so that the pipeline's products, the MCAP channels and `validate`
//! name it without depending on the stage.

use crate::dynamics::Wrench;
use crate::gait::events::Directions;
use crate::gait::split::{Phase, SplitMethod};
use crate::session::{ForcePlate, TimeBase, Vec3, nan3};

/// Ground reactions estimated from the kinematics, per foot and frame.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatedGrf {
    pub time: TimeBase,
    pub split: SplitMethod,
    /// The trial's walking frame (its travel).
    pub directions: Directions,
    /// On a curved walk, the progression direction per frame
    /// ([`crate::gait::events::stride_directions`]) that the anteroposterior and mediolateral axes
    /// follow; empty for a straight walk (the trial's direction everywhere). See [`Self::directions_at`].
    pub forward: Vec<Vec3>,
    /// Ground on foot, [left, right]: about the centre of pressure on the floor where the vertical
    /// force allows one, else about the ankle centre. `None`: unknown.
    pub feet: [Vec<Option<Wrench>>; 2],
    /// Whether `feet[k][f]` is at a centre of pressure.
    pub at_cop: [Vec<bool>; 2],
    pub phase: Vec<Phase>,
    /// Whole-body centre of mass (m).
    pub com: Vec<Vec3>,
    /// The same estimates as force plates named `left` and `right`, one sample per frame, for
    /// `/grf/estimated/<side>` (the plates' message, so viewers overlay them).
    pub plates: [ForcePlate; 2],
}

impl EstimatedGrf {
    /// The walking frame at frame `f`: the trial's, turned to the stride's progression on a
    /// curved walk.
    pub fn directions_at(&self, f: usize) -> Directions {
        self.directions.at(&self.forward, f)
    }
}

/// `feet` as a force plate (for [`EstimatedGrf::plates`]): moment about the lab origin, CoP and
/// free moment where `at_cop`.
pub fn as_plate(name: &str, time: TimeBase, feet: &[Option<Wrench>], at_cop: &[bool]) -> ForcePlate {
    let n = time.len;
    let mut p = ForcePlate {
        name: name.into(),
        plate_type: 0,
        corners: None,
        time,
        force: vec![nan3(); n],
        moment: vec![nan3(); n],
        cop: vec![nan3(); n],
        free_moment: vec![nan3(); n],
        valid: vec![false; n],
        cop_valid: vec![false; n],
    };
    for f in 0..n {
        let Some(w) = feet.get(f).copied().flatten() else {
            continue;
        };
        p.force[f] = w.force;
        p.moment[f] = w.about(Vec3::zeros()).moment;
        p.valid[f] = true;
        if at_cop.get(f).copied().unwrap_or(false) {
            p.cop[f] = w.point;
            p.free_moment[f] = w.moment;
            p.cop_valid[f] = true;
        }
    }
    p
}
