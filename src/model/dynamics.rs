//! The right-hand sides of stance and flight (MODEL.md; thesis Eqs. 3.1–3.12).
//!
//! State `s = [x, y, ẋ, ẏ, y_u, ẏ_u, W, Q]`: body position and velocity, load height
//! and velocity, and two quadratures carried with the state so that they share its
//! accuracy: the hip work `W = ∫ τ θ̇ dt` and `Q = ∫ τ² dt` (for the RMS torque),
//! both reset at every touchdown. `x` is measured from the last touchdown point.

use super::params::Params;
use crate::integrate::OdeSystem;

/// Body horizontal position (m), relative to the last touchdown.
pub const X: usize = 0;
/// Body height (m).
pub const Y: usize = 1;
/// Body horizontal velocity (m/s).
pub const VX: usize = 2;
/// Body vertical velocity (m/s).
pub const VY: usize = 3;
/// Load height (m).
pub const YU: usize = 4;
/// Load vertical velocity (m/s).
pub const VYU: usize = 5;
/// Hip work since touchdown (J).
pub const W: usize = 6;
/// `∫ τ² dt` since touchdown (N²·m²·s).
pub const Q: usize = 7;
/// State dimension.
pub const DIM: usize = 8;

/// The full state.
pub type State = [f64; DIM];

/// Which phase, and where the foot is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Foot fixed at `(foot_x, 0)` (same frame as the state's `x`).
    Stance { foot_x: f64 },
    /// Airborne.
    Flight,
}

/// The forces of one stance configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StanceForces {
    /// Leg length `l` (m), Eq. (3.1).
    pub l: f64,
    /// `sin θ`, `θ` the leg angle from the forward horizontal (erratum E3).
    pub sin: f64,
    /// `cos θ = (f − x)/l` (erratum E3).
    pub cos: f64,
    /// Hip torque `τ` (N·m).
    pub torque: f64,
    /// Hip-torque force `F_T = τ / l` (N), Eq. (3.3).
    pub f_torque: f64,
    /// Leg force `F_L = k (l₀ − l) − c l̇` (N), Eq. (3.4).
    pub f_leg: f64,
    /// Leg angular velocity `θ̇ = (ẋ sin θ + ẏ cos θ)/l` (rad/s), Eq. (3.7) with erratum E2.
    pub theta_dot: f64,
}

impl StanceForces {
    /// Vertical ground reaction `F_L sin θ + F_T cos θ` (N); lift-off when it falls
    /// through zero, Eq. (3.11).
    #[inline]
    pub fn vertical_grf(&self) -> f64 {
        self.f_leg * self.sin + self.f_torque * self.cos
    }
    /// Hip power `P = τ θ̇` (W), Eq. (3.6).
    #[inline]
    pub fn hip_power(&self) -> f64 {
        self.torque * self.theta_dot
    }
}

/// The stance forces at state `s` with the foot at `foot_x`.
#[inline]
pub fn stance_forces(p: &Params, foot_x: f64, s: &State) -> StanceForces {
    let dx = s[X] - foot_x;
    let l = (dx * dx + s[Y] * s[Y]).sqrt();
    let inv_l = 1.0 / l;
    // E3: θ = atan2(y, f − x), so cos θ = (f − x)/l.
    let sin = s[Y] * inv_l;
    let cos = -dx * inv_l;
    let l_dot = (dx * s[VX] + s[Y] * s[VY]) * inv_l;
    let torque = p.hip_torque.torque(s[VX]);
    StanceForces {
        l,
        sin,
        cos,
        torque,
        f_torque: torque * inv_l,
        f_leg: p.leg_stiffness * (p.leg_length - l) - p.leg_damping * l_dot,
        // E2: θ̇ = (ẋ sin θ + ẏ cos θ)/l
        theta_dot: (s[VX] * sin + s[VY] * cos) * inv_l,
    }
}

