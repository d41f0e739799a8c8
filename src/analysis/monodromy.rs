//! The exact Jacobian of the return map: the variational equations integrated with
//! the state, joined by saltation matrices at lift-off and at the touchdown section.
//!
//! For one stride from the section point `z`:
//!
//! ```text
//! DP(z) = H · Π_td · Φ_flight · S_lo · Φ_stance · T
//! ```
//!
//! - `T = ∂s₀/∂z` embeds the section coordinates `[v, δ, y_u, ẏ_u]` into the state
//!   `s = [x, y, ẋ, ẏ, y_u, ẏ_u]` at touchdown (`ẋ = v cos δ`, `ẏ = −v sin δ`).
//! - `Φ` solves `Φ' = A(t) Φ`, `Φ(t₀) = I`, `A = ∂f/∂s` along the orbit; stance's `A`
//!   comes from forward-mode dual numbers over the stance forces (exact, no
//!   differencing), flight's is constant.
//! - `S_lo = I + (f⁺ − f⁻) ∇gᵀ / (∇g · f⁻)` at lift-off, `g` the vertical ground
//!   reaction (Eq. 3.11), `f⁻`, `f⁺` the stance and flight fields there (the state is
//!   continuous; the field jumps). Aizerman & Gantmacher (1958); Müller (1995).
//! - `Π_td = I − f ∇hᵀ / (∇h · f)`, `h = y − l₀ sin β`, projects the variation onto the
//!   touchdown section: the next touchdown comes earlier or later with the state.
//! - `H = ∂z/∂s` reads the section coordinates back (`v = |(ẋ, ẏ)|`, `δ = atan2(−ẏ, ẋ)`).
//!
//! A period-`k` orbit multiplies the strides' Jacobians. The W and Q quadratures do
//! not feed back into the dynamics and are left out of `Φ`.

use super::return_map::{MapError, ReturnMap};
use crate::integrate::{Direction, OdeSystem, Solver};
use crate::model::dynamics::{Dynamics, Phase, State, DIM, VX, VY, Y};
use crate::model::{Failure, FailureReason, HipTorque, Params, Simulation};
use nalgebra::{DMatrix, SMatrix, SVector};
use std::ops::{Add, Div, Mul, Sub};

/// Dimension of the variational state: `x, y, ẋ, ẏ, y_u, ẏ_u`.
const M: usize = 6;
/// The augmented system: the model state, then `Φ` row-major.
const N: usize = DIM + M * M;
/// Strides longer than this (s) count as a failed map evaluation.
const MAX_PHASE_TIME: f64 = 60.0;

type Mat6 = SMatrix<f64, M, M>;
type Vec6 = SVector<f64, M>;

/// A number with its gradient over `(x, y, ẋ, ẏ)`: forward-mode differentiation.
#[derive(Clone, Copy, Debug)]
struct Dual {
    v: f64,
    d: [f64; 4],
}

impl Dual {
    fn constant(v: f64) -> Self {
        Dual { v, d: [0.0; 4] }
    }
    fn var(v: f64, i: usize) -> Self {
        let mut d = [0.0; 4];
        d[i] = 1.0;
        Dual { v, d }
    }
    fn scale(self, k: f64) -> Self {
        Dual {
            v: self.v * k,
            d: self.d.map(|x| x * k),
        }
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        let k = 0.5 / r;
        Dual {
            v: r,
            d: self.d.map(|x| x * k),
        }
    }
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        let k = -r * r;
        Dual {
            v: r,
            d: self.d.map(|x| x * k),
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            d: std::array::from_fn(|i| self.d[i] + o.d[i]),
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            d: std::array::from_fn(|i| self.d[i] - o.d[i]),
        }
    }
}
// The product and quotient rules: clippy sees `+` in `Mul` and `*` in `Div`.
#[allow(clippy::suspicious_arithmetic_impl)]
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            d: std::array::from_fn(|i| self.d[i] * o.v + self.v * o.d[i]),
        }
    }
}
#[allow(clippy::suspicious_arithmetic_impl)]
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        self * o.recip()
    }
}

