//! Three-dimensional Newton–Euler inverse dynamics of the 15-segment body (METHODS.md §2).
//!
//! # Conventions (followed everywhere in this module)
//!
//! * **Frame.** Every vector is in the lab frame as recorded (SI: m, s, kg, N, N·m, rad), except
//!   where a name says "segment frame". The vertical is a [`crate::session::Axis`]; gravity is
//!   `g = 9.80665 m/s²` along −vertical ([`gravity`]).
//! * **Segment frames.** A segment's rotation matrix `R` has the segment's axes (in the lab) as its
//!   columns, so `v_lab = R · v_segment` (a `lab_from_segment` matrix). The long axis is `y`
//!   (METHODS.md 2.3); for anatomical reading, [`AnatomicalMoment`] assumes the ISB layout
//!   (`x` anterior, `y` proximal/superior, `z` to the right).
//! * **Who acts on whom.** A [`JointLoad`] is the force and moment that the **proximal** segment
//!   exerts on the **distal** one at that joint (the distal segment exerts the opposite on the
//!   proximal one). This is the "F_prox" of the distal segment and the "F_dist" of the proximal
//!   segment in METHODS.md 2.1: `m a_G = F_prox − F_dist + m g`. The moment is the net internal
//!   (muscle + ligament + contact) moment acting on the distal segment, the same sign as
//!   OpenSim's inverse-dynamics generalised forces once resolved along the same axes.
//! * **Moment reference point.** A joint moment is about the joint centre at that frame. A general
//!   [`Wrench`] carries its own reference point; [`Wrench::about`] moves it.
//! * **Sign of moments.** Right-handed: a positive component turns the body it acts on
//!   anticlockwise about that axis.
//! * **Unknown, never zero.** A load that depends on any invalid sample (a gap in a pose, a foot
//!   on no force plate) is unknown: `valid = false` and NaN values, or `None`.
//!
//! # Solving orders
//!
//! * [`chain::bottom_up`]: force-plate wrenches at the feet, up the legs to the hips; hands and head
//!   down to the torso and from the torso to the lumbar joint; the pelvis is then over-determined
//!   and its equilibrium residual is returned as a check.
//! * [`chain::top_down`]: free ends (hands, head) down to the pelvis; returns the combined load that
//!   the pelvis must exert on the two thighs (METHODS.md §3 splits it between the legs), and
//!   [`chain::leg_down`] goes down one leg from a given hip load to the foot and returns the
//!   foot's remaining wrench, the estimated ground reaction.
//!
//! Kinematics (angular velocity and acceleration from rotation matrices, CoM acceleration) are in
//! [`kinematics`]; the one-segment equations in [`newton_euler`].

pub mod body_model;
pub mod chain;
pub mod kinematics;
pub mod newton_euler;
pub mod plate_feet;
pub mod plate_filter;
pub mod power;

use std::fmt;
use std::ops::{Index, IndexMut};

use nalgebra::Matrix3;

use crate::session::{Axis, Vec3, nan3};

// The short paths the tests on real recordings use (the product names the submodules).
#[cfg(test)]
pub(crate) use chain::{BodyMotion, ExternalLoad, ExternalLoads, bottom_up, leg_down, leg_down_series, top_down};
#[cfg(test)]
pub(crate) use kinematics::{PointTrack, SegmentKinematics, SegmentPoses};
#[cfg(test)]
pub(crate) use newton_euler::{SegmentInertia, euler_moment, solve_segment};

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The gravity acceleration vector: `STANDARD_GRAVITY` along −`vertical`.
pub fn gravity(vertical: Axis) -> Vec3 {
    -STANDARD_GRAVITY * vertical.unit()
}

pub use crate::body::segments::{SegmentId, Side};

/// 0 for left, 1 for right: the offset of a paired segment or joint in its table.
fn side_index(s: Side) -> usize {
    match s {
        Side::Left => 0,
        Side::Right => 1,
    }
}

