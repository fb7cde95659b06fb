//! A small dense quadratic program with a diagonal Hessian, a few equalities and box bounds —
//! the form of static optimisation with p = 2 (METHODS.md §4):
//!
//! ```text
//! minimise ½ Σ h_i x_i² + Σ c_i x_i   subject to   A x = b   (m rows, m ≤ MAX_ROWS),
//!                                                   l ≤ x ≤ u,          h_i > 0
//! ```
//!
//! Method: Newton on the dual. For multipliers λ the Lagrangian's minimiser over the box is
//! separable, `x_i(λ) = clamp(((Aᵀλ)_i − c_i) / h_i, l_i, u_i)`, and the dual
//! `D(λ) = min_{l≤x≤u} ½xᵀHx + cᵀx − λᵀ(Ax − b)` is concave, once differentiable and piecewise
//! quadratic with gradient `b − A x(λ)`. On the region where the free set F (the variables
//! strictly inside their bounds) is fixed, the Hessian is `−K`, `K = A_F H_F⁻¹ A_Fᵀ` (m × m), and
//! one Newton step solves the equality-constrained problem with the others held at their bounds.
//! Each step is followed by an exact line search along the Newton direction (D along a ray is
//! piecewise quadratic: its slope is piecewise linear with breakpoints where a variable reaches a
//! bound). When the step lands on a λ whose `x(λ)` meets `A x = b`, `x(λ)` satisfies every KKT
//! condition: it minimises the Lagrangian over the box and is feasible, so it is the optimum
//! (unique, H being positive definite). The active set is read off `x`: variables at a bound.
//!
//! Warm start: λ is kept from the previous call, so a frame whose active set is that of the frame
//! before is solved by the first Newton step (the equality problem on the previous active set).
//!
//! Infeasibility (no x in the box meets `A x = b`) is proved, not guessed: with `m ≤ 2` the set
//! `{A x : l ≤ x ≤ u}` is a zonotope whose edges are parallel to A's columns, so `b` lies outside
//! it exactly when some edge normal `y` (or a coordinate axis) has `yᵀb > Σ_i max(l_i yᵀa_i,
//! u_i yᵀa_i)` (Farkas); for any m, a line search along which D grows without bound gives the same
//! certificate. Anything else that does not converge is reported as such, for the caller to hand
//! to a general solver.

// Index loops over the parallel arrays of a dense kernel read as the equations do.
#![allow(clippy::needless_range_loop)]

/// The largest number of equality rows handled (the m × m Newton systems live on the stack).
pub const MAX_ROWS: usize = 4;

/// Newton iterations before giving up.
const MAX_ITERATIONS: usize = 50;

/// Relative tolerance on `A x = b` (to the scale of `b` and of `A` over the box).
const TOL_EQUALITY: f64 = 1e-11;

/// Relative margin an infeasibility certificate must clear (rounding is not infeasibility).
const TOL_CERTIFICATE: f64 = 1e-9;

/// Why a problem could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoxQpError {
    #[error("box QP: {rows} equality rows, at most {MAX_ROWS} supported")]
    TooManyRows { rows: usize },
    #[error("box QP: variable {index}: {what}")]
    Variable { index: usize, what: &'static str },
    #[error("box QP: constraint matrix has {got} entries, expected {rows} × {cols}")]
    Shape { got: usize, rows: usize, cols: usize },
}

/// A problem's fixed data: everything but the right-hand side `b`.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxQp {
    /// Hessian diagonal (> 0).
    h: Vec<f64>,
    /// Linear term.
    c: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Equality matrix, row-major, `rows × h.len()`.
    a: Vec<f64>,
    rows: usize,
    /// `max_j Σ_i |A_ji| max(|l_i|, |u_i|)`: the scale of `A x` over the box.
    a_scale: f64,
}

/// How one solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxQpOutcome {
    /// `x` is the optimum; Newton steps taken (0: the warm start was already optimal).
    Solved { iterations: usize },
    /// No point of the box meets the equalities (a certificate was found).
    Infeasible,
    /// Neither an optimum nor a certificate within the iteration limit (for example `b` on the
    /// boundary of what the box can produce, where the dual has no maximiser).
    NotConverged,
}

