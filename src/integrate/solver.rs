// Index loops mirror the tableau formulas (Σ_j a_sj k_j[i]) and let the compiler
// unroll over the const dimensions; iterator chains would obscure them.
#![allow(clippy::needless_range_loop)]

use super::tableau::*;
use super::OdeSystem;

/// Which embedded pair to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Dormand–Prince 5(4), 7 stages (FSAL), 4th-order dense output.
    Dopri5,
    /// Dormand–Prince 8(5,3), 12 stages (FSAL), 7th-order dense output (3 extra
    /// stages, computed only when the dense output is asked for).
    #[default]
    Dop853,
}

impl Method {
    /// The order used in the step-size exponent.
    fn order(self) -> i32 {
        match self {
            Method::Dopri5 => 5,
            Method::Dop853 => 8,
        }
    }
}

/// Integrator settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// The embedded pair.
    pub method: Method,
    /// Relative tolerance (dimensionless), > 0.
    pub rtol: f64,
    /// Absolute tolerance (units of the state), > 0.
    pub atol: f64,
    /// Largest step (s).
    pub h_max: f64,
    /// Hard cap on attempted steps in one `step` call (guards a stalled solve).
    pub max_attempts: u32,
    /// How many leading components enter the error norm (and the starting-step
    /// estimate); the rest — quadratures that do not feed back into the dynamics —
    /// are carried along uncontrolled, as CVODES does with `errconQ = false`.
    /// `usize::MAX`: all.
    pub controlled: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Dop853,
            rtol: 1e-9,
            atol: 1e-12,
            h_max: f64::INFINITY,
            max_attempts: 10_000,
            controlled: usize::MAX,
        }
    }
}

/// Why a step could not be taken. The hybrid model turns these into outcomes.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// The step size fell below what `t` can resolve.
    #[error("step size {h:e} too small at t = {t}")]
    StepTooSmall { t: f64, h: f64 },
    /// The state or its derivative became NaN or infinite and no smaller step helped.
    #[error("non-finite state at t = {t}")]
    NonFinite { t: f64 },
    /// Too many rejected attempts in one step.
    #[error("too many rejected steps at t = {t}")]
    TooManyRejections { t: f64 },
}

/// Counters, for tests and benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    pub rhs_evals: u64,
    pub accepted: u64,
    pub rejected: u64,
}

/// Crossing direction of an event function `g`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// `g` goes from negative to non-negative.
    Rising,
    /// `g` goes from positive to non-positive.
    Falling,
    /// Either.
    Either,
}

impl Direction {
    /// Whether `g` crossed zero in this direction between `g0` (step start) and `g1`
    /// (step end). A start exactly at zero does not count: the event happened there
    /// already (or the phase just started on it).
    pub fn crossed(self, g0: f64, g1: f64) -> bool {
        match self {
            Direction::Rising => g0 < 0.0 && g1 >= 0.0,
            Direction::Falling => g0 > 0.0 && g1 <= 0.0,
            Direction::Either => (g0 < 0.0 && g1 >= 0.0) || (g0 > 0.0 && g1 <= 0.0),
        }
    }
}

// Hairer's controller constants.
const SAFE: f64 = 0.9;
const DP5_BETA: f64 = 0.04;
const DP5_FAC_MIN: f64 = 0.2;
const DP5_FAC_MAX: f64 = 10.0;
const DP8_BETA: f64 = 0.0;
const DP8_FAC_MIN: f64 = 0.333;
const DP8_FAC_MAX: f64 = 6.0;
/// Root-finding iterations at most: the bracket halves at least every
/// `ROOT_BISECT_AFTER + 1` iterations, so 300 are 75 halvings — machine
/// precision (52) from any bracket within a step, with room.
const ROOT_MAX_ITER: usize = 300;
/// Regula falsi iterations without the bracket halving before a bisection step.
const ROOT_BISECT_AFTER: u32 = 3;

