//! The coordination-control (maximum output force hexagon) model, METHODS.md §4 (thesis 3.5, 3.6,
//! 4.1, 4.2; PARAMETERS.md §6b–c).
//!
//! # Model
//! Joint torques τ = (τ_P, τ_Q) (N·m, sign convention of [`crate::muscle::limb_plane`]) and the
//! end-point force f (N, in the limb plane) are related by `τ = Jᵀ f`, J the Jacobian of E with
//! respect to the two joint angles, so `f = J⁻ᵀ τ` (4.1, 4.2).
//!
//! Pair k acts along one unit direction `ρ̂_k` in torque space (its moment-arm direction) with a
//! signed pair torque `t_k ∈ [−E_k, +F_k]`: `F_k` is the f muscle's maximum torque along `ρ̂_k`,
//! `E_k` its antagonist's. Its end-point generator is `g_k = J⁻ᵀ ρ̂_k`, so the set of reachable end
//! forces is the zonotope `{Σ t_k g_k}` — a centrally symmetric hexagon with opposite sides parallel
//! to `g_1`, `g_2`, `g_3`. With ρ̂ = (1,0), (0,1) and (1,1)/√2 (equal biarticular moment arms) these
//! are parallel to the distal link, the P–E line and the proximal link (thesis; tested below).
//! `g_k F_k` equals METHODS.md's `J⁻ᵀ ρ_k F_max,k` with ρ_k the muscle's moment-arm vector
//! projected on the pair direction.
//!
//! # Activation levels
//! On the boundary each pair's f muscle is at `a_f = (t_k + E_k)/(F_k + E_k)` and its antagonist at
//! `1 − a_f`: at a vertex one muscle of each pair is at 100 % and the other at 0 %; along a side
//! only the pair parallel to that side changes over, linearly. For a required force f the ray
//! along f meets the boundary at B; all six levels are the boundary levels scaled by `|f|/|B|`.
//!
//! **Beyond capacity** (`|f| > |B|`): the levels are scaled all the same and so exceed 1; they are
//! kept (not clamped) and [`Sharing::beyond_capacity`] flags the sample, so the stage can count it.
//!
//! **Singular limb:** when `|sin θ_Q| = |det J| / (l₁ l₂)` is below a threshold (straight limb) J is
//! not inverted and the sample is invalid.

use nalgebra::Matrix2;

use crate::muscle::limb_plane::{LimbPlane, Vec2};
use crate::muscle::params::{MuscleTable, limb_muscles};
use crate::muscle::series::LimbModel;

/// Default singularity threshold on `|sin θ_Q|` (about 2.9°).
#[cfg(test)]
pub const DEFAULT_SINGULAR_SIN: f64 = 0.05;

/// The Jacobian of the end point with respect to (θ_P, θ_Q) in the limb plane (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jacobian {
    /// Columns: ∂E/∂θ_P = ⊥(E − P), ∂E/∂θ_Q = ⊥(E − Q), with ⊥(x, y) = (−y, x).
    pub matrix: Matrix2<f64>,
    /// `|det J| / (l₁ l₂)` = |sin| of the middle joint's angle between the links.
    pub sin_middle: f64,
}

impl Jacobian {
    /// From the two link vectors (Q − P and E − Q, m, in the plane).
    pub fn from_links(proximal: Vec2, distal: Vec2) -> Self {
        let end = proximal + distal;
        let perp = |v: Vec2| Vec2::new(-v.y, v.x);
        let matrix = Matrix2::from_columns(&[perp(end), perp(distal)]);
        let scale = proximal.norm() * distal.norm();
        let sin_middle = if scale > 0.0 { (matrix.determinant() / scale).abs() } else { 0.0 };
        Self { matrix, sin_middle }
    }

    pub fn from_plane(plane: &LimbPlane) -> Self {
        Self::from_links(plane.proximal_link, plane.distal_link)
    }

    /// `J⁻ᵀ`, or `None` when `sin_middle < singular_sin` or the result is not finite.
    pub fn inverse_transpose(&self, singular_sin: f64) -> Option<Matrix2<f64>> {
        if !(self.sin_middle.is_finite() && self.sin_middle >= singular_sin) {
            return None;
        }
        let inv = self.matrix.transpose().try_inverse()?;
        inv.iter().all(|v| v.is_finite()).then_some(inv)
    }