impl BoxQp {
    /// `h`, `c`, bounds: one entry per variable; `a` row-major with `rows` rows.
    pub fn new(
        h: Vec<f64>,
        c: Vec<f64>,
        lower: Vec<f64>,
        upper: Vec<f64>,
        a: Vec<f64>,
        rows: usize,
    ) -> Result<Self, BoxQpError> {
        let n = h.len();
        if rows > MAX_ROWS {
            return Err(BoxQpError::TooManyRows { rows });
        }
        if a.len() != rows * n || c.len() != n || lower.len() != n || upper.len() != n {
            return Err(BoxQpError::Shape { got: a.len(), rows, cols: n });
        }
        for i in 0..n {
            let bad = |what| Err(BoxQpError::Variable { index: i, what });
            if !(h[i].is_finite() && h[i] > 0.0) {
                return bad("Hessian diagonal must be finite and > 0");
            }
            if !(c[i].is_finite() && lower[i].is_finite() && upper[i].is_finite()) {
                return bad("linear term and bounds must be finite");
            }
            if lower[i] > upper[i] {
                return bad("lower bound above upper bound");
            }
            if (0..rows).any(|j| !a[j * n + i].is_finite()) {
                return bad("constraint coefficient is not finite");
            }
        }
        let a_scale = (0..rows)
            .map(|j| (0..n).map(|i| a[j * n + i].abs() * lower[i].abs().max(upper[i].abs())).sum::<f64>())
            .fold(0.0, f64::max);
        Ok(Self { h, c, lower, upper, a, rows, a_scale })
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.h.len()
    }

    /// Number of equality rows.
    #[cfg(test)]
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The objective `½ Σ h_i x_i² + Σ c_i x_i`.
    #[cfg(test)]
    pub fn objective(&self, x: &[f64]) -> f64 {
        self.h.iter().zip(&self.c).zip(x).map(|((h, c), x)| 0.5 * h * x * x + c * x).sum()
    }

    /// `A x`, row by row.
    pub fn apply(&self, x: &[f64]) -> [f64; MAX_ROWS] {
        let n = self.len();
        let mut out = [0.0; MAX_ROWS];
        for (j, o) in out.iter_mut().enumerate().take(self.rows) {
            *o = self.a[j * n..(j + 1) * n].iter().zip(x).map(|(a, x)| a * x).sum();
        }
        out
    }

    /// `(Aᵀy)_i`.
    fn column_dot(&self, i: usize, y: &[f64; MAX_ROWS]) -> f64 {
        let n = self.len();
        (0..self.rows).map(|j| self.a[j * n + i] * y[j]).sum()
    }

    /// The box minimiser of the Lagrangian for `v = Aᵀλ`.
    fn x_of(&self, i: usize, v: f64) -> f64 {
        ((v - self.c[i]) / self.h[i]).clamp(self.lower[i], self.upper[i])
    }

    /// `yᵀb − max_{l≤x≤u} yᵀAx`, and the scale it is to be judged against. Positive beyond the
    /// margin: `y` proves `A x = b` infeasible on the box.
    fn farkas(&self, y: &[f64; MAX_ROWS], b: &[f64]) -> (f64, f64) {
        let yb: f64 = y.iter().zip(b).map(|(y, b)| y * b).sum();
        let (mut support, mut scale) = (0.0, yb.abs());
        for i in 0..self.len() {
            let w = self.column_dot(i, y);
            support += (w * self.lower[i]).max(w * self.upper[i]);
            scale += w.abs() * self.lower[i].abs().max(self.upper[i].abs());
        }
        (yb - support, scale)
    }

    fn certified_infeasible(&self, y: &[f64; MAX_ROWS], b: &[f64]) -> bool {
        let (gap, scale) = self.farkas(y, b);
        gap > TOL_CERTIFICATE * scale && scale > 0.0
    }

