//! Branches of periodic gaits over one model parameter (thesis §5.3, §6.2,
//! Figures 5.3–5.7, 6.6–6.8).
//!
//! The thesis stepped the parameter and re-solved (natural continuation), which
//! cannot pass a fold. Here: pseudo-arclength continuation (Keller) on
//! `G(z, μ) = P(z; μ) − z = 0` in the scaled unknowns `u = (z, μ/Δμ)`: an Euler
//! predictor along the tangent (the null vector of `[G_z  G_μ]`, from its SVD),
//! a chord-Newton corrector on `[G; tᵀ(u − u_pred)] = 0`, and step-size control.
//! Folds show as a sign change of the tangent's `μ` component (a real multiplier
//! through +1); period doubling as a sign change of `det(P_z + I)` (a real
//! multiplier through −1); either is then located between the two points by
//! the integrator's bracketed root finder on the arclength (each trial point
//! corrected onto the branch),
//! not reported at the point after it. Where a branch ends (no gait, no convergence) the
//! parameter range is scanned on in natural steps for the next branch; every
//! scanned value without a gait is reported with its reason. The work is
//! bounded: it always terminates.
//!
//! Period-k gaits are followed the same way on `Pᵏ(z) − z` (`period`), their
//! multipliers those of `Pᵏ`: a period-1 gait is a fixed point of `Pᵏ` too, so a
//! period-k continuation starts where the period-k gait is the one found.

use super::fixed_point::{find_fixed_point, multipliers, FixedPointOptions, Multiplier};
use super::return_map::{MapError, ReturnMap};
use super::{AnalysisError, Progress, Silent};
use crate::integrate::bracketed_root;
use crate::model::{ParamError, Params, SimOptions, Touchdown};
use nalgebra::DMatrix;

/// Settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ContinuationOptions {
    /// The model field (API name, e.g. `suspension_stiffness`).
    pub parameter: String,
    pub start: f64,
    pub stop: f64,
    /// Nominal parameter step (the predictor moves about this far when the
    /// branch is flat); also the scan step between branches.
    pub step: f64,
    /// Corrector tolerance on `|G|∞`.
    pub tol: f64,
    /// Most points in all.
    pub max_points: usize,
    /// The initial guess is a gait to follow as it is (a seed): Newton from it
    /// without settling first (settling would leave an unstable gait), and only
    /// its own branch is followed.
    pub from_seed: bool,
    /// Strides per period of the gaits followed (1–16): the branch is of
    /// fixed points of `Pᵖᵉʳⁱᵒᵈ`.
    pub period: u32,
}

/// A point on a branch.
#[derive(Clone, Debug, PartialEq)]
pub struct BranchPoint {
    pub value: f64,
    pub z: Vec<f64>,
    pub multipliers: Vec<Multiplier>,
    pub max_modulus: f64,
    pub stable: bool,
}

/// A special point.
#[derive(Clone, Debug, PartialEq)]
pub struct Bifurcation {
    pub value: f64,
    pub z: Vec<f64>,
    /// Index of the branch.
    pub branch: usize,
}

/// A scanned value without a gait, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Gap {
    pub value: f64,
    /// `fell:<reason>`, `no_convergence` or `invalid_parameter`.
    pub reason: String,
}

/// The answer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Continuation {
    pub branches: Vec<Vec<BranchPoint>>,
    pub folds: Vec<Bifurcation>,
    pub period_doublings: Vec<Bifurcation>,
    pub gaps: Vec<Gap>,
}

struct Ctx<'a> {
    base: Params,
    opts: SimOptions,
    c: &'a ContinuationOptions,
    scale: f64,
}

enum Fail {
    Map(MapError),
    Param(ParamError),
}

