//! Fixed points of the return map and their Floquet multipliers (thesis §5.2,
//! §5.4, §6.2).
//!
//! The thesis iterated the map until it settled and took multipliers from a
//! forward-difference Jacobian with perturbation 0.01. Here: iterate to settle,
//! detect the period (up to 16), then a damped least-squares Newton on
//! `Pᵏ(z) − z` through the SVD — Levenberg–Marquardt with a vanishing damping,
//! i.e. the minimum-norm Gauss–Newton step — so a neutral direction (the unit
//! multiplier of the conservative limit, where `J − I` is singular) does not
//! stall it. Multipliers are the eigenvalues (real Schur form, nalgebra) of the
//! Jacobian of `Pᵏ`, by central differences with steps from the tolerance, or
//! the thesis's forward difference for comparison.

use super::return_map::{MapError, ReturnMap};
use super::{AnalysisError, Progress};
use crate::model::{summarize, Failure, StrideRecord, Summary};
use nalgebra::DMatrix;

/// Longest period of a gait that is detected or solved for (strides); basins
/// recognise attractors up to it too.
pub const MAX_PERIOD: u32 = 16;

/// How to take the Jacobian of the return map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum JacobianMethod {
    /// Central differences, step `∛rtol · max(|zᵢ|, 1)` (balances truncation
    /// `O(h²)` against integration error `O(rtol/h)`); the exact (variational)
    /// Jacobian instead when a perturbed orbit falls, as it can for a gait close
    /// to falling.
    #[default]
    Central,
    /// The thesis's forward difference: perturbation 0.01 in the table's units
    /// (m/s, degrees, m, m/s).
    ThesisForward,
    /// Exact: the variational equations with saltation matrices
    /// ([`super::monodromy`]).
    Variational,
}

/// Settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedPointOptions {
    /// The period to solve for; `None`: detect it (up to `max_period`).
    pub period: Option<u32>,
    /// Largest period detected.
    pub max_period: u32,
    /// Strides iterated from the initial guess before Newton.
    pub settle_strides: u32,
    /// Stop settling once a stride changes the state by less than this.
    pub settle_tol: f64,
    /// Converged when `|Pᵏ(z) − z|∞` is below this.
    pub tol: f64,
    /// Newton iterations at most.
    pub max_newton: u32,
    /// The Jacobian for the multipliers.
    pub jacobian: JacobianMethod,
}

impl Default for FixedPointOptions {
    fn default() -> Self {
        FixedPointOptions {
            period: None,
            max_period: MAX_PERIOD,
            settle_strides: 200,
            settle_tol: 1e-6,
            tol: 1e-9,
            max_newton: 25,
            jacobian: JacobianMethod::Central,
        }
    }
}

/// A Floquet multiplier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multiplier {
    pub re: f64,
    pub im: f64,
    pub modulus: f64,
}

/// Linear stability of a periodic gait.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stability {
    /// All multipliers inside the unit circle.
    Stable,
    /// One outside.
    Unstable,
    /// The conservative limit: a multiplier at exactly 1 by energy conservation,
    /// the others on or inside the circle.
    Neutral,
}

/// The answer.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedPoint {
    pub converged: bool,
    /// Strides in one period.
    pub period: u32,
    /// The fixed point, section coordinates (length 4, or 2 for the single-mass model).
    pub z: Vec<f64>,
    /// `|Pᵏ(z) − z|∞` at the answer.
    pub residual: f64,
    /// Settling strides plus Newton iterations.
    pub iterations: u32,
    /// Jacobian of `Pᵏ` at the answer (row-major), empty if not computed.
    pub jacobian: Vec<Vec<f64>>,
    pub multipliers: Vec<Multiplier>,
    pub max_modulus: f64,
    pub stability: Stability,
    /// The gait fell (while settling or at the answer).
    pub failure: Option<Failure>,
    /// Summary over one period at the answer.
    pub summary: Option<Summary>,
    /// The strides of one period at the answer.
    pub orbit: Vec<StrideRecord>,
}

impl FixedPoint {
    fn failed(z: Vec<f64>, f: Failure, iterations: u32) -> Self {
        FixedPoint {
            converged: false,
            period: 1,
            z,
            residual: f64::INFINITY,
            iterations,
            jacobian: vec![],
            multipliers: vec![],
            max_modulus: f64::NAN,
            stability: Stability::Unstable,
            failure: Some(f),
            summary: None,
            orbit: vec![],
        }
    }
}