/// DOP853 stages `s…` from the step start `(t0, base)` with step `h`: each
/// `kₛ = f(t0 + cₛh, base + h Σⱼ aₛⱼ kⱼ)` into `k[s]`, using `ys` as scratch. One
/// expansion per stage, so that each row of the tableau is a constant where it is
/// used: its zero weights and the loop over it vanish at compile time (a loop
/// over the stages would read the row at run time).
macro_rules! dp8_stages {
    ($sys:expr, $k:expr, $ys:ident, $base:expr, $t0:expr, $h:expr; $($s:literal)*) => {$(
        combine(&mut $ys, $base, $h, &DP8_A[$s], &$k);
        let mut ks = [0.0; N];
        $sys.rhs($t0 + DP8_C[$s] * $h, &$ys, &mut ks);
        $k[$s] = ks;
    )*};
}

/// An adaptive embedded Runge–Kutta solver with dense output over its last step.
#[derive(Clone, Debug)]
pub struct Solver<const N: usize> {
    opts: Options,
    t: f64,
    y: [f64; N],
    f: [f64; N],
    h: f64,
    facold: f64,
    // the last accepted step [t0, t0 + h_last]
    t0: f64,
    y0: [f64; N],
    h_last: f64,
    k: [[f64; N]; 16],
    dense: [[f64; N]; 7],
    dense_ready: bool,
    stats: Stats,
}

impl<const N: usize> Solver<N> {
    /// Starts at `(t, y)`, choosing the first step by Hairer's `hinit`.
    pub fn new<S: OdeSystem<N>>(sys: &S, opts: Options, t: f64, y: [f64; N]) -> Self {
        let mut s = Solver {
            opts,
            t,
            y,
            f: [0.0; N],
            h: 0.0,
            facold: 1e-4,
            t0: t,
            y0: y,
            h_last: 0.0,
            k: [[0.0; N]; 16],
            dense: [[0.0; N]; 7],
            dense_ready: false,
            stats: Stats::default(),
        };
        s.restart(sys, t, y);
        s
    }

    /// Restarts from `(t, y)` (after an event, possibly with another right-hand
    /// side). The step size is chosen afresh by `hinit`, so the continuation does
    /// not depend on how the previous phase ended.
    pub fn restart<S: OdeSystem<N>>(&mut self, sys: &S, t: f64, y: [f64; N]) {
        self.t = t;
        self.y = y;
        sys.rhs(t, &self.y, &mut self.f);
        self.stats.rhs_evals += 1;
        self.t0 = t;
        self.y0 = y;
        self.h_last = 0.0;
        self.facold = 1e-4;
        self.dense_ready = false;
        self.h = self.initial_step(sys);
    }

    /// Current time.
    pub fn t(&self) -> f64 {
        self.t
    }
    /// Current state.
    pub fn y(&self) -> &[f64; N] {
        &self.y
    }
    /// `f(t, y)` at the current point.
    pub fn dy(&self) -> &[f64; N] {
        &self.f
    }
    /// Start of the last accepted step.
    pub fn t_prev(&self) -> f64 {
        self.t0
    }
    /// State at the start of the last accepted step.
    pub fn y_prev(&self) -> &[f64; N] {
        &self.y0
    }
    /// The step size the controller proposes next.
    pub fn next_step_size(&self) -> f64 {
        self.h
    }
    /// Counters.
    pub fn stats(&self) -> Stats {
        self.stats
    }
    /// The settings.
    pub fn options(&self) -> &Options {
        &self.opts
    }

    fn sk(&self, a: f64, b: f64) -> f64 {
        self.opts.atol + self.opts.rtol * a.abs().max(b.abs())
    }

