//! Static optimisation, the baseline of METHODS.md §4 (thesis 3.1–3.3; Crowninshield & Brand
//! 1981): per frame
//!
//! ```text
//! minimise Σ (F_i / A_i)^p   subject to   Σ_i r_ij F_i = M_j (both joints of the limb),
//!                                         0 ≤ F_i ≤ F_max,i
//! ```
//!
//! with `A_i` the muscle's PCSA (for the arm muscles, which have only an F0, the equivalent
//! `F_max,i / σ`), `r_ij` the table's signed moment arms (not the pair-projected ones of the
//! hexagon) and `M_j` the sagittal net moments of [`crate::muscle::limb_plane`].
//!
//! Because `F_max,i = σ A_i`, `F_i / A_i = σ x_i` with `x_i = F_i / F_max,i`, and the problem is
//! solved in the normalised forces `x ∈ [0, 1]`: minimise `Σ x_i^p` s.t. `Σ_i (r_ij F_max,i) x_i = M_j`.
//! p = 2 is a quadratic program; p = 3 uses the epigraph `t_i ≥ x_i³` written as the power cone
//! `(t_i, 1, x_i) ∈ K_pow(1/3)` and minimises `Σ t_i`.
//!
//! Solvers ([`SoSolver`]): for p = 2 by default the dual Newton active-set method of
//! [`crate::muscle::box_qp`] (h_i = 2, c = 0), warm-started from the previous frame, with clarabel
//! as the fallback on any frame it neither solves nor proves infeasible (counted in
//! [`SoStats::fallbacks`]); for p = 3 (not a QP) and on request, clarabel alone: one interior-point
//! solver per limb built once; per frame only `b` (the two moments) is updated
//! (`DefaultSolver::update_b`), which needs presolve and zero dropping off.
//!
//! A frame whose moments no admissible forces can produce (beyond the muscles' capacity) is
//! infeasible: it is invalid (NaN) and counted by the caller; so is any frame the solver does not
//! report as solved.

use clarabel::algebra::CscMatrix;

use crate::muscle::box_qp::{BoxQp, BoxQpOutcome, BoxQpSolver};
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Why the optimiser could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum StaticOptError {
    #[error("muscles.so_exponent must be 2 or 3, got {0}")]
    Exponent(u32),
    #[error("static optimisation: muscle {index}: {what}")]
    Muscle { index: usize, what: String },
    #[error("static optimisation: clarabel setup: {0}")]
    Setup(String),
}

/// One muscle as the optimiser sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoMuscle {
    /// Maximum force (N, > 0).
    pub f_max: f64,
    /// Signed moment arms (m) at the proximal and middle joint.
    pub arms: [f64; 2],
}

/// The result of one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum SoFrame {
    /// Muscle forces (N), in the order of the muscles given to [`StaticOptimiser::new`].
    Solved(Vec<f64>),
    /// The constraints cannot be met (moments beyond capacity).
    Infeasible,
    /// The solver stopped without a solution (status as text).
    Failed(String),
}

/// Which solver a [`StaticOptimiser`] uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SoSolver {
    /// The active-set QP solver for p = 2 (clarabel as its fallback); clarabel for p = 3.
    #[default]
    ActiveSet,
    /// Clarabel's interior point on every frame (the reference the active set is checked against
    /// by the tests and the `muscles` bench).
    #[cfg(any(test, feature = "bench"))]
    Clarabel,
}

/// How the frames of an optimiser were solved.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SoStats {
    /// Frames the active-set solver settled (solved or proved infeasible).
    pub active_set: usize,
    /// Newton steps the active-set solver took over those frames.
    pub newton_steps: usize,
    /// Frames handed to clarabel because the active-set solver did not settle them.
    pub fallbacks: usize,
    /// Frames clarabel solved (fallbacks included).
    pub clarabel: usize,
}