// The 15 rigid segments of METHODS.md §2 (`crate::body::segments::SegmentId`); the lower
// trunk (pelvis) is the root of the tree.
impl SegmentId {
    /// Position in [`SegmentId::ALL`].
    pub fn index(self) -> usize {
        match self {
            SegmentId::Foot(s) => side_index(s),
            SegmentId::Shank(s) => 2 + side_index(s),
            SegmentId::Thigh(s) => 4 + side_index(s),
            SegmentId::LowerTrunk => 6,
            SegmentId::UpperTrunk => 7,
            SegmentId::UpperArm(s) => 8 + side_index(s),
            SegmentId::Forearm(s) => 10 + side_index(s),
            SegmentId::Hand(s) => 12 + side_index(s),
            SegmentId::Head => 14,
        }
    }

    /// The joint that attaches this segment to its proximal neighbour (`None` for the pelvis).
    pub fn proximal_joint(self) -> Option<JointId> {
        Some(match self {
            SegmentId::Foot(s) => JointId::Ankle(s),
            SegmentId::Shank(s) => JointId::Knee(s),
            SegmentId::Thigh(s) => JointId::Hip(s),
            SegmentId::LowerTrunk => return None,
            SegmentId::UpperTrunk => JointId::Lumbar,
            SegmentId::UpperArm(s) => JointId::Shoulder(s),
            SegmentId::Forearm(s) => JointId::Elbow(s),
            SegmentId::Hand(s) => JointId::Wrist(s),
            SegmentId::Head => JointId::Neck,
        })
    }

    /// The joints that attach distal neighbours to this segment.
    pub fn distal_joints(self) -> &'static [JointId] {
        use JointId as J;
        match self {
            SegmentId::Foot(_) | SegmentId::Hand(_) | SegmentId::Head => &[],
            SegmentId::Shank(Side::Left) => &[J::Ankle(Side::Left)],
            SegmentId::Shank(Side::Right) => &[J::Ankle(Side::Right)],
            SegmentId::Thigh(Side::Left) => &[J::Knee(Side::Left)],
            SegmentId::Thigh(Side::Right) => &[J::Knee(Side::Right)],
            SegmentId::LowerTrunk => &[J::Hip(Side::Left), J::Hip(Side::Right), J::Lumbar],
            SegmentId::UpperTrunk => &[J::Neck, J::Shoulder(Side::Left), J::Shoulder(Side::Right)],
            SegmentId::UpperArm(Side::Left) => &[J::Elbow(Side::Left)],
            SegmentId::UpperArm(Side::Right) => &[J::Elbow(Side::Right)],
            SegmentId::Forearm(Side::Left) => &[J::Wrist(Side::Left)],
            SegmentId::Forearm(Side::Right) => &[J::Wrist(Side::Right)],
        }
    }
}

impl fmt::Display for SegmentId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SegmentId::Foot(s) => write!(f, "{} foot", s.name()),
            SegmentId::Shank(s) => write!(f, "{} shank", s.name()),
            SegmentId::Thigh(s) => write!(f, "{} thigh", s.name()),
            SegmentId::LowerTrunk => f.write_str("pelvis"),
            SegmentId::UpperTrunk => f.write_str("torso"),
            SegmentId::UpperArm(s) => write!(f, "{} upper arm", s.name()),
            SegmentId::Forearm(s) => write!(f, "{} forearm", s.name()),
            SegmentId::Hand(s) => write!(f, "{} hand", s.name()),
            SegmentId::Head => f.write_str("head"),
        }
    }
}

/// The 14 joints between the 15 segments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum JointId {
    /// Shank → foot.
    Ankle(Side),
    /// Thigh → shank.
    Knee(Side),
    /// Pelvis → thigh.
    Hip(Side),
    /// Pelvis → torso.
    Lumbar,
    /// Torso → head.
    Neck,
    /// Torso → upper arm.
    Shoulder(Side),
    /// Upper arm → forearm.
    Elbow(Side),
    /// Forearm → hand.
    Wrist(Side),
}