impl Ctx<'_> {
    fn map_at(&self, mu: f64) -> Result<ReturnMap, Fail> {
        let p = self.base.with(&self.c.parameter, mu).map_err(Fail::Param)?;
        Ok(ReturnMap::new(p, self.opts))
    }
    /// `G(u)` with `u = (z, μ/scale)`.
    fn g(&self, u: &[f64]) -> Result<Vec<f64>, Fail> {
        let n = u.len() - 1;
        let map = self.map_at(u[n] * self.scale)?;
        if !map.admissible(&u[..n]) {
            return Err(Fail::Param(ParamError::new(
                "initial",
                "left the admissible section",
            )));
        }
        let (pz, _) = map.iterate(&u[..n], self.c.period).map_err(Fail::Map)?;
        Ok(pz.iter().zip(&u[..n]).map(|(a, b)| a - b).collect())
    }
    /// `[G_z  G_μ]` by forward differences, with `G(u)` given.
    fn jac(&self, u: &[f64], g0: &[f64]) -> Result<DMatrix<f64>, Fail> {
        let n = g0.len();
        let mut j = DMatrix::zeros(n, n + 1);
        let h0 = self.opts.integrator.rtol.sqrt();
        for c in 0..=n {
            let h = h0 * u[c].abs().max(1.0);
            let mut up = u.to_vec();
            up[c] += h;
            let gp = self.g(&up)?;
            for r in 0..n {
                j[(r, c)] = (gp[r] - g0[r]) / h;
            }
        }
        Ok(j)
    }

    /// The corrector: chord Newton with the Jacobian at the predictor `up` on
    /// `[G(x); tᵀ(x − up)] = 0`. The corrected point and `G` there, or why not
    /// (`None`: no convergence).
    fn correct(&self, up: &[f64], t: &[f64]) -> Result<(Vec<f64>, Vec<f64>), Option<Fail>> {
        let n = up.len() - 1;
        let mut x = up.to_vec();
        let mut g = self.g(&x).map_err(Some)?;
        let jj = self.jac(&x, &g).map_err(Some)?;
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n + 1)).copy_from(&jj);
        for c2 in 0..=n {
            a[(n, c2)] = t[c2];
        }
        for _ in 0..10 {
            let mut rhs: Vec<f64> = g.iter().map(|v| -v).collect();
            let arc: f64 = t
                .iter()
                .zip(x.iter().zip(up))
                .map(|(ti, (xi, pi))| ti * (xi - pi))
                .sum();
            rhs.push(-arc);
            let Some(dx) = solve(&a, &rhs) else { break };
            x.iter_mut().zip(&dx).for_each(|(xi, d)| *xi += d);
            g = self.g(&x).map_err(Some)?;
            let gn = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let dn = dx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if gn < self.c.tol || (gn < 100.0 * self.c.tol && dn < 1e-12) {
                return Ok((x, g));
            }
        }
        Err(None)
    }

    /// Locates a bifurcation between the branch point `u` (tangent `t`) and the
    /// next one, at arclength `ds` along `t`, where `test` changes sign (`f0` at
    /// `u`, `f1` at the next point): the integrator's bracketed root finder
    /// ([`bracketed_root`]) on the arclength `s ∈ (0, ds)`, each trial point
    /// `u + s t` corrected onto the branch, until the bracket is shorter than
    /// `LOCATE_TOL · ds` or after `LOCATE_ITER` trials. `test` gets the trial
    /// point's `[G_z G_μ]` and its tangent (oriented along `t`). The corrected
    /// point with the smallest `|test|`; `None` if no trial point could be
    /// corrected (a failed trial ends the search).
    fn locate(
        &self,
        u: &[f64],
        t: &[f64],
        ds: f64,
        f0: f64,
        f1: f64,
        test: impl Fn(&DMatrix<f64>, &[f64]) -> f64,
    ) -> Option<Vec<f64>> {
        let mut best: Option<(f64, Vec<f64>)> = None;
        let trial = |s: f64| -> Option<(f64, Vec<f64>)> {
            let up: Vec<f64> = u.iter().zip(t).map(|(ui, ti)| ui + s * ti).collect();
            let (x, g) = self.correct(&up, t).ok()?;
            let j = self.jac(&x, &g).ok()?;
            let mut tn = null_vector(&j)?;
            if tn.iter().zip(t).map(|(p, q)| p * q).sum::<f64>() < 0.0 {
                tn.iter_mut().for_each(|v| *v = -*v);
            }
            Some((test(&j, &tn), x))
        };
        bracketed_root(0.0, ds, f0, f1, LOCATE_TOL * ds.abs(), LOCATE_ITER, |s| {
            match trial(s) {
                Some((fs, x)) if fs.is_finite() => {
                    if best.as_ref().is_none_or(|(fbest, _)| fs.abs() < *fbest) {
                        best = Some((fs.abs(), x));
                    }
                    fs
                }
                // not finite: the root finder stops there
                _ => f64::NAN,
            }
        });
        best.map(|(_, x)| x)
    }
}