/// A reusable optimiser for one limb model.
pub struct StaticOptimiser {
    solver: DefaultSolver<f64>,
    /// The p = 2 problem and its warm-started solver, when the active set is in use.
    active_set: Option<(BoxQp, BoxQpSolver)>,
    muscles: Vec<SoMuscle>,
    b: Vec<f64>,
    x: Vec<f64>,
    stats: SoStats,
    /// The exponent (2 or 3).
    p: u32,
    /// The arms changed since clarabel's problem was built ([`StaticOptimiser::set_arms`]).
    clarabel_stale: bool,
}

/// The p = 2 problem of the active-set solver: Σ x_i² = ½ Σ 2 x_i²; rows r_ij F_max,i; 0 ≤ x ≤ 1.
fn box_qp(muscles: &[SoMuscle]) -> Result<BoxQp, StaticOptError> {
    let n = muscles.len();
    let a: Vec<f64> = (0..2).flat_map(|j| muscles.iter().map(move |m| m.arms[j] * m.f_max)).collect();
    BoxQp::new(vec![2.0; n], vec![0.0; n], vec![0.0; n], vec![1.0; n], a, 2)
        .map_err(|e| StaticOptError::Setup(e.to_string()))
}

/// Clarabel's problem for `muscles` and exponent `p`, and its right-hand side `b`.
fn clarabel_problem(muscles: &[SoMuscle], p: u32) -> Result<(DefaultSolver<f64>, Vec<f64>), StaticOptError> {
    let n = muscles.len();
    // Variables: x (n), and for p = 3 also t (n).
    let nv = if p == 3 { 2 * n } else { n };
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    // Equalities: Σ r_ij F_max,i x_i = M_j.
    for j in 0..2 {
        for (i, m) in muscles.iter().enumerate() {
            rows.push(j);
            cols.push(i);
            vals.push(m.arms[j] * m.f_max);
        }
        b.push(0.0);
    }
    // 0 ≤ x ≤ 1: s = x ≥ 0, s = 1 − x ≥ 0.
    for i in 0..n {
        rows.push(2 + i);
        cols.push(i);
        vals.push(-1.0);
        b.push(0.0);
    }
    for i in 0..n {
        rows.push(2 + n + i);
        cols.push(i);
        vals.push(1.0);
        b.push(1.0);
    }
    let mut cones = vec![SupportedConeT::ZeroConeT(2), SupportedConeT::NonnegativeConeT(2 * n)];
    let (p_matrix, q) = if p == 2 {
        (CscMatrix::new_from_triplets(nv, nv, (0..n).collect(), (0..n).collect(), vec![2.0; n]), vec![0.0; nv])
    } else {
        // (t_i, 1, x_i) ∈ K_pow(1/3): s = b − A v with rows −t_i, 0 (b = 1), −x_i.
        for i in 0..n {
            let r = 2 + 2 * n + 3 * i;
            rows.extend([r, r + 2]);
            cols.extend([n + i, i]);
            vals.extend([-1.0, -1.0]);
            b.extend([0.0, 1.0, 0.0]);
            cones.push(SupportedConeT::PowerConeT(1.0 / 3.0));
        }
        let mut q = vec![0.0; nv];
        for qi in q.iter_mut().skip(n) {
            *qi = 1.0;
        }
        (CscMatrix::zeros((nv, nv)), q)
    };
    let m_rows = b.len();
    let a = CscMatrix::new_from_triplets(m_rows, nv, rows, cols, vals);
    let solver = DefaultSolver::new(&p_matrix, &q, &a, &b, &cones, settings()?)
        .map_err(|e| StaticOptError::Setup(e.to_string()))?;
    Ok((solver, b))
}

impl std::fmt::Debug for StaticOptimiser {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StaticOptimiser")
            .field("muscles", &self.muscles)
            .field("active_set", &self.active_set.is_some())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// Clarabel's tolerances. Tighter ones do not help: at gaps of 1e-15 / 1e-13 clarabel stops as
/// "almost solved" with muscles ~1e-4 off their bound (measured on the real sessions, test
/// `static_opt_solvers`).
fn settings() -> Result<DefaultSettings<f64>, StaticOptError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_feas(1e-10)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .build()
        .map_err(|e| StaticOptError::Setup(e.to_string()))
}