impl JointId {
    /// All 14 joints, in the order of [`JointId::index`].
    pub const ALL: [JointId; 14] = [
        JointId::Ankle(Side::Left),
        JointId::Ankle(Side::Right),
        JointId::Knee(Side::Left),
        JointId::Knee(Side::Right),
        JointId::Hip(Side::Left),
        JointId::Hip(Side::Right),
        JointId::Lumbar,
        JointId::Neck,
        JointId::Shoulder(Side::Left),
        JointId::Shoulder(Side::Right),
        JointId::Elbow(Side::Left),
        JointId::Elbow(Side::Right),
        JointId::Wrist(Side::Left),
        JointId::Wrist(Side::Right),
    ];

    /// The short name used in derived channels (`ankle_l`, `lumbar`, `wrist_r`).
    pub fn short_name(self) -> String {
        let side = |s: Side| if s == Side::Left { "l" } else { "r" };
        match self {
            JointId::Ankle(s) => format!("ankle_{}", side(s)),
            JointId::Knee(s) => format!("knee_{}", side(s)),
            JointId::Hip(s) => format!("hip_{}", side(s)),
            JointId::Lumbar => "lumbar".into(),
            JointId::Neck => "neck".into(),
            JointId::Shoulder(s) => format!("shoulder_{}", side(s)),
            JointId::Elbow(s) => format!("elbow_{}", side(s)),
            JointId::Wrist(s) => format!("wrist_{}", side(s)),
        }
    }

    /// Position in [`JointId::ALL`].
    pub fn index(self) -> usize {
        match self {
            JointId::Ankle(s) => side_index(s),
            JointId::Knee(s) => 2 + side_index(s),
            JointId::Hip(s) => 4 + side_index(s),
            JointId::Lumbar => 6,
            JointId::Neck => 7,
            JointId::Shoulder(s) => 8 + side_index(s),
            JointId::Elbow(s) => 10 + side_index(s),
            JointId::Wrist(s) => 12 + side_index(s),
        }
    }

    /// The segment on the pelvis side of the joint.
    pub fn proximal(self) -> SegmentId {
        match self {
            JointId::Ankle(s) => SegmentId::Shank(s),
            JointId::Knee(s) => SegmentId::Thigh(s),
            JointId::Hip(_) | JointId::Lumbar => SegmentId::LowerTrunk,
            JointId::Neck | JointId::Shoulder(_) => SegmentId::UpperTrunk,
            JointId::Elbow(s) => SegmentId::UpperArm(s),
            JointId::Wrist(s) => SegmentId::Forearm(s),
        }
    }

    /// The segment on the far side of the joint from the pelvis.
    pub fn distal(self) -> SegmentId {
        match self {
            JointId::Ankle(s) => SegmentId::Foot(s),
            JointId::Knee(s) => SegmentId::Shank(s),
            JointId::Hip(s) => SegmentId::Thigh(s),
            JointId::Lumbar => SegmentId::UpperTrunk,
            JointId::Neck => SegmentId::Head,
            JointId::Shoulder(s) => SegmentId::UpperArm(s),
            JointId::Elbow(s) => SegmentId::Forearm(s),
            JointId::Wrist(s) => SegmentId::Hand(s),
        }
    }
}

impl fmt::Display for JointId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            JointId::Ankle(s) => write!(f, "{} ankle", s.name()),
            JointId::Knee(s) => write!(f, "{} knee", s.name()),
            JointId::Hip(s) => write!(f, "{} hip", s.name()),
            JointId::Lumbar => f.write_str("lumbar"),
            JointId::Neck => f.write_str("neck"),
            JointId::Shoulder(s) => write!(f, "{} shoulder", s.name()),
            JointId::Elbow(s) => write!(f, "{} elbow", s.name()),
            JointId::Wrist(s) => write!(f, "{} wrist", s.name()),
        }
    }
}

/// One value per segment, indexed by [`SegmentId`].
#[derive(Debug, Clone, PartialEq)]
pub struct PerSegment<T>(pub [T; 15]);