    /// Joint torques `Jᵀ f` (N·m) of an end force f (N).
    #[cfg(test)]
    pub fn torques(&self, force: Vec2) -> Vec2 {
        self.matrix.transpose() * force
    }
}

/// One pair's direction and strengths in torque space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairStrength {
    /// Unit moment-arm direction ρ̂ in (τ_P, τ_Q) space, pointing the way the f muscle acts.
    pub direction: Vec2,
    /// Maximum pair torque of the f muscle along `direction` (N·m, ≥ 0).
    pub f_torque: f64,
    /// Maximum pair torque of the e muscle against `direction` (N·m, ≥ 0).
    pub e_torque: f64,
}

/// A hexagon at one posture.
#[derive(Debug, Clone, PartialEq)]
pub struct Hexagon {
    pub pairs: [PairStrength; 3],
    /// End-point generators `g_k = J⁻ᵀ ρ̂_k` (N per N·m of pair torque).
    pub generators: [Vec2; 3],
}

/// A boundary point with the pair torques that produce it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryPoint {
    /// End force (N).
    pub point: Vec2,
    /// Pair torques t_k (N·m), each in [−E_k, F_k].
    pub pair_torques: [f64; 3],
}

/// The coordination-control answer for one required end force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sharing {
    /// f1, e1, f2, e2, f3, e3 activation levels (1 = maximum force), scaled by `|f|/|B|`.
    pub levels: [f64; 6],
    /// Where the ray along f meets the boundary (N).
    pub boundary: Vec2,
    /// `|f| / |B|`.
    pub ratio: f64,
    /// `|f| > |B|`: the required force is outside the hexagon; levels above 1 were kept.
    pub beyond_capacity: bool,
}

impl Hexagon {
    /// The hexagon of `pairs` at the posture with `J⁻ᵀ = jit`. `None` if a strength is negative or
    /// not finite, or two generators are parallel (no hexagon).
    pub fn new(jit: &Matrix2<f64>, pairs: [PairStrength; 3]) -> Option<Self> {
        for p in &pairs {
            if !(p.f_torque.is_finite() && p.e_torque.is_finite() && p.f_torque >= 0.0 && p.e_torque >= 0.0) {
                return None;
            }
        }
        let generators = pairs.map(|p| jit * p.direction);
        for i in 0..3 {
            for j in (i + 1)..3 {
                let (a, b) = (generators[i], generators[j]);
                if cross(a, b).abs() <= 1e-12 * a.norm() * b.norm() {
                    return None;
                }
            }
        }
        Some(Self { pairs, generators })
    }

    /// Pair torques at the support point in the outward direction `normal`: each pair at its
    /// extreme on the side of `normal`.
    fn extreme(&self, normal: Vec2, skip: usize) -> [f64; 3] {
        let mut t = [0.0; 3];
        for (k, tk) in t.iter_mut().enumerate() {
            if k != skip {
                *tk = if normal.dot(&self.generators[k]) > 0.0 {
                    self.pairs[k].f_torque
                } else {
                    -self.pairs[k].e_torque
                };
            }
        }
        t
    }

    fn point(&self, t: &[f64; 3]) -> Vec2 {
        (0..3).fold(Vec2::zeros(), |acc, k| acc + self.generators[k] * t[k])
    }

    /// The six vertices, counter-clockwise, with the pair torques there.
    #[cfg(test)]
    pub fn vertices(&self) -> Vec<BoundaryPoint> {
        // Every vertex has each pair at an extreme; the support point for a direction between
        // consecutive edge normals is a vertex. Walk the 6 edge normals' bisectors.
        let mut normals: Vec<f64> = Vec::with_capacity(6);
        for g in &self.generators {
            let n = Vec2::new(g.y, -g.x);
            normals.push(n.y.atan2(n.x));
            normals.push((-n.y).atan2(-n.x));
        }
        normals.sort_by(f64::total_cmp);
        (0..normals.len())
            .map(|i| {
                let a = normals[i];
                let b = if i + 1 < normals.len() { normals[i + 1] } else { normals[0] + std::f64::consts::TAU };
                let mid = 0.5 * (a + b);
                let t = self.extreme(Vec2::new(mid.cos(), mid.sin()), usize::MAX);
                BoundaryPoint { point: self.point(&t), pair_torques: t }
            })
            .collect()
    }