    /// Exact infeasibility test for one or two rows (module doc); `false` when not decided.
    fn zonotope_excludes(&self, b: &[f64]) -> bool {
        let n = self.len();
        match self.rows {
            1 => [1.0, -1.0].iter().any(|&s| self.certified_infeasible(&[s, 0.0, 0.0, 0.0], b)),
            2 => {
                let axes = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]];
                let normals = (0..n).flat_map(|i| {
                    let (p, q) = (self.a[i], self.a[n + i]);
                    [[-q, p], [q, -p]]
                });
                axes.into_iter()
                    .chain(normals)
                    .filter(|y| y[0] != 0.0 || y[1] != 0.0)
                    .any(|y| self.certified_infeasible(&[y[0], y[1], 0.0, 0.0], b))
            }
            _ => false,
        }
    }
}

/// The solver's state between calls: the multipliers of the last solved problem (the warm start)
/// and scratch space, so a solve allocates nothing.
#[derive(Debug, Clone, Default)]
pub struct BoxQpSolver {
    lambda: [f64; MAX_ROWS],
    v: Vec<f64>,
    w: Vec<f64>,
    breaks: Vec<f64>,
}

impl BoxQpSolver {
    pub fn new() -> Self {
        Self::default()
    }

    /// The multipliers of the last solved problem (the warm start of the next), one per row.
    #[cfg(test)]
    pub fn multipliers(&self) -> &[f64; MAX_ROWS] {
        &self.lambda
    }

    /// Forgets the warm start (the next solve starts from λ = 0).
    pub fn reset(&mut self) {
        self.lambda = [0.0; MAX_ROWS];
    }

    /// Solves `qp` for the right-hand side `b` (`qp.rows()` entries), writing the optimum to `x`
    /// (`qp.len()` entries) when it returns [`BoxQpOutcome::Solved`]; `x` is unspecified otherwise.
    pub fn solve(&mut self, qp: &BoxQp, b: &[f64], x: &mut [f64]) -> BoxQpOutcome {
        let (n, m) = (qp.len(), qp.rows);
        assert!(b.len() == m && x.len() == n, "box QP: b has {} of {m} rows, x {} of {n} entries", b.len(), x.len());
        if !b.iter().all(|v| v.is_finite()) || !self.lambda.iter().all(|v| v.is_finite()) {
            self.reset();
        }
        if !b.iter().all(|v| v.is_finite()) {
            return BoxQpOutcome::NotConverged;
        }
        if qp.zonotope_excludes(b) {
            return BoxQpOutcome::Infeasible;
        }
        let b_scale = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        let tol = TOL_EQUALITY * b_scale.max(qp.a_scale).max(f64::MIN_POSITIVE);
        // Regularisation of K relative to the full K = A H⁻¹ Aᵀ: keeps the Newton system solvable
        // where fewer than m variables are free (the dual is then flat in some direction).
        let mut trace = 0.0;
        for j in 0..m {
            trace += (0..n).map(|i| qp.a[j * n + i].powi(2) / qp.h[i]).sum::<f64>();
        }
        let eps = (1e-13 * trace / m.max(1) as f64).max(f64::MIN_POSITIVE);
        self.v.resize(n, 0.0);
        self.w.resize(n, 0.0);
        let warm = self.lambda;
        for iteration in 0..=MAX_ITERATIONS {
            // x(λ) and the dual gradient g = b − A x(λ).
            for i in 0..n {
                self.v[i] = qp.column_dot(i, &self.lambda);
                x[i] = qp.x_of(i, self.v[i]);
            }
            let ax = qp.apply(x);
            let mut g = [0.0; MAX_ROWS];
            for j in 0..m {
                g[j] = b[j] - ax[j];
            }
            if g.iter().all(|v| v.abs() <= tol) {
                return BoxQpOutcome::Solved { iterations: iteration };
            }
            if iteration == MAX_ITERATIONS {
                break;
            }
            // Newton direction: (K + εI) d = g over the free set.
            let mut k = [[0.0; MAX_ROWS]; MAX_ROWS];
            for i in 0..n {
                if x[i] > qp.lower[i] && x[i] < qp.upper[i] {
                    for r in 0..m {
                        let ar = qp.a[r * n + i] / qp.h[i];
                        for s in 0..=r {
                            k[r][s] += ar * qp.a[s * n + i];
                        }
                    }
                }
            }
            for (r, row) in k.iter_mut().enumerate().take(m) {
                row[r] += eps;
            }
            let Some(d) = cholesky_solve(&k, &g, m) else { break };
            match self.line_search(qp, b, &d) {
                Step::To(t) => {
                    for j in 0..m {
                        self.lambda[j] += t * d[j];
                    }
                }
                Step::Unbounded => {
                    if qp.certified_infeasible(&d, b) {
                        self.lambda = warm;
                        return BoxQpOutcome::Infeasible;
                    }
                    break;
                }
                Step::Stuck => break,
            }
        }
        self.lambda = warm;
        BoxQpOutcome::NotConverged
    }