impl StaticOptimiser {
    /// Builds the problem for `muscles` with exponent `p` (2 or 3), default solver.
    pub fn new(muscles: &[SoMuscle], p: u32) -> Result<Self, StaticOptError> {
        Self::with_solver(muscles, p, SoSolver::default())
    }

    /// Builds the problem with the given solver choice.
    pub fn with_solver(muscles: &[SoMuscle], p: u32, choice: SoSolver) -> Result<Self, StaticOptError> {
        if !(p == 2 || p == 3) {
            return Err(StaticOptError::Exponent(p));
        }
        for (index, m) in muscles.iter().enumerate() {
            if !(m.f_max.is_finite() && m.f_max > 0.0) {
                return Err(StaticOptError::Muscle { index, what: format!("F_max must be > 0 N, got {}", m.f_max) });
            }
            if !m.arms.iter().all(|a| a.is_finite()) {
                return Err(StaticOptError::Muscle { index, what: "moment arm is not finite".into() });
            }
        }
        let (solver, b) = clarabel_problem(muscles, p)?;
        let n = muscles.len();
        let active_set =
            if p == 2 && choice == SoSolver::ActiveSet { Some((box_qp(muscles)?, BoxQpSolver::new())) } else { None };
        Ok(Self {
            solver,
            active_set,
            muscles: muscles.to_vec(),
            b,
            x: vec![0.0; n],
            stats: SoStats::default(),
            p,
            clarabel_stale: false,
        })
    }

    /// Changes the muscles' moment arms (m, [proximal, middle] per muscle, same order as given to
    /// [`Self::new`]) for the next frames: the posture-dependent arms of
    /// [`crate::muscle::limb_arms`]. The active-set problem is rebuilt at once (its warm start is
    /// kept); clarabel's only when a frame falls back to it.
    pub fn set_arms(&mut self, arms: &[[f64; 2]]) -> Result<(), StaticOptError> {
        if arms.len() != self.muscles.len() {
            return Err(StaticOptError::Setup(format!("{} arms for {} muscles", arms.len(), self.muscles.len())));
        }
        if let Some(index) = arms.iter().position(|a| !a.iter().all(|v| v.is_finite())) {
            return Err(StaticOptError::Muscle { index, what: "moment arm is not finite".into() });
        }
        if self.muscles.iter().zip(arms).all(|(m, a)| m.arms == *a) {
            return Ok(());
        }
        for (m, a) in self.muscles.iter_mut().zip(arms) {
            m.arms = *a;
        }
        if let Some((qp, _)) = self.active_set.as_mut() {
            *qp = box_qp(&self.muscles)?;
        }
        self.clarabel_stale = true;
        Ok(())
    }

    /// How the frames so far were solved.
    pub fn stats(&self) -> SoStats {
        self.stats
    }

    /// The equality multipliers λ (per N·m) of the last frame the active set solved, `None` on
    /// the clarabel path. Muscle i's unclamped normalised force is `Σ_j λ_j r_ij F_max,i / 2`:
    /// a muscle at a bound whose unclamped value sits on that bound is weakly active.
    #[cfg(test)]
    pub fn multipliers(&self) -> Option<[f64; 2]> {
        self.active_set.as_ref().map(|(_, s)| {
            let l = s.multipliers();
            [l[0], l[1]]
        })
    }

    /// Solves one frame for the sagittal moments (N·m) at the proximal and middle joint.
    pub fn solve(&mut self, moments: [f64; 2]) -> SoFrame {
        if !moments.iter().all(|m| m.is_finite()) {
            return SoFrame::Failed("moment not finite".into());
        }
        if let Some((qp, solver)) = self.active_set.as_mut() {
            match solver.solve(qp, &moments, &mut self.x) {
                BoxQpOutcome::Solved { iterations } => {
                    self.stats.active_set += 1;
                    self.stats.newton_steps += iterations;
                    return SoFrame::Solved(self.muscles.iter().zip(&self.x).map(|(m, x)| x * m.f_max).collect());
                }
                BoxQpOutcome::Infeasible => {
                    self.stats.active_set += 1;
                    return SoFrame::Infeasible;
                }
                BoxQpOutcome::NotConverged => self.stats.fallbacks += 1,
            }
        }
        self.clarabel(moments)
    }