    /// Hairer's starting step (HINIT in dopri5.f / dop853.f).
    fn initial_step<S: OdeSystem<N>>(&mut self, sys: &S) -> f64 {
        let mut dnf = 0.0;
        let mut dny = 0.0;
        let nc = self.opts.controlled.min(N);
        for i in 0..nc {
            let sk = self.opts.atol + self.opts.rtol * self.y[i].abs();
            dnf += (self.f[i] / sk).powi(2);
            dny += (self.y[i] / sk).powi(2);
        }
        let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
            1e-6
        } else {
            (dny / dnf).sqrt() * 0.01
        };
        h = h.min(self.opts.h_max);
        let mut y1 = [0.0; N];
        for i in 0..N {
            y1[i] = self.y[i] + h * self.f[i];
        }
        let mut f1 = [0.0; N];
        sys.rhs(self.t + h, &y1, &mut f1);
        self.stats.rhs_evals += 1;
        let mut der2 = 0.0;
        for i in 0..nc {
            let sk = self.opts.atol + self.opts.rtol * self.y[i].abs();
            der2 += ((f1[i] - self.f[i]) / sk).powi(2);
        }
        let der2 = der2.sqrt() / h;
        let der12 = der2.abs().max(dnf.sqrt());
        let h1 = if der12 <= 1e-15 {
            (h * 1e-3).max(1e-6)
        } else {
            (0.01 / der12).powf(1.0 / self.opts.method.order() as f64)
        };
        let h = (100.0 * h).min(h1).min(self.opts.h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6
        }
    }

    /// Takes one accepted step (retrying with smaller steps on rejection).
    pub fn step<S: OdeSystem<N>>(&mut self, sys: &S) -> Result<(), IntegrateError> {
        let (beta, fac_min, fac_max) = match self.opts.method {
            Method::Dopri5 => (DP5_BETA, DP5_FAC_MIN, DP5_FAC_MAX),
            Method::Dop853 => (DP8_BETA, DP8_FAC_MIN, DP8_FAC_MAX),
        };
        let expo = 1.0 / self.opts.method.order() as f64 - beta * 0.75;
        let mut rejected_before = false;
        let mut y_new = [0.0; N];
        for _ in 0..self.opts.max_attempts {
            let h = self.h.min(self.opts.h_max);
            if h.is_nan() || h <= 0.0 || self.t + h == self.t || h < 1e-14 * self.t.abs().max(1.0) {
                return Err(IntegrateError::StepTooSmall { t: self.t, h });
            }
            let err = match self.opts.method {
                Method::Dopri5 => self.attempt_dp5(sys, h, &mut y_new),
                Method::Dop853 => self.attempt_dp8(sys, h, &mut y_new),
            };
            if err.is_finite() && err <= 1.0 {
                // accept
                let fac11 = error_power(err, expo);
                // β = 0 (DOP853): no step-size memory, facoldᵝ = 1
                let memory = if beta == 0.0 {
                    1.0
                } else {
                    self.facold.powf(beta)
                };
                let fac = (fac11 / memory / SAFE).clamp(1.0 / fac_max, 1.0 / fac_min);
                let mut h_new = h / fac;
                if rejected_before {
                    h_new = h_new.min(h);
                }
                self.facold = err.max(1e-4);
                self.t0 = self.t;
                self.y0 = self.y;
                self.h_last = h;
                self.t += h;
                self.y = y_new;
                self.f = match self.opts.method {
                    Method::Dopri5 => self.k[6],
                    Method::Dop853 => self.k[12],
                };
                self.dense_ready = false;
                self.h = h_new;
                self.stats.accepted += 1;
                return Ok(());
            }
            self.stats.rejected += 1;
            rejected_before = true;
            if err.is_finite() {
                let fac11 = error_power(err, expo);
                self.h = h / (fac11 / SAFE).min(1.0 / fac_min);
            } else {
                self.h = h * 0.1;
                if self.h < 1e-14 * self.t.abs().max(1.0) {
                    return Err(IntegrateError::NonFinite { t: self.t });
                }
            }
        }
        Err(IntegrateError::TooManyRejections { t: self.t })
    }

    fn attempt_dp5<S: OdeSystem<N>>(&mut self, sys: &S, h: f64, y_new: &mut [f64; N]) -> f64 {
        self.k[0] = self.f;
        let mut ys = [0.0; N];
        for s in 1..7 {
            combine(&mut ys, &self.y, h, &DP5_A[s][..s], &self.k);
            let mut ks = [0.0; N];
            sys.rhs(self.t + DP5_C[s] * h, &ys, &mut ks);
            self.k[s] = ks;
        }
        self.stats.rhs_evals += 6;
        // stage 6 was evaluated at y_new (FSAL): ys holds y_new
        *y_new = ys;
        let mut err = 0.0;
        let mut e = [0.0; N];
        combine(&mut e, &[0.0; N], 1.0, &DP5_E, &self.k);
        let nc = self.opts.controlled.min(N);
        for i in 0..nc {
            let sk = self.sk(self.y[i], y_new[i]);
            err += (h * e[i] / sk).powi(2);
        }
        let err = (err / nc as f64).sqrt();
        if y_new.iter().all(|v| v.is_finite()) {
            err
        } else {
            f64::NAN
        }
    }

    fn attempt_dp8<S: OdeSystem<N>>(&mut self, sys: &S, h: f64, y_new: &mut [f64; N]) -> f64 {
        self.k[0] = self.f;
        let mut ys = [0.0; N];
        dp8_stages!(sys, self.k, ys, &self.y, self.t, h; 1 2 3 4 5 6 7 8 9 10 11);
        combine(y_new, &self.y, h, &DP8_A[12], &self.k);
        let mut k12 = [0.0; N];
        sys.rhs(self.t + h, y_new, &mut k12);
        self.k[12] = k12;
        self.stats.rhs_evals += 12;
        let mut err5 = 0.0;
        let mut err3 = 0.0;
        let mut e3 = [0.0; N];
        let mut e5 = [0.0; N];
        combine(&mut e3, &[0.0; N], 1.0, &DP8_E3, &self.k);
        combine(&mut e5, &[0.0; N], 1.0, &DP8_E5, &self.k);
        let nc = self.opts.controlled.min(N);
        for i in 0..nc {
            let sk = self.sk(self.y[i], y_new[i]);
            err3 += (e3[i] / sk).powi(2);
            err5 += (e5[i] / sk).powi(2);
        }
        if !y_new.iter().all(|v| v.is_finite()) || !k12.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let mut deno = err5 + 0.01 * err3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        h.abs() * err5 * (1.0 / (nc as f64 * deno)).sqrt()
    }

    fn prepare_dense<S: OdeSystem<N>>(&mut self, sys: &S) {
        if self.dense_ready {
            return;
        }
        let h = self.h_last;
        let (y0, y1, f0, f1) = (self.y0, self.y, self.k[0], self.f);
        match self.opts.method {
            Method::Dopri5 => {
                let mut d4 = [0.0; N];
                combine(&mut d4, &[0.0; N], h, &DP5_D, &self.k);
                for i in 0..N {
                    let ydiff = y1[i] - y0[i];
                    let bspl = h * f0[i] - ydiff;
                    self.dense[0][i] = y0[i];
                    self.dense[1][i] = ydiff;
                    self.dense[2][i] = bspl;
                    self.dense[3][i] = ydiff - h * f1[i] - bspl;
                }
                self.dense[4] = d4;
            }
            Method::Dop853 => {
                let mut ys = [0.0; N];
                dp8_stages!(sys, self.k, ys, &y0, self.t0, h; 13 14 15);
                self.stats.rhs_evals += 3;
                for i in 0..N {
                    let dy = y1[i] - y0[i];
                    self.dense[0][i] = dy;
                    self.dense[1][i] = h * f0[i] - dy;
                    self.dense[2][i] = 2.0 * dy - h * (f1[i] + f0[i]);
                }
                macro_rules! coefficient {
                    ($($r:literal)*) => {$(
                        let mut d = [0.0; N];
                        combine(&mut d, &[0.0; N], h, &DP8_D[$r], &self.k);
                        self.dense[3 + $r] = d;
                    )*};
                }
                coefficient!(0 1 2 3);
            }
        }
        self.dense_ready = true;
    }

    /// The dense-output state at `t` within the last accepted step
    /// `[t_prev, t]` (extrapolates, less accurately, outside it).
    pub fn dense<S: OdeSystem<N>>(&mut self, sys: &S, t: f64) -> [f64; N] {
        if self.h_last == 0.0 || t == self.t {
            return self.y;
        }
        self.prepare_dense(sys);
        self.view().state(t)
    }

    /// The dense output of the last accepted step, prepared (for evaluating
    /// several times, or single components).
    pub fn dense_view<S: OdeSystem<N>>(&mut self, sys: &S) -> DenseView<'_, N> {
        if self.h_last != 0.0 {
            self.prepare_dense(sys);
        }
        self.view()
    }

    fn view(&self) -> DenseView<'_, N> {
        DenseView {
            method: self.opts.method,
            t0: self.t0,
            t1: self.t,
            h: self.h_last,
            y0: &self.y0,
            y1: &self.y,
            d: &self.dense,
        }
    }

    /// Locates a zero of `g(t, y(t))` inside the last step by regula falsi with
    /// the Anderson–Björck modification, safeguarded by bisection, on the dense
    /// output, given `g0 = g` at the step start and `g1` at its end,
    /// of opposite signs (or `g1 == 0`). Returns the time and the dense state there.
    /// `g` gets the interpolated state; it may evaluate the right-hand side.
    pub fn locate<S: OdeSystem<N>, G: FnMut(f64, &[f64; N]) -> f64>(
        &mut self,
        sys: &S,
        g0: f64,
        g1: f64,
        g: G,
    ) -> (f64, [f64; N]) {
        self.locate_within(sys, g0, g1, 0.0, g)
    }

    /// As [`Solver::locate`], stopping once the bracket is shorter than `t_tol`
    /// (s) or machine precision, whichever is larger. A loose `t_tol` suits
    /// extrema, whose value is insensitive to the time to first order.
    pub fn locate_within<S: OdeSystem<N>, G: FnMut(f64, &[f64; N]) -> f64>(
        &mut self,
        sys: &S,
        g0: f64,
        g1: f64,
        t_tol: f64,
        mut g: G,
    ) -> (f64, [f64; N]) {
        self.locate_by(sys, g0, g1, t_tol, |d, t| g(t, &d.state(t)))
    }

    /// As [`Solver::locate_within`], with `g` evaluating the dense output itself
    /// (`g(view, t)`): an event function of one component reads only that
    /// component ([`DenseView::component`]), an eighth of a full state.
    pub fn locate_by<S: OdeSystem<N>, G: FnMut(&DenseView<'_, N>, f64) -> f64>(
        &mut self,
        sys: &S,
        g0: f64,
        g1: f64,
        t_tol: f64,
        mut g: G,
    ) -> (f64, [f64; N]) {
        if g1 == 0.0 {
            return (self.t, self.y);
        }
        let (t0, t1) = (self.t0, self.t);
        let view = self.dense_view(sys);
        let t = bracketed_root(t0, t1, g0, g1, t_tol, ROOT_MAX_ITER, |c| g(&view, c));
        (t, view.state(t))
    }
}