fn norm_inf(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// `Pᵏ(z) − z`.
fn residual(map: &ReturnMap, z: &[f64], k: u32) -> Result<Vec<f64>, MapError> {
    let (pz, _) = map.iterate(z, k)?;
    Ok(diff(&pz, z))
}

/// Jacobian of `Pᵏ` at `z`.
pub fn jacobian(
    map: &ReturnMap,
    z: &[f64],
    k: u32,
    method: JacobianMethod,
) -> Result<DMatrix<f64>, MapError> {
    let n = z.len();
    let mut j = DMatrix::zeros(n, n);
    match method {
        JacobianMethod::Central => {
            let base = map.opts.integrator.rtol.cbrt();
            for c in 0..n {
                let h = base * z[c].abs().max(1.0);
                let mut zp = z.to_vec();
                let mut zm = z.to_vec();
                zp[c] += h;
                zm[c] -= h;
                let (fp, fm) = match (map.iterate(&zp, k), map.iterate(&zm, k)) {
                    (Ok((fp, _)), Ok((fm, _))) => (fp, fm),
                    // a perturbed orbit fell (the gait is close to falling): the
                    // exact Jacobian needs no perturbation
                    _ => return super::monodromy::monodromy(map, z, k),
                };
                for r in 0..n {
                    j[(r, c)] = (fp[r] - fm[r]) / (2.0 * h);
                }
            }
        }
        JacobianMethod::Variational => return super::monodromy::monodromy(map, z, k),
        JacobianMethod::ThesisForward => {
            let (f0, _) = map.iterate(z, k)?;
            for c in 0..n {
                let h = if c == 1 { 0.01f64.to_radians() } else { 0.01 };
                let mut zp = z.to_vec();
                zp[c] += h;
                let (fp, _) = map.iterate(&zp, k)?;
                for r in 0..n {
                    j[(r, c)] = (fp[r] - f0[r]) / h;
                }
            }
        }
    }
    Ok(j)
}

/// Eigenvalues of a real square matrix via its real Schur form.
pub fn multipliers(j: &DMatrix<f64>) -> Vec<Multiplier> {
    if j.iter().any(|v| !v.is_finite()) {
        return vec![];
    }
    let Some(schur) = nalgebra::linalg::Schur::try_new(j.clone(), 1e-14, 10_000) else {
        return vec![];
    };
    let mut out: Vec<Multiplier> = schur
        .complex_eigenvalues()
        .iter()
        .map(|c| Multiplier {
            re: c.re,
            im: c.im,
            modulus: c.norm(),
        })
        .collect();
    out.sort_by(|a, b| b.modulus.total_cmp(&a.modulus).then(b.im.total_cmp(&a.im)));
    out
}

/// One damped least-squares (minimum-norm) Newton step for `F(z) = 0` with
/// Jacobian `a = J − I`.
fn lsq_step(a: &DMatrix<f64>, f: &[f64]) -> Option<Vec<f64>> {
    let n = f.len();
    let svd = nalgebra::linalg::SVD::try_new(a.clone(), true, true, 1e-15, 10_000)?;
    let (u, vt) = (svd.u.as_ref()?, svd.v_t.as_ref()?);
    let smax = svd.singular_values.iter().fold(0.0f64, |m, s| m.max(*s));
    let lambda = 1e-8 * smax;
    let mut dz = vec![0.0; n];
    for i in 0..svd.singular_values.len() {
        let s = svd.singular_values[i];
        let w = s / (s * s + lambda * lambda);
        if !w.is_finite() {
            continue;
        }
        let mut utf = 0.0;
        for r in 0..n {
            utf += u[(r, i)] * f[r];
        }
        for c in 0..n {
            dz[c] -= w * utf * vt[(i, c)];
        }
    }
    dz.iter().all(|v| v.is_finite()).then_some(dz)
}

/// The smallest period `k ≤ max` for which the settled state nearly repeats.
fn detect_period(history: &[Vec<f64>], max: u32) -> u32 {
    let n = history.len();
    if n < 2 {
        return 1;
    }
    let last = &history[n - 1];
    let d1 = norm_inf(&diff(last, &history[n - 2]));
    let scale = norm_inf(last).max(1.0);
    if d1 < 1e-4 * scale {
        return 1;
    }
    for k in 2..=max as usize {
        if n > k && norm_inf(&diff(last, &history[n - 1 - k])) < 0.05 * d1 {
            return k as u32;
        }
    }
    1
}

/// Newton on `Pᵏ(z) − z` from `z0`. Returns `(z, |F|, iterations)` or the failure.
pub fn newton(
    map: &ReturnMap,
    z0: &[f64],
    k: u32,
    opts: &FixedPointOptions,
) -> Result<(Vec<f64>, f64, u32), MapError> {
    let mut z = z0.to_vec();
    let mut f = residual(map, &z, k)?;
    let mut fn_ = norm_inf(&f);
    let mut it = 0;
    while fn_ > opts.tol && it < opts.max_newton {
        it += 1;
        let mut a = jacobian(map, &z, k, JacobianMethod::Central)?;
        for i in 0..z.len() {
            a[(i, i)] -= 1.0;
        }
        let Some(dz) = lsq_step(&a, &f) else { break };
        let mut alpha = 1.0;
        let mut improved = false;
        for _ in 0..12 {
            let zt: Vec<f64> = z.iter().zip(&dz).map(|(a, b)| a + alpha * b).collect();
            if map.admissible(&zt) {
                if let Ok(ft) = residual(map, &zt, k) {
                    let nt = norm_inf(&ft);
                    if nt < fn_ {
                        z = zt;
                        f = ft;
                        fn_ = nt;
                        improved = true;
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if !improved {
            break;
        }
    }
    Ok((z, fn_, it))
}

/// Settles from `z0`, detects the period, refines by Newton, and computes the
/// multipliers and the orbit's summary.
pub fn find_fixed_point(
    map: &ReturnMap,
    z0: &[f64],
    opts: &FixedPointOptions,
    progress: &dyn Progress,
) -> Result<FixedPoint, AnalysisError> {
    let mut z = z0[..map.dim()].to_vec();
    let mut history = vec![z.clone()];
    let mut settled = 0;
    for i in 0..opts.settle_strides {
        match map.apply(&z) {
            Ok(next) => {
                let d = norm_inf(&diff(&next, &z));
                z = next;
                history.push(z.clone());
                if history.len() > 2 * opts.max_period as usize + 2 {
                    history.remove(0);
                }
                settled = i + 1;
                if d < opts.settle_tol {
                    break;
                }
            }
            Err(MapError::Fell(f)) => return Ok(FixedPoint::failed(z, f, settled)),
        }
        if i.is_multiple_of(16) && !progress.report(0.5 * i as f64 / opts.settle_strides as f64) {
            return Err(AnalysisError::Stopped);
        }
    }
    let k = opts
        .period
        .unwrap_or_else(|| detect_period(&history, opts.max_period))
        .max(1);
    if !progress.report(0.5) {
        return Err(AnalysisError::Stopped);
    }
    let (z, res, it) = match newton(map, &z, k, opts) {
        Ok(v) => v,
        Err(MapError::Fell(f)) => return Ok(FixedPoint::failed(z, f, settled)),
    };
    if !progress.report(0.8) {
        return Err(AnalysisError::Stopped);
    }
    Ok(characterize(
        map,
        z,
        k,
        res,
        settled + it,
        opts.jacobian,
        opts.tol,
    ))
}

/// Multipliers, stability and summary at a (converged or not) point.
pub fn characterize(
    map: &ReturnMap,
    z: Vec<f64>,
    k: u32,
    residual: f64,
    iterations: u32,
    method: JacobianMethod,
    tol: f64,
) -> FixedPoint {
    let converged = residual <= tol;
    let mut orbit = Vec::with_capacity(k as usize);
    let mut zz = z.clone();
    for _ in 0..k {
        match map.iterate(&zz, 1) {
            Ok((next, rec)) => {
                orbit.push(rec);
                zz = next;
            }
            Err(MapError::Fell(f)) => return FixedPoint::failed(z, f, iterations),
        }
    }
    let (jac, mults) = match jacobian(map, &z, k, method) {
        Ok(j) => {
            let m = multipliers(&j);
            let rows = (0..j.nrows())
                .map(|r| (0..j.ncols()).map(|c| j[(r, c)]).collect())
                .collect();
            (rows, m)
        }
        Err(_) => (vec![], vec![]),
    };
    let max_modulus = mults.first().map_or(f64::NAN, |m| m.modulus);
    let stability = if map.params.conservative() {
        Stability::Neutral
    } else if max_modulus < 1.0 {
        Stability::Stable
    } else {
        Stability::Unstable
    };
    FixedPoint {
        converged,
        period: k,
        z,
        residual,
        iterations,
        jacobian: jac,
        multipliers: mults,
        max_modulus,
        stability,
        failure: None,
        summary: summarize(&orbit, map.params.single_mass()),
        orbit,
    }
}