    fn clarabel(&mut self, moments: [f64; 2]) -> SoFrame {
        if self.clarabel_stale {
            match clarabel_problem(&self.muscles, self.p) {
                Ok((solver, b)) => {
                    self.solver = solver;
                    self.b = b;
                    self.clarabel_stale = false;
                }
                Err(e) => return SoFrame::Failed(e.to_string()),
            }
        }
        self.b[0] = moments[0];
        self.b[1] = moments[1];
        // Only the two equality rows change: a sparse update of b.
        const ROWS: [usize; 2] = [0, 1];
        if let Err(e) = self.solver.update_b(&ROWS.iter().zip(moments.iter())) {
            return SoFrame::Failed(format!("update: {e}"));
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.stats.clarabel += 1;
                let forces = self.muscles.iter().zip(&sol.x).map(|(m, x)| x.clamp(0.0, 1.0) * m.f_max).collect();
                SoFrame::Solved(forces)
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => SoFrame::Infeasible,
            other => SoFrame::Failed(format!("{other:?}")),
        }
    }

    /// Moments (N·m) that forces produce at the two joints: `Σ r_ij F_i`.
    #[cfg(test)]
    pub fn moments_of(&self, forces: &[f64]) -> [f64; 2] {
        let mut m = [0.0; 2];
        for (mu, f) in self.muscles.iter().zip(forces) {
            m[0] += mu.arms[0] * f;
            m[1] += mu.arms[1] * f;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn muscles() -> Vec<SoMuscle> {
        vec![
            SoMuscle { f_max: 2000.0, arms: [-0.05, 0.0] },
            SoMuscle { f_max: 2400.0, arms: [0.04, 0.0] },
            SoMuscle { f_max: 400.0, arms: [0.0, -0.03] },
            SoMuscle { f_max: 8000.0, arms: [0.0, 0.045] },
            SoMuscle { f_max: 2000.0, arms: [-0.05, -0.04] },
            SoMuscle { f_max: 1700.0, arms: [0.042, 0.05] },
        ]
    }

    #[test]
    fn changed_arms_solve_as_a_new_optimiser_with_them() {
        let moved: Vec<[f64; 2]> = muscles().iter().map(|m| [m.arms[0] * 1.2, m.arms[1] * 0.8]).collect();
        let fresh: Vec<SoMuscle> =
            muscles().iter().zip(&moved).map(|(m, a)| SoMuscle { f_max: m.f_max, arms: *a }).collect();
        for solver in [SoSolver::ActiveSet, SoSolver::Clarabel] {
            let mut so = StaticOptimiser::with_solver(&muscles(), 2, solver).unwrap();
            let _ = so.solve([30.0, -20.0]);
            so.set_arms(&moved).unwrap();
            let mut reference = StaticOptimiser::with_solver(&fresh, 2, solver).unwrap();
            let (SoFrame::Solved(a), SoFrame::Solved(b)) = (so.solve([30.0, -20.0]), reference.solve([30.0, -20.0]))
            else {
                panic!("not solved")
            };
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-6 * (1.0 + y.abs()), "{solver:?}: {a:?} vs {b:?}");
            }
            let m = so.moments_of(&a);
            assert!((m[0] - 30.0).abs() < 1e-6 && (m[1] + 20.0).abs() < 1e-6, "{m:?}");
        }
        let mut so = StaticOptimiser::new(&muscles(), 2).unwrap();
        assert!(so.set_arms(&moved[..3]).is_err());
        let mut bad = moved.clone();
        bad[2][1] = f64::NAN;
        assert!(matches!(so.set_arms(&bad), Err(StaticOptError::Muscle { index: 2, .. })));
    }

