//! The Runge–Kutta integrator: adaptive embedded pairs with dense output and
//! event location.
//!
//! * [`Method::Dopri5`] — Dormand–Prince 5(4) with Hairer's 4th-order continuous
//!   extension; [`Method::Dop853`] — Dormand–Prince 8(5,3) with its 7th-order dense
//!   output, for tight tolerances (the default of the model).
//! * Step-size control as in Hairer's codes: the error norm
//!   `err = sqrt(1/n Σ (eᵢ / (atol + rtol·max(|y₀ᵢ|, |y₁ᵢ|)))²)`, a step is accepted
//!   when `err ≤ 1`, and the next step is `h·fac` with the PI (Lund) controller
//!   `fac = safe · err^(-α) · errₒₗd^β` clamped to `[fac_min, fac_max]`.
//! * Events are located by regula falsi with the Anderson–Björck modification
//!   (a bisection step whenever the bracket fails to halve in three iterations) on
//!   the dense output ([`Solver::locate`]); the caller decides the crossing direction with
//!   [`Direction::crossed`] and, for several events in one step, takes the earliest
//!   (ties: the lower index, see `model::stride`).
//!
//! Everything here works on fixed-size arrays `[f64; N]`: stepping, dense output and
//! root finding never touch the heap.
//!
//! Why our own: the maintained Rust ODE crates were checked (see ARCHITECTURE.md);
//! their event location is missing or locates on the wrong interpolant. `diffsol`
//! is kept as a dev-dependency reference solver in the tests.

mod solver;
mod tableau;

pub use solver::{
    bracketed_root, DenseView, Direction, IntegrateError, Method, Options, Solver, Stats,
};

/// A first-order system `y' = f(t, y)` of fixed dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// Writes `f(t, y)` into `dy`.
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]);
}