/// A zero of `g` in the bracket `[a, b]` (`g(a) = ga`, `g(b) = gb` of opposite
/// signs, `gb ≠ 0`): regula falsi with the Anderson–Björck modification,
/// safeguarded by bisection whenever the bracket has not halved in
/// `ROOT_BISECT_AFTER` iterations (so the worst case stays that of bisection),
/// until the bracket is shorter than `t_tol` or 4 ulps of its ends, or after
/// `max_iter` evaluations. Returns the point where `g` was zero or not finite
/// (the caller's signal to stop), else the end of the bracket on the far side
/// of the root (where `g` has crossed). Shared by event location on the dense
/// output ([`Solver::locate_by`]) and the location of bifurcations along a
/// continuation branch.
#[inline]
pub fn bracketed_root(
    mut a: f64,
    mut b: f64,
    mut ga: f64,
    mut gb: f64,
    t_tol: f64,
    max_iter: usize,
    mut g: impl FnMut(f64) -> f64,
) -> f64 {
    let mut side = 0i8;
    // the bracket width when it last halved, and the iterations since
    let mut halved_at = (b - a).abs();
    let mut since_halved = 0;
    for _ in 0..max_iter {
        let width = (b - a).abs();
        let tol = (4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300)).max(t_tol);
        if width <= tol {
            break;
        }
        if width <= 0.5 * halved_at {
            halved_at = width;
            since_halved = 0;
        }
        let mut c = (a * gb - b * ga) / (gb - ga);
        // bisect when the secant leaves the bracket, or when the bracket has
        // not halved in ROOT_BISECT_AFTER iterations (the worst case stays
        // that of bisection)
        if !(c > a.min(b) && c < a.max(b)) || since_halved >= ROOT_BISECT_AFTER {
            c = 0.5 * (a + b);
            halved_at = width;
            since_halved = 0;
        } else {
            since_halved += 1;
        }
        let gc = g(c);
        if gc == 0.0 || !gc.is_finite() {
            return c;
        }
        if (gc > 0.0) == (gb > 0.0) {
            // c replaces b; a stays
            if side == 1 {
                ga *= anderson_bjorck(gc, gb);
            }
            b = c;
            gb = gc;
            side = 1;
        } else {
            if side == -1 {
                gb *= anderson_bjorck(gc, ga);
            }
            a = c;
            ga = gc;
            side = -1;
        }
    }
    // the end of the bracket on the far side of the root (g has crossed)
    b
}