    /// Where the ray from the origin along `direction` leaves the hexagon, or `None` if the origin
    /// is not inside (a zero strength) or `direction` is zero.
    pub fn boundary(&self, direction: Vec2) -> Option<BoundaryPoint> {
        if direction.norm().is_nan() || direction.norm() <= 0.0 {
            return None;
        }
        let d = direction.normalize();
        let mut best: Option<(f64, BoundaryPoint)> = None;
        for k in 0..3 {
            let g = self.generators[k];
            for sign in [1.0, -1.0] {
                let normal = Vec2::new(g.y, -g.x) * sign;
                if normal.dot(&d) <= 0.0 {
                    continue;
                }
                let mut t = self.extreme(normal, k);
                let base = self.point(&t);
                // λ d = base + s g  →  solve for λ and s.
                let det = cross(d, g);
                if det.abs() <= f64::EPSILON * g.norm() {
                    continue;
                }
                let lambda = cross(base, g) / det;
                let s = cross(base, d) / det;
                let (lo, hi) = (-self.pairs[k].e_torque, self.pairs[k].f_torque);
                let tol = 1e-9 * (hi - lo).abs().max(1.0);
                if lambda > 0.0 && s >= lo - tol && s <= hi + tol {
                    t[k] = s.clamp(lo, hi);
                    let candidate = BoundaryPoint { point: d * lambda, pair_torques: t };
                    if best.as_ref().is_none_or(|(l, _)| lambda < *l) {
                        best = Some((lambda, candidate));
                    }
                }
            }
        }
        best.map(|(_, b)| b)
    }

    /// Activation levels for the required end force `force` (N). Zero force gives zero levels.
    pub fn share(&self, force: Vec2) -> Option<Sharing> {
        let magnitude = force.norm();
        if !magnitude.is_finite() {
            return None;
        }
        if magnitude == 0.0 {
            return Some(Sharing { levels: [0.0; 6], boundary: Vec2::zeros(), ratio: 0.0, beyond_capacity: false });
        }
        let b = self.boundary(force)?;
        let radius = b.point.norm();
        if radius.is_nan() || radius <= 0.0 {
            return None;
        }
        let ratio = magnitude / radius;
        let mut levels = [0.0; 6];
        for k in 0..3 {
            let p = &self.pairs[k];
            let width = p.f_torque + p.e_torque;
            let a_f = if width > 0.0 { (b.pair_torques[k] + p.e_torque) / width } else { 0.0 };
            levels[2 * k] = a_f * ratio;
            levels[2 * k + 1] = (1.0 - a_f) * ratio;
        }
        Some(Sharing { levels, boundary: b.point, ratio, beyond_capacity: ratio > 1.0 + 1e-12 })
    }

    /// The joint torques (N·m) that the levels produce: Σ_k (a_f F_k − a_e E_k) ρ̂_k.
    #[cfg(test)]
    pub fn torques_of(&self, levels: &[f64; 6]) -> Vec2 {
        (0..3).fold(Vec2::zeros(), |acc, k| {
            let p = &self.pairs[k];
            acc + p.direction * (levels[2 * k] * p.f_torque - levels[2 * k + 1] * p.e_torque)
        })
    }
}

/// The three pairs of a limb model built from the muscle table (the PCSA model), with what is
/// needed to turn levels back into muscle forces.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbPairs {
    pub limb: LimbModel,
    pub pairs: [PairStrength; 3],
    /// Per muscle (f1, e1, f2, e2, f3, e3): its moment arm along its pair direction (m, > 0), so
    /// that its maximum pair torque is `F_max · lever`. For monoarticular muscles this is the
    /// moment arm's magnitude; for biarticular ones the projection of the muscle's moment-arm
    /// vector on the pair direction (the rest of the vector is dropped by the three-pair model).
    pub lever: [f64; 6],
    /// Per muscle, F_max (N) behind the pair torques (for a calibrated hexagon: torque / lever).
    pub f_max: [f64; 6],
}