    #[test]
    fn single_joint_quadratic_has_the_closed_form() {
        // One joint, two agonists: min x1² + x2² s.t. a1 x1 + a2 x2 = M → x_i = a_i M / Σ a².
        let m = [SoMuscle { f_max: 1000.0, arms: [0.05, 0.0] }, SoMuscle { f_max: 500.0, arms: [0.02, 0.0] }];
        let mut so = StaticOptimiser::new(&m, 2).unwrap();
        let (a1, a2) = (50.0, 10.0);
        let moment = 20.0;
        let SoFrame::Solved(f) = so.solve([moment, 0.0]) else { panic!("not solved") };
        let x1 = a1 * moment / (a1 * a1 + a2 * a2);
        let x2 = a2 * moment / (a1 * a1 + a2 * a2);
        assert!((f[0] - 1000.0 * x1).abs() < 1e-5, "{f:?}");
        assert!((f[1] - 500.0 * x2).abs() < 1e-5, "{f:?}");
    }

    #[test]
    fn constraints_hold_for_both_exponents_and_infeasible_is_reported() {
        for p in [2, 3] {
            let mut so = StaticOptimiser::new(&muscles(), p).unwrap();
            for tau in [[30.0, -20.0], [-80.0, 60.0], [10.0, 150.0], [0.0, 0.0]] {
                let SoFrame::Solved(f) = so.solve(tau) else { panic!("p {p} {tau:?} not solved") };
                let m = so.moments_of(&f);
                assert!((m[0] - tau[0]).abs() < 1e-6 && (m[1] - tau[1]).abs() < 1e-6, "p {p}: {m:?} vs {tau:?}");
                for (fi, mu) in f.iter().zip(muscles()) {
                    assert!(*fi >= 0.0 && *fi <= mu.f_max);
                }
                // Antagonists stay off for a pure hip moment with p = 2.
            }
            assert_eq!(so.solve([5000.0, 0.0]), SoFrame::Infeasible, "p {p}");
        }
        assert!(matches!(StaticOptimiser::new(&muscles(), 4), Err(StaticOptError::Exponent(4))));
    }

    #[test]
    fn active_set_matches_clarabel_and_p3_stays_with_clarabel() {
        let mut fast = StaticOptimiser::new(&muscles(), 2).unwrap();
        let mut reference = StaticOptimiser::with_solver(&muscles(), 2, SoSolver::Clarabel).unwrap();
        let mut frames = 0;
        for a in -8..=8 {
            for b in -8..=8 {
                // Off the round numbers: at (−100, −40) two muscles reach the moments exactly and
                // two others sit at 0 with a zero multiplier, where clarabel stops ~1e-6 inside.
                let tau = [12.5 * a as f64 + 0.37, 20.0 * b as f64 - 0.61];
                match (fast.solve(tau), reference.solve(tau)) {
                    (SoFrame::Solved(f), SoFrame::Solved(r)) => {
                        let obj = |f: &[f64]| f.iter().zip(muscles()).map(|(f, m)| (f / m.f_max).powi(2)).sum::<f64>();
                        let (of, or) = (obj(&f), obj(&r));
                        assert!((of - or).abs() <= 1e-6 * or.max(1e-12), "{tau:?}: {of} vs {or}");
                        for ((x, y), m) in f.iter().zip(&r).zip(muscles()) {
                            assert!((x - y).abs() < 1e-5 * m.f_max, "{tau:?}: {f:?} vs {r:?}");
                        }
                        frames += 1;
                    }
                    (SoFrame::Infeasible, SoFrame::Infeasible) => {}
                    (x, y) => panic!("{tau:?}: active set {x:?}, clarabel {y:?}"),
                }
            }
        }
        assert!(frames > 100, "{frames}");
        let st = fast.stats();
        assert_eq!((st.active_set, st.fallbacks, st.clarabel), (17 * 17, 0, 0), "{st:?}");
        assert_eq!(reference.stats().active_set, 0);
        let mut cubic = StaticOptimiser::new(&muscles(), 3).unwrap();
        assert!(matches!(cubic.solve([30.0, -20.0]), SoFrame::Solved(_)));
        assert_eq!(cubic.stats().clarabel, 1);
        assert_eq!(cubic.stats().active_set, 0);
    }
}