impl<T> PerSegment<T> {
    /// Builds the table by calling `f` for each segment.
    pub fn from_fn(mut f: impl FnMut(SegmentId) -> T) -> Self {
        PerSegment(std::array::from_fn(|i| f(SegmentId::ALL[i])))
    }

    /// `(segment, value)` pairs in [`SegmentId::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (SegmentId, &T)> {
        SegmentId::ALL.into_iter().zip(self.0.iter())
    }
}

impl<T> Index<SegmentId> for PerSegment<T> {
    type Output = T;
    fn index(&self, s: SegmentId) -> &T {
        &self.0[s.index()]
    }
}

impl<T> IndexMut<SegmentId> for PerSegment<T> {
    fn index_mut(&mut self, s: SegmentId) -> &mut T {
        &mut self.0[s.index()]
    }
}

/// One value per joint, indexed by [`JointId`].
#[derive(Debug, Clone, PartialEq)]
pub struct PerJoint<T>(pub [T; 14]);

impl<T> PerJoint<T> {
    /// Builds the table by calling `f` for each joint.
    pub fn from_fn(mut f: impl FnMut(JointId) -> T) -> Self {
        PerJoint(std::array::from_fn(|i| f(JointId::ALL[i])))
    }

    /// `(joint, value)` pairs in [`JointId::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (JointId, &T)> {
        JointId::ALL.into_iter().zip(self.0.iter())
    }
}

impl<T> Index<JointId> for PerJoint<T> {
    type Output = T;
    fn index(&self, j: JointId) -> &T {
        &self.0[j.index()]
    }
}

impl<T> IndexMut<JointId> for PerJoint<T> {
    fn index_mut(&mut self, j: JointId) -> &mut T {
        &mut self.0[j.index()]
    }
}

/// A force and a moment about a stated point (lab frame): the general load one body puts on
/// another. A force plate's reading is `Wrench { point: cop, force, moment: free_moment }`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// N.
    pub force: Vec3,
    /// N·m, about `point`.
    pub moment: Vec3,
    /// The moment's reference point (m).
    pub point: Vec3,
}

impl Wrench {
    pub fn new(force: Vec3, moment: Vec3, point: Vec3) -> Self {
        Self { force, moment, point }
    }

    /// No load (expressed about `point`).
    pub fn zero_at(point: Vec3) -> Self {
        Self { force: Vec3::zeros(), moment: Vec3::zeros(), point }
    }

    /// A force-plate reading: the force applied at the centre of pressure plus the free moment.
    pub fn from_plate(cop: Vec3, force: Vec3, free_moment: Vec3) -> Self {
        Self { force, moment: free_moment, point: cop }
    }

    /// The same load with its moment taken about `point`: `M_p = M + (point_old − p) × F`.
    pub fn about(&self, point: Vec3) -> Wrench {
        Wrench { force: self.force, moment: self.moment + (self.point - point).cross(&self.force), point }
    }

    /// Both loads together, about `self.point`.
    pub fn plus(&self, other: &Wrench) -> Wrench {
        let o = other.about(self.point);
        Wrench { force: self.force + o.force, moment: self.moment + o.moment, point: self.point }
    }

    /// The reaction (what the loaded body exerts back), about the same point.
    pub fn reaction(&self) -> Wrench {
        Wrench { force: -self.force, moment: -self.moment, point: self.point }
    }

    /// Force and moment multiplied by `k` (same point): a share of a load, METHODS.md 2.20–2.21.
    pub fn scaled(&self, k: f64) -> Wrench {
        Wrench { force: self.force * k, moment: self.moment * k, point: self.point }
    }

    /// All components finite.
    pub fn is_finite(&self) -> bool {
        finite3(&self.force) && finite3(&self.moment) && finite3(&self.point)
    }