impl LimbPairs {
    /// Muscle forces (N) of the six levels: level × F_max.
    pub fn forces(&self, levels: &[f64; 6]) -> [f64; 6] {
        std::array::from_fn(|i| levels[i] * self.f_max[i])
    }

    /// The same pairs with other torque strengths (e.g. from a calibration); F_max follows.
    pub fn with_strengths(&self, strengths: [(f64, f64); 3]) -> Self {
        let mut out = self.clone();
        for (k, &(f, e)) in strengths.iter().enumerate() {
            out.pairs[k].f_torque = f;
            out.pairs[k].e_torque = e;
            out.f_max[2 * k] = f / self.lever[2 * k];
            out.f_max[2 * k + 1] = e / self.lever[2 * k + 1];
        }
        out
    }
}

/// The PCSA-model pairs of `limb`: the pair direction is the bisector `ρ̂ = unit(r̂_f − r̂_e)` of
/// the f muscle's unit moment-arm vector and its antagonist's reversed one (exactly their common
/// direction when they are opposite, as for every monoarticular pair); `F_k = F_max,f (r_f · ρ̂)`,
/// `E_k = F_max,e (−r_e · ρ̂)`. `None` if a muscle is missing or does not act along its pair.
pub fn limb_pairs(table: &MuscleTable, limb: LimbModel) -> Option<LimbPairs> {
    let spec = limb_muscles(limb);
    let mut f_max = [0.0; 6];
    let mut arms = [Vec2::zeros(); 6];
    for (k, name) in spec.names().iter().enumerate() {
        let m = table.muscle(name)?;
        f_max[k] = m.f_max.0;
        arms[k] = Vec2::new(m.moment_arm(spec.proximal), m.moment_arm(spec.middle));
    }
    pairs_from_arms(limb, f_max, &arms)
}

/// The pairs of `limb` from the six muscles' F_max (N) and signed moment-arm vectors (m, at
/// [P, Q], order f1, e1, …, e3), as [`limb_pairs`] builds them: one frame's pairs when the arms
/// vary with the posture ([`crate::muscle::limb_arms`]). `None` if a pair's muscles do not act
/// along it.
pub fn pairs_from_arms(limb: LimbModel, f_max: [f64; 6], arms: &[Vec2; 6]) -> Option<LimbPairs> {
    let mut pairs = [PairStrength { direction: Vec2::zeros(), f_torque: 0.0, e_torque: 0.0 }; 3];
    let mut lever = [0.0; 6];
    for k in 0..3 {
        let (rf, re) = (arms[2 * k], arms[2 * k + 1]);
        if !(rf.norm() > 0.0 && re.norm() > 0.0) {
            return None;
        }
        let bisector = rf.normalize() - re.normalize();
        if bisector.norm().is_nan() || bisector.norm() <= 0.0 {
            return None;
        }
        let direction = bisector.normalize();
        let (lf, le) = (rf.dot(&direction), -re.dot(&direction));
        if !(lf > 0.0 && le > 0.0) {
            return None;
        }
        lever[2 * k] = lf;
        lever[2 * k + 1] = le;
        pairs[k] = PairStrength { direction, f_torque: f_max[2 * k] * lf, e_torque: f_max[2 * k + 1] * le };
    }
    Some(LimbPairs { limb, pairs, lever, f_max })
}

fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Thigh 0.45 m hanging 20° forward, shank 0.4 m with the knee flexed 60°.
    fn posture() -> (Vec2, Vec2) {
        let hip = 20f64.to_radians();
        let knee = hip - 60f64.to_radians();
        let a = 0.45 * Vec2::new(hip.sin(), -hip.cos());
        let b = 0.40 * Vec2::new(knee.sin(), -knee.cos());
        (a, b)
    }

    fn equal_arm_pairs() -> [PairStrength; 3] {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        [
            PairStrength { direction: Vec2::new(1.0, 0.0), f_torque: 120.0, e_torque: 90.0 },
            PairStrength { direction: Vec2::new(0.0, 1.0), f_torque: 60.0, e_torque: 150.0 },
            PairStrength { direction: Vec2::new(s, s), f_torque: 80.0, e_torque: 70.0 },
        ]
    }

    fn parallel(a: Vec2, b: Vec2) -> bool {
        cross(a, b).abs() <= 1e-12 * a.norm() * b.norm()
    }

    #[test]
    fn equal_moment_arms_give_the_thesis_geometry() {
        let (a, b) = posture();
        let j = Jacobian::from_links(a, b);
        let hex = Hexagon::new(&j.inverse_transpose(0.05).unwrap(), equal_arm_pairs()).unwrap();
        // Sides: hip pair ∥ shank (Q–E), knee pair ∥ hip–ankle (P–E), biarticular ∥ thigh (P–Q).
        assert!(parallel(hex.generators[0], b));
        assert!(parallel(hex.generators[1], a + b));
        assert!(parallel(hex.generators[2], a));
        let v = hex.vertices();
        assert_eq!(v.len(), 6);
        for i in 0..6 {
            let edge = v[(i + 1) % 6].point - v[i].point;
            assert!(hex.generators.iter().any(|g| parallel(edge, *g)), "edge {i} not along a generator");
            // Opposite sides are parallel and equal.
            let opposite = v[(i + 4) % 6].point - v[(i + 3) % 6].point;
            assert!((edge + opposite).norm() < 1e-9);
        }
    }

    #[test]
    fn vertices_have_three_muscles_at_full_and_antagonists_off() {
        let (a, b) = posture();
        let j = Jacobian::from_links(a, b);
        let hex = Hexagon::new(&j.inverse_transpose(0.05).unwrap(), equal_arm_pairs()).unwrap();
        for v in hex.vertices() {
            let s = hex.share(v.point).unwrap();
            assert!((s.ratio - 1.0).abs() < 1e-9);
            for k in 0..3 {
                let (f, e) = (s.levels[2 * k], s.levels[2 * k + 1]);
                assert!(
                    (f - 1.0).abs() < 1e-9 && e.abs() < 1e-9 || f.abs() < 1e-9 && (e - 1.0).abs() < 1e-9,
                    "pair {k}: {f} {e}"
                );
                let want = if v.pair_torques[k] > 0.0 { 1.0 } else { 0.0 };
                assert!((f - want).abs() < 1e-9);
            }
        }
        // Midway along a side: exactly one pair at 50/50.
        let v = hex.vertices();
        let mid = 0.5 * (v[0].point + v[1].point);
        let s = hex.share(mid).unwrap();
        let half = (0..3).filter(|k| (s.levels[2 * k] - 0.5).abs() < 1e-9).count();
        assert_eq!(half, 1, "{:?}", s.levels);
    }

    #[test]
    fn levels_reproduce_the_joint_torques() {
        let (a, b) = posture();
        let j = Jacobian::from_links(a, b);
        let jit = j.inverse_transpose(0.05).unwrap();
        let hex = Hexagon::new(&jit, equal_arm_pairs()).unwrap();
        for (tp, tq) in [(30.0, -20.0), (-80.0, 10.0), (5.0, 140.0), (0.0, -1.0), (500.0, 300.0)] {
            let tau = Vec2::new(tp, tq);
            let f = jit * tau;
            assert!((j.torques(f) - tau).norm() < 1e-9, "Jᵀf = τ");
            let s = hex.share(f).unwrap();
            let back = hex.torques_of(&s.levels);
            assert!((back - tau).norm() < 1e-9, "levels give τ: {back} vs {tau}");
            assert_eq!(s.beyond_capacity, s.ratio > 1.0);
        }
        // A large torque is beyond capacity, kept above 1.
        let s = hex.share(jit * Vec2::new(5000.0, 0.0)).unwrap();
        assert!(s.beyond_capacity && s.levels.iter().any(|&l| l > 1.0));
    }

    #[test]
    fn straight_limb_is_singular() {
        let a = Vec2::new(0.0, -0.45);
        let b = Vec2::new(0.001, -0.40);
        let j = Jacobian::from_links(a, b);
        assert!(j.sin_middle < 0.01);
        assert!(j.inverse_transpose(DEFAULT_SINGULAR_SIN).is_none());
        assert!(j.inverse_transpose(0.0).is_some());
    }
}