/// The stance forces as duals: `(ẍ·m, vertical GRF)` — the GRF is also the leg's
/// part of `ÿ·m` — the same expressions as
/// [`crate::model::dynamics::stance_forces`] (errata E2, E3).
fn stance_duals(p: &Params, foot_x: f64, s: &State) -> (Dual, Dual) {
    let x = Dual::var(s[0], 0);
    let y = Dual::var(s[Y], 1);
    let vx = Dual::var(s[VX], 2);
    let vy = Dual::var(s[VY], 3);
    let dx = x - Dual::constant(foot_x);
    let l = (dx * dx + y * y).sqrt();
    let inv_l = l.recip();
    let sin = y * inv_l;
    let cos = (dx * inv_l).scale(-1.0);
    let l_dot = (dx * vx + y * vy) * inv_l;
    let torque = match p.hip_torque {
        HipTorque::Constant { torque } => Dual::constant(torque),
        HipTorque::VelocityFeedback { gain, target_speed } => {
            (Dual::constant(target_speed) - vx).scale(gain)
        }
    };
    let f_torque = torque * inv_l;
    let f_leg =
        (Dual::constant(p.leg_length) - l).scale(p.leg_stiffness) - l_dot.scale(p.leg_damping);
    let fx = f_torque * sin - f_leg * cos;
    let grf = f_leg * sin + f_torque * cos;
    (fx, grf)
}

/// `A = ∂f/∂s` over `(x, y, ẋ, ẏ, y_u, ẏ_u)` at `s`.
fn field_jacobian(sys: &Dynamics, s: &State) -> Mat6 {
    let p = &sys.p;
    let m = p.body_mass;
    let mut a = Mat6::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(4, 5)] = 1.0;
    if let Phase::Stance { foot_x } = sys.phase {
        let (fx, fy) = stance_duals(p, foot_x, s);
        for j in 0..4 {
            a[(2, j)] = fx.d[j] / m;
            a[(3, j)] = fy.d[j] / m;
        }
    }
    if p.single_mass() {
        for j in 0..M {
            a[(5, j)] = a[(3, j)];
        }
    } else {
        // F_V = K (y_u − y) + B (ẏ_u − ẏ), Eq. (3.5); ÿ gets F_V/m, ÿ_u gets −F_V/M (E1).
        let (k, b, big_m) = (p.suspension_stiffness, p.suspension_damping, p.load_mass);
        let dfv = [0.0, -k, 0.0, -b, k, b];
        for j in 0..M {
            a[(3, j)] += dfv[j] / m;
            a[(5, j)] = -dfv[j] / big_m;
        }
    }
    a
}

fn field6(sys: &Dynamics, s: &State) -> Vec6 {
    let mut ds = [0.0; DIM];
    sys.rhs(0.0, s, &mut ds);
    Vec6::from_column_slice(&ds[..M])
}

/// The model and its variational equations.
struct Variational {
    sys: Dynamics,
}

impl OdeSystem<N> for Variational {
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) {
        let mut s = [0.0; DIM];
        s.copy_from_slice(&y[..DIM]);
        let mut ds = [0.0; DIM];
        self.sys.rhs(t, &s, &mut ds);
        dy[..DIM].copy_from_slice(&ds);
        let a = field_jacobian(&self.sys, &s);
        for i in 0..M {
            for j in 0..M {
                let mut acc = 0.0;
                for k in 0..M {
                    acc += a[(i, k)] * y[DIM + k * M + j];
                }
                dy[DIM + i * M + j] = acc;
            }
        }
    }
}

fn pack(s: &State, phi: &Mat6) -> [f64; N] {
    let mut y = [0.0; N];
    y[..DIM].copy_from_slice(s);
    for i in 0..M {
        for j in 0..M {
            y[DIM + i * M + j] = phi[(i, j)];
        }
    }
    y
}