/// Trials at most when locating a fold or period doubling between two points.
const LOCATE_ITER: usize = 12;
/// A located bifurcation's arclength bracket, relative to the step it lies in
/// (1e-4 of a step of a few parameter units: the value to ~1e-4 of a unit).
const LOCATE_TOL: f64 = 1e-4;

/// Unit null vector of an `n × (n+1)` matrix.
fn null_vector(j: &DMatrix<f64>) -> Option<Vec<f64>> {
    let n = j.nrows();
    let mut sq = DMatrix::zeros(n + 1, n + 1);
    sq.view_mut((0, 0), (n, n + 1)).copy_from(j);
    let svd = nalgebra::linalg::SVD::try_new(sq, false, true, 1e-15, 10_000)?;
    let vt = svd.v_t?;
    let (imin, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let v: Vec<f64> = (0..=n).map(|c| vt[(imin, c)]).collect();
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    (norm > 0.0 && norm.is_finite()).then(|| v.iter().map(|x| x / norm).collect())
}

fn solve(a: &DMatrix<f64>, b: &[f64]) -> Option<Vec<f64>> {
    let lu = a.clone().lu();
    let x = lu.solve(&nalgebra::DVector::from_column_slice(b))?;
    x.iter()
        .all(|v| v.is_finite())
        .then(|| x.iter().copied().collect())
}

fn reason(f: &Fail) -> String {
    match f {
        Fail::Map(MapError::Fell(f)) => format!("fell:{}", f.reason.code()),
        Fail::Param(e) => format!("invalid_parameter:{}", e.field),
    }
}

fn point(ctx: &Ctx, u: &[f64], j: &DMatrix<f64>) -> BranchPoint {
    let n = u.len() - 1;
    let mut pz = j.view((0, 0), (n, n)).into_owned();
    for i in 0..n {
        pz[(i, i)] += 1.0;
    }
    let m = multipliers(&pz);
    let max_modulus = m.first().map_or(f64::NAN, |x| x.modulus);
    BranchPoint {
        value: u[n] * ctx.scale,
        z: u[..n].to_vec(),
        stable: max_modulus < 1.0,
        max_modulus,
        multipliers: m,
    }
}

fn det_plus_identity(j: &DMatrix<f64>) -> f64 {
    let n = j.nrows();
    let mut a = j.view((0, 0), (n, n)).into_owned();
    for i in 0..n {
        a[(i, i)] += 2.0; // (P_z − I) + 2I = P_z + I
    }
    a.determinant()
}

/// Follows the gaits of `base` over `c.parameter` from `c.start` to `c.stop`.
/// Each new branch is sought from the last gait found and, failing that, from
/// the touchdown `initial` (resolved for the parameter value at hand).
pub fn continue_branches(
    base: &Params,
    opts: SimOptions,
    initial: &Touchdown,
    c: &ContinuationOptions,
    progress: &dyn Progress,
) -> Result<Continuation, AnalysisError> {
    let span = c.stop - c.start;
    let dir = if span >= 0.0 { 1.0 } else { -1.0 };
    let scale = span.abs().max(c.step.abs()).max(1e-12);
    let ctx = Ctx {
        base: *base,
        opts,
        c,
        scale,
    };
    let step = c.step.abs().max(scale * 1e-6) * dir;
    let ds_nom = step.abs() / scale;
    let (ds_min, ds_max) = (ds_nom / 64.0, ds_nom * 4.0);
    let lo = c.start.min(c.stop);
    let hi = c.start.max(c.stop);
    // finite first: near the largest doubles `mu + step` overflows to infinity,
    // and so may `hi + 1e-9 · scale`, which infinity would then be "inside"
    let inside = |mu: f64| mu.is_finite() && mu >= lo - 1e-9 * scale && mu <= hi + 1e-9 * scale;
    let fp_opts = FixedPointOptions {
        tol: c.tol,
        settle_strides: if c.from_seed {
            0
        } else {
            FixedPointOptions::default().settle_strides
        },
        ..FixedPointOptions::default()
    };

    let mut out = Continuation::default();
    let mut total = 0usize;
    let mut guess: Option<Vec<f64>> = None;
    let mut mu_scan = c.start;
    // furthest parameter reached in the direction of `stop`
    let mut furthest = c.start;

    'scan: while inside(mu_scan) && total < c.max_points {
        if !progress.report(((furthest - c.start) / span).clamp(0.0, 1.0)) {
            return Err(AnalysisError::Stopped);
        }
        // ---- find a gait at mu_scan to start a branch
        let start_map = match ctx.map_at(mu_scan) {
            Ok(m) => m,
            Err(f) => {
                out.gaps.push(Gap {
                    value: mu_scan,
                    reason: reason(&f),
                });
                total += 1;
                mu_scan += step;
                continue;
            }
        };
        let z_init = initial.resolve(&start_map.params);
        let one = FixedPointOptions {
            period: Some(c.period.max(1)),
            ..fp_opts
        };
        let mut fp = find_fixed_point(
            &start_map,
            guess.as_deref().unwrap_or(&z_init),
            &one,
            &Silent,
        )?;
        if !fp.converged && guess.is_some() {
            fp = find_fixed_point(&start_map, &z_init, &one, &Silent)?;
        }
        if !fp.converged {
            let why = fp.failure.map_or("no_convergence".to_string(), |f| {
                format!("fell:{}", f.reason.code())
            });
            out.gaps.push(Gap {
                value: mu_scan,
                reason: why,
            });
            total += 1;
            furthest = if dir > 0.0 {
                furthest.max(mu_scan)
            } else {
                furthest.min(mu_scan)
            };
            mu_scan += step;
            continue;
        }
        guess = Some(fp.z.clone());
        let n = fp.z.len();
        let mut u: Vec<f64> = fp.z.clone();
        u.push(mu_scan / scale);
        let g0 = match ctx.g(&u) {
            Ok(g) => g,
            Err(f) => {
                out.gaps.push(Gap {
                    value: mu_scan,
                    reason: reason(&f),
                });
                mu_scan += step;
                continue;
            }
        };
        let Ok(j) = ctx.jac(&u, &g0) else {
            out.gaps.push(Gap {
                value: mu_scan,
                reason: "no_convergence".into(),
            });
            mu_scan += step;
            continue;
        };
        let Some(mut t) = null_vector(&j) else {
            mu_scan += step;
            continue;
        };
        if t[n] * dir < 0.0 {
            t.iter_mut().for_each(|x| *x = -*x);
        }
        furthest = if dir > 0.0 {
            furthest.max(mu_scan)
        } else {
            furthest.min(mu_scan)
        };
        let branch_idx = out.branches.len();
        let mut branch = vec![point(&ctx, &u, &j)];
        let mut det_pd = det_plus_identity(&j);
        let mut ds = ds_nom;
        total += 1;

        // ---- follow the branch
        loop {
            if total >= c.max_points {
                break 'scan;
            }
            if !progress.report(((furthest - c.start) / span).clamp(0.0, 1.0)) {
                return Err(AnalysisError::Stopped);
            }
            let up: Vec<f64> = u.iter().zip(&t).map(|(a, b)| a + ds * b).collect();
            let (x, ok, fail) = match ctx.correct(&up, &t) {
                Ok((x, g)) => (x, Some(g), None),
                Err(f) => (up.clone(), None, f),
            };
            let Some(gx) = ok else {
                ds *= 0.5;
                if ds < ds_min {
                    // the branch ends here
                    let why = fail.as_ref().map_or("no_convergence".to_string(), reason);
                    let mu_end = (u[n] + ds_nom * t[n]) * scale;
                    // where the next point would have been, or (should that
                    // overflow) the last point's value: a gap carries a number
                    let mu_end = if mu_end.is_finite() {
                        mu_end
                    } else {
                        u[n] * scale
                    };
                    out.gaps.push(Gap {
                        value: mu_end,
                        reason: why,
                    });
                    break;
                }
                continue;
            };
            let Ok(jn) = ctx.jac(&x, &gx) else {
                ds *= 0.5;
                if ds < ds_min {
                    break;
                }
                continue;
            };
            let Some(mut tn) = null_vector(&jn) else {
                break;
            };
            if tn.iter().zip(&t).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                tn.iter_mut().for_each(|v| *v = -*v);
            }
            let mu = x[n] * scale;
            if !inside(mu) {
                if (mu - c.stop) * dir > 0.0 {
                    // past the end of the range: done
                    out.branches.push(branch);
                    return Ok(out);
                }
                // turned back past the start (after a fold): scan on beyond it
                break;
            }
            let pt = point(&ctx, &x, &jn);
            // a bifurcation between u and x, located on the branch (else
            // reported at x)
            let located = |found: Option<Vec<f64>>| {
                let (value, z) =
                    found.map_or((mu, pt.z.clone()), |xb| (xb[n] * scale, xb[..n].to_vec()));
                Bifurcation {
                    value,
                    z,
                    branch: branch_idx,
                }
            };
            if tn[n] * t[n] < 0.0 {
                // the tangent's μ component (oriented along t) through zero
                let found = ctx.locate(&u, &t, ds, t[n], tn[n], |_, tt| tt[n]);
                out.folds.push(located(found));
            }
            let dpd = det_plus_identity(&jn);
            if dpd * det_pd < 0.0 {
                let found = ctx.locate(&u, &t, ds, det_pd, dpd, |j, _| det_plus_identity(j));
                out.period_doublings.push(located(found));
            }
            det_pd = dpd;
            furthest = if dir > 0.0 {
                furthest.max(mu)
            } else {
                furthest.min(mu)
            };
            branch.push(pt);
            total += 1;
            u = x;
            t = tn;
            ds = (ds * 1.5).min(ds_max);
        }
        if let Some(last) = branch.last() {
            guess = Some(last.z.clone());
        }
        out.branches.push(branch);
        if c.from_seed {
            break;
        }
        // scan on beyond the furthest point reached
        mu_scan = furthest + step;
    }
    Ok(out)
}