/// Suspension force on the body `F_V = K (y_u − y) + B (ẏ_u − ẏ)` (N), Eq. (3.5);
/// zero for the single-mass model.
#[inline]
pub fn suspension_force(p: &Params, s: &State) -> f64 {
    if p.single_mass() {
        0.0
    } else {
        p.suspension_stiffness * (s[YU] - s[Y]) + p.suspension_damping * (s[VYU] - s[VY])
    }
}

/// The force of the load on the body, `−F_V` (N): `M g` at rest (MODEL.md).
#[inline]
pub fn load_force(p: &Params, s: &State) -> f64 {
    -suspension_force(p, s)
}

/// The hybrid vector field in one phase.
#[derive(Clone, Copy, Debug)]
pub struct Dynamics {
    /// Parameters (validated).
    pub p: Params,
    /// Current phase.
    pub phase: Phase,
    /// `l₀ sin β` (m), the touchdown height.
    pub touchdown_height: f64,
    inv_m: f64,
    inv_load: f64,
}

impl Dynamics {
    /// The field for `phase`.
    pub fn new(p: Params, phase: Phase) -> Self {
        Dynamics {
            p,
            phase,
            touchdown_height: p.touchdown_height(),
            inv_m: 1.0 / p.body_mass,
            inv_load: if p.load_mass > 0.0 {
                1.0 / p.load_mass
            } else {
                0.0
            },
        }
    }

    /// The hip torque at `s` (zero in flight).
    pub fn torque(&self, s: &State) -> f64 {
        match self.phase {
            Phase::Stance { .. } => self.p.hip_torque.torque(s[VX]),
            Phase::Flight => 0.0,
        }
    }
}

impl OdeSystem<DIM> for Dynamics {
    #[inline]
    fn rhs(&self, _t: f64, s: &State, ds: &mut State) {
        let p = &self.p;
        let fv = suspension_force(p, s);
        ds[X] = s[VX];
        ds[Y] = s[VY];
        ds[YU] = s[VYU];
        match self.phase {
            Phase::Stance { foot_x } => {
                let f = stance_forces(p, foot_x, s);
                // (3.8), (3.9)
                ds[VX] = (f.f_torque * f.sin - f.f_leg * f.cos) * self.inv_m;
                ds[VY] = (f.f_leg * f.sin + f.f_torque * f.cos + fv) * self.inv_m - p.gravity;
                ds[W] = f.hip_power();
                ds[Q] = f.torque * f.torque;
            }
            Phase::Flight => {
                ds[VX] = 0.0;
                ds[VY] = fv * self.inv_m - p.gravity;
                ds[W] = 0.0;
                ds[Q] = 0.0;
            }
        }
        // (3.10) with erratum E1: the load's own mass M divides its force.
        ds[VYU] = if p.single_mass() {
            ds[VY]
        } else {
            -fv * self.inv_load - p.gravity
        };
    }
}

/// Total mechanical energy (J): kinetic, gravitational, leg spring (stance) and
/// suspension spring. Conserved when `τ = 0`, `c = 0`, `B = 0`.
pub fn mechanical_energy(p: &Params, phase: Phase, s: &State) -> f64 {
    let m = p.body_mass;
    let big_m = p.load_mass;
    let mut e = 0.5 * m * (s[VX] * s[VX] + s[VY] * s[VY]) + m * p.gravity * s[Y];
    if !p.single_mass() {
        // Eq. (3.8) moves only the body mass horizontally, so the load carries no
        // horizontal kinetic energy in this model.
        e += 0.5 * big_m * s[VYU] * s[VYU] + big_m * p.gravity * s[YU];
        e += 0.5 * p.suspension_stiffness * (s[YU] - s[Y]).powi(2);
    }
    if let Phase::Stance { foot_x } = phase {
        let l = ((s[X] - foot_x).powi(2) + s[Y] * s[Y]).sqrt();
        e += 0.5 * p.leg_stiffness * (p.leg_length - l).powi(2);
    }
    e
}