fn unpack(y: &[f64; N]) -> (State, Mat6) {
    let mut s = [0.0; DIM];
    s.copy_from_slice(&y[..DIM]);
    let phi = Mat6::from_fn(|i, j| y[DIM + i * M + j]);
    (s, phi)
}

fn fell(reason: FailureReason, time: f64) -> MapError {
    MapError::Fell(Failure {
        reason,
        time,
        stride: 0,
    })
}

/// Integrates one phase from `y0` until `g` falls through zero; returns the time and
/// the augmented state there.
fn run_phase(
    solver: &mut Solver<N>,
    sys: &Variational,
    g: impl Fn(&State) -> f64,
    reason: FailureReason,
) -> Result<(f64, [f64; N]), MapError> {
    let t_start = solver.t();
    let state = |y: &[f64; N]| {
        let mut s = [0.0; DIM];
        s.copy_from_slice(&y[..DIM]);
        s
    };
    let mut g0 = g(&state(solver.y()));
    loop {
        solver
            .step(sys)
            .map_err(|_| fell(FailureReason::SolverFailure, solver.t()))?;
        let y1 = *solver.y();
        if !y1.iter().all(|v| v.is_finite()) {
            return Err(fell(FailureReason::NonFinite, solver.t()));
        }
        let g1 = g(&state(&y1));
        if Direction::Falling.crossed(g0, g1) {
            return Ok(solver.locate(sys, g0, g1, |_, y| g(&state(y))));
        }
        if solver.t() - t_start > MAX_PHASE_TIME {
            return Err(fell(reason, solver.t()));
        }
        g0 = g1;
    }
}

/// `∂z/∂s` at a touchdown state (`d` = 2 or 4 rows).
fn section_rows(s: &State, d: usize) -> DMatrix<f64> {
    let (vx, vy) = (s[VX], s[VY]);
    let v2 = vx * vx + vy * vy;
    let v = v2.sqrt();
    let mut h = DMatrix::zeros(d, M);
    h[(0, 2)] = vx / v;
    h[(0, 3)] = vy / v;
    h[(1, 2)] = vy / v2;
    h[(1, 3)] = -vx / v2;
    if d == 4 {
        h[(2, 4)] = 1.0;
        h[(3, 5)] = 1.0;
    }
    h
}

/// `∂s₀/∂z` for section coordinates `z`.
fn embedding(p: &Params, z: &[f64; 4], d: usize) -> DMatrix<f64> {
    let (v, dl) = (z[0], z[1]);
    let mut t = DMatrix::zeros(M, d);
    t[(2, 0)] = dl.cos();
    t[(2, 1)] = -v * dl.sin();
    t[(3, 0)] = -dl.sin();
    t[(3, 1)] = -v * dl.cos();
    if p.single_mass() {
        t[(5, 0)] = t[(3, 0)];
        t[(5, 1)] = t[(3, 1)];
    } else {
        t[(4, 2)] = 1.0;
        t[(5, 3)] = 1.0;
    }
    t
}