    /// The same load moved to its centre of pressure on the horizontal floor plane at height
    /// `floor_height` along `vertical`: the point of that plane about which the moment is purely
    /// vertical (the free moment). `None` when the vertical force is below `min_vertical_force`
    /// (N), where the centre of pressure is not defined.
    pub fn at_centre_of_pressure(&self, vertical: Axis, floor_height: f64, min_vertical_force: f64) -> Option<Wrench> {
        let up = vertical.unit();
        let fz = self.force.dot(&up);
        if !fz.is_finite() || fz.abs() < min_vertical_force || fz == 0.0 {
            return None;
        }
        // q: the reference point dropped onto the floor. The CoP is q + d with d horizontal and
        // the horizontal part of M(q) − d × F zero; that part of d × F is F_z (d × up), so
        // d = (up × M_h(q)) / F_z.
        let q = self.point - up * (self.point.dot(&up) - floor_height);
        let m_q = self.about(q).moment;
        let m_h = m_q - up * m_q.dot(&up);
        let d = up.cross(&m_h) / fz;
        Some(self.about(q + d))
    }
}

/// The load at one joint at one frame: what the proximal segment exerts on the distal one, the
/// moment about the joint centre (lab frame). Unknown loads hold NaN and `valid = false`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLoad {
    /// N.
    pub force: Vec3,
    /// N·m about the joint centre.
    pub moment: Vec3,
    pub valid: bool,
}

impl JointLoad {
    /// An unknown load (NaN).
    pub fn unknown() -> Self {
        Self { force: nan3(), moment: nan3(), valid: false }
    }

    /// The load of `wrench` (proximal on distal) taken about `centre`.
    pub fn from_wrench(wrench: &Wrench, centre: Vec3) -> Self {
        let w = wrench.about(centre);
        if w.is_finite() { Self { force: w.force, moment: w.moment, valid: true } } else { Self::unknown() }
    }

    /// As a wrench about the joint centre `centre`, `None` when unknown.
    pub fn to_wrench(self, centre: Vec3) -> Option<Wrench> {
        self.valid.then(|| Wrench::new(self.force, self.moment, centre))
    }
}

/// A joint moment resolved along a segment's axes (normally the distal segment's), read with the
/// ISB layout of the segment frame: `x` anterior, `y` along the long axis towards proximal, `z` to
/// the right. No mirroring is done for the left side: a caller that wants the same anatomical sign
/// on both sides flips `abduction_adduction` and `axial_rotation` for one of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnatomicalMoment {
    /// About the segment's `z` axis (sagittal-plane moment), N·m.
    pub flexion_extension: f64,
    /// About the segment's `x` axis (frontal-plane moment), N·m.
    pub abduction_adduction: f64,
    /// About the segment's long `y` axis, N·m.
    pub axial_rotation: f64,
}

impl AnatomicalMoment {
    /// Resolves the lab-frame `moment` into the segment whose lab-from-segment rotation is
    /// `rotation`: components `Rᵀ · M`.
    pub fn resolve(moment: &Vec3, rotation: &Matrix3<f64>) -> Self {
        let m = rotation.transpose() * moment;
        Self { flexion_extension: m.z, abduction_adduction: m.x, axial_rotation: m.y }
    }
}

/// Errors from the inverse-dynamics inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    #[error("sampling rate {rate} Hz is not a positive finite number")]
    BadRate { rate: f64 },
    #[error("{what}: {got} samples, expected {expected}")]
    LengthMismatch { what: String, expected: usize, got: usize },
    #[error(
        "{segment}: frame {frame}: rotation matrix is not a proper rotation (|RᵀR − I| = {deviation:e}, det = {det})"
    )]
    NotARotation { segment: String, frame: usize, deviation: f64, det: f64 },
    #[error("{segment}: mass {mass} kg or inertia {inertia:?} kg·m² is not positive and finite")]
    BadInertia { segment: SegmentId, mass: f64, inertia: [f64; 3] },
    #[error("frame {frame} is outside the trial ({frames} frames)")]
    FrameOutOfRange { frame: usize, frames: usize },
}

/// Tolerance on `|RᵀR − I|` (max element) for a rotation matrix input.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

pub(crate) fn finite3(v: &Vec3) -> bool {
    v.iter().all(|x| x.is_finite())
}