/// `err^expo` for the step-size controller; DOP853's exponent is exactly 1/8,
/// taken as three square roots (a few instructions instead of a `pow` call; the
/// results differ by at most an ulp or two, which only nudges the next step size).
#[inline]
fn error_power(err: f64, expo: f64) -> f64 {
    if expo == 0.125 {
        err.sqrt().sqrt().sqrt()
    } else {
        err.powf(expo)
    }
}

/// Anderson & Björck's scaling of the value kept at the fixed end of the bracket
/// when the new point `gc` replaced `g_old` on the same side twice running:
/// `1 − gc/g_old`, or the Illinois ½ when that is not positive (Anderson &
/// Björck 1973, BIT 13; Galdino 2011's comparison of regula falsi variants).
#[inline]
fn anderson_bjorck(gc: f64, g_old: f64) -> f64 {
    let m = 1.0 - gc / g_old;
    if m > 0.0 {
        m
    } else {
        0.5
    }
}

/// The dense output of one accepted step `[t0, t1]`, ready to evaluate.
#[derive(Clone, Copy)]
pub struct DenseView<'a, const N: usize> {
    method: Method,
    t0: f64,
    t1: f64,
    h: f64,
    y0: &'a [f64; N],
    y1: &'a [f64; N],
    d: &'a [[f64; N]; 7],
}