/// One stride's exact Jacobian at `z`, and the next section point.
fn stride_jacobian(map: &ReturnMap, z: &[f64; 4]) -> Result<(DMatrix<f64>, [f64; 4]), MapError> {
    let p = map.params;
    let d = map.dim();
    let foot_x = p.leg_length * p.touchdown_angle.cos();
    let s0 = Simulation::state_from_section(&p, *z);
    let mut opts = map.opts.integrator;
    opts.controlled = usize::MAX;

    // stance
    let stance = Variational {
        sys: Dynamics::new(p, Phase::Stance { foot_x }),
    };
    let mut solver = Solver::new(&stance, opts, 0.0, pack(&s0, &Mat6::identity()));
    let grf = |s: &State| crate::model::dynamics::stance_forces(&p, foot_x, s).vertical_grf();
    let (t_lo, y_lo) = run_phase(&mut solver, &stance, grf, FailureReason::NoLiftoff)?;
    let (s_lo, phi_st) = unpack(&y_lo);
    if s_lo[VY] <= 0.0 && s_lo[Y] < p.touchdown_height() {
        return Err(fell(FailureReason::ApexBelowTouchdown, t_lo));
    }

    // lift-off saltation
    let flight = Variational {
        sys: Dynamics::new(p, Phase::Flight),
    };
    let f_minus = field6(&stance.sys, &s_lo);
    let f_plus = field6(&flight.sys, &s_lo);
    let (_, g) = stance_duals(&p, foot_x, &s_lo);
    let grad = Vec6::from_column_slice(&[g.d[0], g.d[1], g.d[2], g.d[3], 0.0, 0.0]);
    let salt = Mat6::identity() + (f_plus - f_minus) * grad.transpose() / grad.dot(&f_minus);
    let phi = salt * phi_st;

    // flight
    solver.restart(&flight, t_lo, pack(&s_lo, &phi));
    let y_td = p.touchdown_height();
    let (t_td, y_end) = run_phase(
        &mut solver,
        &flight,
        |s: &State| s[Y] - y_td,
        FailureReason::ApexBelowTouchdown,
    )?;
    let (s_td, phi) = unpack(&y_end);

    // projection onto the touchdown section
    let f_td = field6(&flight.sys, &s_td);
    let mut e_y = Vec6::zeros();
    e_y[1] = 1.0;
    let proj = Mat6::identity() - f_td * e_y.transpose() / f_td[1];
    let full = proj * phi;
    let full = DMatrix::from_fn(M, M, |i, j| full[(i, j)]);
    let jac = section_rows(&s_td, d) * full * embedding(&p, z, d);
    let z1 = Simulation::section_of(&p, &s_td);
    if !(jac.iter().all(|v| v.is_finite()) && z1.iter().all(|v| v.is_finite())) {
        return Err(fell(FailureReason::NonFinite, t_td));
    }
    Ok((jac, z1))
}

/// The exact Jacobian of `Pᵏ` at `z` (`dim × dim`), by the variational equations.
pub fn monodromy(map: &ReturnMap, z: &[f64], k: u32) -> Result<DMatrix<f64>, MapError> {
    let d = map.dim();
    let mut zi = map.full(z);
    let mut total = DMatrix::identity(d, d);
    for _ in 0..k.max(1) {
        let (j, next) = stride_jacobian(map, &zi)?;
        total = j * total;
        zi = next;
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Preset;

    /// Central differences of the stance field: their truncation error is O(h²)
    /// ≈ 1e-10 relative at h = 1e-5, rounding ≈ 1e-11; 1e-6 leaves room for both.
    const FIELD_TOL: f64 = 1e-6;

    #[test]
    fn the_dual_stance_jacobian_matches_differences_of_the_field() {
        for preset in [Preset::KramPoles, Preset::Ch5Stability] {
            let p = preset.params();
            let foot_x = p.leg_length * p.touchdown_angle.cos();
            let sys = Dynamics::new(p, Phase::Stance { foot_x });
            let s: State = [0.1, 0.93, 2.9, -0.2, 0.85, -0.1, 0.0, 0.0];
            let a = field_jacobian(&sys, &s);
            for j in 0..M {
                let h = 1e-5;
                let (mut sp, mut sm) = (s, s);
                sp[j] += h;
                sm[j] -= h;
                let fd = (field6(&sys, &sp) - field6(&sys, &sm)) / (2.0 * h);
                for i in 0..M {
                    let scale = fd[i].abs().max(a[(i, j)].abs()).max(1.0);
                    assert!(
                        (fd[i] - a[(i, j)]).abs() <= FIELD_TOL * scale,
                        "{preset:?} A[{i}][{j}] = {} vs {}",
                        a[(i, j)],
                        fd[i]
                    );
                }
            }
        }
    }
}