/// A gait to continue besides the one found from the start: the parameter value
/// and a touchdown near the gait there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seed {
    pub value: f64,
    pub touchdown: Touchdown,
}

/// Scales a part's progress into its share of the whole.
struct Share<'a> {
    inner: &'a dyn Progress,
    index: usize,
    parts: usize,
}

impl Progress for Share<'_> {
    fn report(&self, f: f64) -> bool {
        self.inner
            .report((self.index as f64 + f.clamp(0.0, 1.0)) / self.parts as f64)
    }
}

/// [`continue_branches`] from `initial`, then the branch through each seed,
/// followed from the seed's value toward `stop` and toward `start` (Newton from
/// the seed without settling, so unstable gaits can be followed). Branches,
/// folds and period doublings of the seeds come after those from the start;
/// `seed_of[b]` says which seed branch `b` came from (`None`: the start).
pub fn continue_with_seeds(
    base: &Params,
    opts: SimOptions,
    initial: &Touchdown,
    seeds: &[Seed],
    c: &ContinuationOptions,
    progress: &dyn Progress,
) -> Result<(Continuation, Vec<Option<usize>>), AnalysisError> {
    let parts = 1 + 2 * seeds.len();
    let share = |index| Share {
        inner: progress,
        index,
        parts,
    };
    let mut out = continue_branches(base, opts, initial, c, &share(0))?;
    let mut seed_of = vec![None; out.branches.len()];
    for (k, seed) in seeds.iter().enumerate() {
        for (j, stop) in [c.stop, c.start].into_iter().enumerate() {
            if seed.value == stop {
                continue;
            }
            let cc = ContinuationOptions {
                start: seed.value,
                stop,
                from_seed: true,
                ..c.clone()
            };
            let r = continue_branches(base, opts, &seed.touchdown, &cc, &share(1 + 2 * k + j))?;
            let offset = out.branches.len();
            seed_of.extend(std::iter::repeat_n(Some(k), r.branches.len()));
            out.branches.extend(r.branches);
            out.folds.extend(r.folds.into_iter().map(|mut b| {
                b.branch += offset;
                b
            }));
            out.period_doublings
                .extend(r.period_doublings.into_iter().map(|mut b| {
                    b.branch += offset;
                    b
                }));
            out.gaps.extend(r.gaps);
        }
    }
    Ok((out, seed_of))
}