    /// The maximiser `t > 0` of `D(λ + t d)`: the root of its slope
    /// `φ'(t) = dᵀb − Σ_i w_i x_i(v + t w)`, `w = Aᵀd`, which is continuous, non-increasing and
    /// linear between the breakpoints where some `x_i` reaches a bound.
    fn line_search(&mut self, qp: &BoxQp, b: &[f64], d: &[f64; MAX_ROWS]) -> Step {
        let n = qp.len();
        let db: f64 = d.iter().zip(b).map(|(d, b)| d * b).sum();
        self.breaks.clear();
        for i in 0..n {
            let w = qp.column_dot(i, d);
            self.w[i] = w;
            if w != 0.0 {
                for bound in [qp.lower[i], qp.upper[i]] {
                    let t = (bound * qp.h[i] + qp.c[i] - self.v[i]) / w;
                    if t > 0.0 && t.is_finite() {
                        self.breaks.push(t);
                    }
                }
            }
        }
        self.breaks.sort_unstable_by(f64::total_cmp);
        let slope =
            |t: f64| -> f64 { db - (0..n).map(|i| self.w[i] * qp.x_of(i, self.v[i] + t * self.w[i])).sum::<f64>() };
        let (mut t0, mut p0) = (0.0, slope(0.0));
        if p0.is_nan() || p0 <= 0.0 {
            return Step::Stuck;
        }
        for &t1 in &self.breaks {
            if t1 <= t0 {
                continue;
            }
            let p1 = slope(t1);
            if p1 <= 0.0 {
                // φ' is linear on [t0, t1]: its root.
                return Step::To(t0 + p0 * (t1 - t0) / (p0 - p1));
            }
            (t0, p0) = (t1, p1);
        }
        // Past the last breakpoint every variable that moves is at a bound: φ' is constant > 0.
        Step::Unbounded
    }
}

enum Step {
    To(f64),
    Unbounded,
    Stuck,
}

/// Solves the symmetric positive definite `k x = g` (lower triangle of `k` used), `None` when a
/// pivot is not positive.
fn cholesky_solve(k: &[[f64; MAX_ROWS]; MAX_ROWS], g: &[f64; MAX_ROWS], m: usize) -> Option<[f64; MAX_ROWS]> {
    let mut l = [[0.0; MAX_ROWS]; MAX_ROWS];
    for r in 0..m {
        for s in 0..=r {
            let sum = k[r][s] - (0..s).map(|t| l[r][t] * l[s][t]).sum::<f64>();
            if r == s {
                if sum.is_nan() || sum <= 0.0 || sum.is_infinite() {
                    return None;
                }
                l[r][r] = sum.sqrt();
            } else {
                l[r][s] = sum / l[s][s];
            }
        }
    }
    let mut y = [0.0; MAX_ROWS];
    for r in 0..m {
        y[r] = (g[r] - (0..r).map(|t| l[r][t] * y[t]).sum::<f64>()) / l[r][r];
    }
    let mut x = [0.0; MAX_ROWS];
    for r in (0..m).rev() {
        x[r] = (y[r] - (r + 1..m).map(|t| l[t][r] * x[t]).sum::<f64>()) / l[r][r];
    }
    Some(x)
}

#[cfg(test)]
#[path = "box_qp_tests.rs"]
mod tests;