impl<const N: usize> DenseView<'_, N> {
    /// The state at `t` (extrapolated, less accurately, outside the step).
    #[inline]
    pub fn state(&self, t: f64) -> [f64; N] {
        let mut out = *self.y1;
        if self.h == 0.0 || t == self.t1 {
            return out;
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.eval(t, i);
        }
        out
    }

    /// The state at `t` with only its first `n` components interpolated; the
    /// others are those of the step's end (for functions that read only the
    /// leading components, such as forces that ignore carried quadratures).
    #[inline]
    pub fn leading(&self, t: f64, n: usize) -> [f64; N] {
        let mut out = *self.y1;
        if self.h == 0.0 || t == self.t1 {
            return out;
        }
        for (i, o) in out.iter_mut().enumerate().take(n) {
            *o = self.eval(t, i);
        }
        out
    }

    /// Component `i` of the state at `t`.
    #[inline]
    pub fn component(&self, t: f64, i: usize) -> f64 {
        if self.h == 0.0 || t == self.t1 {
            return self.y1[i];
        }
        self.eval(t, i)
    }

    #[inline(always)]
    fn eval(&self, t: f64, i: usize) -> f64 {
        let x = (t - self.t0) / self.h;
        let x1 = 1.0 - x;
        let d = self.d;
        match self.method {
            Method::Dopri5 => {
                d[0][i] + x * (d[1][i] + x1 * (d[2][i] + x * (d[3][i] + x1 * d[4][i])))
            }
            Method::Dop853 => {
                let p = d[5][i] + x * d[6][i];
                let p = d[4][i] + x1 * p;
                let p = d[3][i] + x * p;
                let p = d[2][i] + x1 * p;
                let p = d[1][i] + x * p;
                let p = d[0][i] + x1 * p;
                self.y0[i] + x * p
            }
        }
    }
}

/// `out = base + h · Σⱼ wⱼ kⱼ`, skipping zero weights (at compile time where `w` is a
/// row of a constant tableau, see `attempt_dp8`); the inner loop runs over the
/// state (contiguous, fixed length) so it unrolls and vectorises.
#[inline(always)]
fn combine<const N: usize>(
    out: &mut [f64; N],
    base: &[f64; N],
    h: f64,
    w: &[f64],
    k: &[[f64; N]; 16],
) {
    let mut acc = [0.0; N];
    for (j, &wj) in w.iter().enumerate() {
        if wj != 0.0 {
            let kj = &k[j];
            for i in 0..N {
                acc[i] += wj * kj[i];
            }
        }
    }
    for i in 0..N {
        out[i] = base[i] + h * acc[i];
    }
}
