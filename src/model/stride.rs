//! The hybrid stride: touchdown → stance → lift-off → flight → touchdown.
//!
//! Events (MODEL.md, "Events"), located on the dense output:
//!
//! | phase  | # | event | g | direction | effect |
//! |--------|---|-------|---|-----------|--------|
//! | stance | 0 | lift-off | `F_L sin θ + F_T cos θ` | falling | → flight |
//! | stance | 1 | body on the ground | `y` | falling | fell |
//! | stance | 2 | moving backwards | `ẋ` | falling | fell |
//! | flight | 0 | touchdown | `y − l₀ sin β` | falling | → stance, stride ends |
//! | flight | 1 | apex | `ẏ` | falling | fell if `y < l₀ sin β`, else an extremum |
//! | both   |   | extrema of `y`, `y_u`, `−F_V`, `τ` | their time derivative | either | recorded |
//!
//! Several terminal events in one step: the earliest wins; exact ties go to the
//! lower number in the table (lift-off before the failures in stance, touchdown
//! before the apex in flight). Extrema are recorded up to the winning event.
//! A stance longer than `max_phase_time`, a flight likewise, or a solver failure
//! (non-finite state, step size underflow) ends the run as an outcome too.

use super::dynamics::{
    load_force, stance_forces, Dynamics, Phase, State, DIM, Q, VX, VY, VYU, W, X, Y, YU,
};
use super::params::{ParamError, Params, Touchdown};
use crate::integrate::{DenseView, Direction, IntegrateError, Method, Options, Solver};

/// Simulation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimOptions {
    /// The integrator (method and tolerances).
    pub integrator: Options,
    /// Longest stance or flight before the run is called failed (s).
    pub max_phase_time: f64,
}

impl Default for SimOptions {
    /// `with_rtol(1e-9)`.
    fn default() -> Self {
        SimOptions::with_rtol(1e-9)
    }
}

impl SimOptions {
    /// DOP853 at relative tolerance `rtol`, absolute tolerance `rtol` (in SI units:
    /// the state is O(1) m and m/s), error control on the six dynamical components
    /// (the quadratures `W`, `Q` follow uncontrolled).
    pub fn with_rtol(rtol: f64) -> Self {
        SimOptions {
            integrator: Options {
                method: Method::Dop853,
                rtol,
                atol: rtol,
                controlled: 6,
                ..Options::default()
            },
            max_phase_time: 5.0,
        }
    }
}

/// Why a gait failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FailureReason {
    /// The flight apex stayed below the touchdown height: the body hits the ground
    /// before the leg can be placed.
    ApexBelowTouchdown,
    /// The body reached the ground during stance.
    BodyOnGround,
    /// The body moved backwards during stance.
    MovingBackwards,
    /// The stance did not end within `max_phase_time`.
    NoLiftoff,
    /// The flight did not end within `max_phase_time`.
    NoTouchdown,
    /// The state became non-finite.
    NonFinite,
    /// The integrator could not continue (step size underflow).
    SolverFailure,
}

impl FailureReason {
    /// A stable machine-readable name.
    pub fn code(self) -> &'static str {
        match self {
            FailureReason::ApexBelowTouchdown => "apex_below_touchdown",
            FailureReason::BodyOnGround => "body_on_ground",
            FailureReason::MovingBackwards => "moving_backwards",
            FailureReason::NoLiftoff => "no_liftoff",
            FailureReason::NoTouchdown => "no_touchdown",
            FailureReason::NonFinite => "non_finite_state",
            FailureReason::SolverFailure => "solver_failure",
        }
    }

    /// Words for a person.
    pub fn describe(self) -> &'static str {
        match self {
            FailureReason::ApexBelowTouchdown => {
                "the flight apex stayed below the touchdown height (the body hits the ground)"
            }
            FailureReason::BodyOnGround => "the body reached the ground during stance",
            FailureReason::MovingBackwards => "the body moved backwards during stance",
            FailureReason::NoLiftoff => "the stance never lifted off",
            FailureReason::NoTouchdown => "the flight never touched down",
            FailureReason::NonFinite => "the state became non-finite",
            FailureReason::SolverFailure => "the integrator could not continue",
        }
    }
}

/// A failed gait: which failure, when, and in which stride (0-based).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    pub reason: FailureReason,
    /// Simulation time (s).
    pub time: f64,
    /// Index of the stride in which it happened.
    pub stride: u32,
}

/// What one stride measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrideRecord {
    /// 0-based index.
    pub index: u32,
    /// Section state at this stride's touchdown, `[v, δ, y_u, ẏ_u]`.
    pub touchdown: [f64; 4],
    /// Section state at the next touchdown (the return map's image).
    pub next_touchdown: [f64; 4],
    /// Time of touchdown (s).
    pub t_touchdown: f64,
    /// Time of lift-off (s).
    pub t_liftoff: f64,
    /// Touchdown to touchdown (s).
    pub duration: f64,
    /// Touchdown to lift-off (s).
    pub stance_duration: f64,
    /// Horizontal distance touchdown to touchdown (m).
    pub length: f64,
    /// `length / duration` (m/s).
    pub avg_speed: f64,
    /// Largest force of the load on the body `−F_V` (N).
    pub peak_load_force: f64,
    /// Smallest force of the load on the body (N).
    pub min_load_force: f64,
    /// Body height range (m).
    pub y_min: f64,
    pub y_max: f64,
    /// Load height range (m).
    pub load_y_min: f64,
    pub load_y_max: f64,
    /// Hip work over stance `∫ τ θ̇ dt` (J).
    pub hip_work: f64,
    /// `∫ τ² dt` over stance (N²·m²·s).
    pub torque_sq_integral: f64,
    /// Largest hip torque in stance (N·m).
    pub torque_max: f64,
    /// Absolute horizontal position of this stride's touchdown (m).
    pub x_touchdown: f64,
    /// Vertical ground reaction at the located lift-off (N): zero up to the
    /// event tolerance (a diagnostic for the tests).
    pub liftoff_grf: f64,
}

/// The result of asking for one stride.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StrideOutcome {
    /// The stride completed.
    Completed(StrideRecord),
    /// The gait failed during it.
    Failed(Failure),
}

/// A piece of the solution handed to an [`Observer`]: times `(t0, t1]` in one phase.
pub struct Segment<'a> {
    solver: &'a mut Solver<DIM>,
    sys: &'a Dynamics,
    /// Start of the piece (s).
    pub t0: f64,
    /// End of the piece (s).
    pub t1: f64,
    /// Absolute horizontal position of the state's `x = 0` (m).
    pub origin_x: f64,
}

impl Segment<'_> {
    /// The state at `t ∈ [t0, t1]` from the dense output, `x` made absolute.
    pub fn state_at(&mut self, t: f64) -> State {
        let mut s = self.solver.dense(self.sys, t);
        s[X] += self.origin_x;
        s
    }
    /// The state at `t` in the stride's own frame (`x` from the last touchdown,
    /// the frame of [`Phase::Stance`]'s `foot_x`).
    pub fn local_state_at(&mut self, t: f64) -> State {
        self.solver.dense(self.sys, t)
    }
    /// The phase of this piece.
    pub fn phase(&self) -> Phase {
        self.sys.phase
    }
    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.sys.p
    }
    /// The hip torque at a state of this piece.
    pub fn torque(&self, s: &State) -> f64 {
        self.sys.torque(s)
    }
}

/// Watches the solution as it is made, without changing it.
pub trait Observer {
    /// Whether to be called at all (lets the stride skip building segments).
    fn active(&self) -> bool {
        true
    }
    /// Called with the initial state of the run.
    fn start(&mut self, _t: f64, _s: &State, _phase: Phase, _p: &Params) {}
    /// Called for each accepted piece.
    fn segment(&mut self, _seg: &mut Segment<'_>) {}
}

/// Observes nothing.
pub struct NoObserver;
impl Observer for NoObserver {
    fn active(&self) -> bool {
        false
    }
}

/// The running simulation.
#[derive(Clone, Debug)]
pub struct Simulation {
    p: Params,
    opts: SimOptions,
    solver: Solver<DIM>,
    origin_x: f64,
    stride: u32,
    section: [f64; 4],
    failed: Option<Failure>,
    started: bool,
}

#[derive(Clone, Copy)]
struct Acc {
    f_max: f64,
    f_min: f64,
    y_min: f64,
    y_max: f64,
    yu_min: f64,
    yu_max: f64,
    tau_max: f64,
}

impl Acc {
    fn new() -> Self {
        Acc {
            f_max: f64::NEG_INFINITY,
            f_min: f64::INFINITY,
            y_min: f64::INFINITY,
            y_max: f64::NEG_INFINITY,
            yu_min: f64::INFINITY,
            yu_max: f64::NEG_INFINITY,
            tau_max: f64::NEG_INFINITY,
        }
    }
    #[inline]
    fn see(&mut self, sys: &Dynamics, s: &State) {
        let f = load_force(&sys.p, s);
        self.f_max = self.f_max.max(f);
        self.f_min = self.f_min.min(f);
        self.y_min = self.y_min.min(s[Y]);
        self.y_max = self.y_max.max(s[Y]);
        self.yu_min = self.yu_min.min(s[YU]);
        self.yu_max = self.yu_max.max(s[YU]);
        if let Phase::Stance { .. } = sys.phase {
            self.tau_max = self.tau_max.max(sys.torque(s));
        }
    }
}

/// Time tolerance (s) for locating extrema: an error `δt` changes the extreme
/// value only by `½ |f''| δt²` — for the load force (|f''| ≲ 1e5 N/s²) under
/// 1e-7 N, for heights under 1e-11 m.
const EXTREMUM_T_TOL: f64 = 1e-6;

/// Number of event functions per phase (terminal and extrema).
const N_EVENTS: usize = 6;

/// The event functions of a phase at `(s, ds)`, see the module table. Stance:
/// `[lift-off, y, ẋ, ẏ, ẏ_u, d(−F_V)/dt]` plus the torque rate in slot 5 folded
/// with the force (see `extremum_values`). Flight: `[touchdown, ẏ, ẏ_u, d(−F_V)/dt, 0, 0]`.
#[inline]
fn events(sys: &Dynamics, s: &State, ds: &State, out: &mut [f64; N_EVENTS]) {
    let p = &sys.p;
    let dforce = if p.single_mass() {
        0.0
    } else {
        -(p.suspension_stiffness * (s[VYU] - s[VY]) + p.suspension_damping * (ds[VYU] - ds[VY]))
    };
    match sys.phase {
        Phase::Stance { foot_x } => {
            let f = stance_forces(p, foot_x, s);
            out[0] = f.vertical_grf();
            out[1] = s[Y];
            out[2] = s[VX];
            out[3] = s[VY];
            out[4] = if p.single_mass() { 0.0 } else { s[VYU] };
            out[5] = dforce;
        }
        Phase::Flight => {
            out[0] = s[Y] - sys.touchdown_height;
            out[1] = s[VY];
            out[2] = if p.single_mass() { 0.0 } else { s[VYU] };
            out[3] = dforce;
            out[4] = 0.0;
            out[5] = 0.0;
        }
    }
}

/// The torque-rate event for feedback laws in stance (an extremum of τ).
#[inline]
fn torque_rate(sys: &Dynamics, ds: &State) -> f64 {
    match sys.phase {
        Phase::Stance { .. } => sys.p.hip_torque.rate(ds[VX]),
        Phase::Flight => 0.0,
    }
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Kind {
    Terminal,
    Extremum,
    /// Flight apex: failure below the touchdown height, else an extremum.
    Apex,
}

fn spec(phase: Phase, i: usize) -> (Direction, Kind) {
    match phase {
        Phase::Stance { .. } => match i {
            0..=2 => (Direction::Falling, Kind::Terminal),
            _ => (Direction::Either, Kind::Extremum),
        },
        Phase::Flight => match i {
            0 => (Direction::Falling, Kind::Terminal),
            1 => (Direction::Falling, Kind::Apex),
            _ => (Direction::Either, Kind::Extremum),
        },
    }
}

enum PhaseEnd {
    /// Terminal event `index` at `(t, s)`.
    Event(usize, f64, State),
    Failed(FailureReason, f64),
}

impl Simulation {
    /// Starts at the touchdown `td` (validated with the parameters).
    pub fn new(p: &Params, td: &Touchdown, opts: SimOptions) -> Result<Self, ParamError> {
        p.validate()?;
        td.validate()?;
        Ok(Self::from_section_unchecked(p, td.resolve(p), opts))
    }

    /// Starts at section coordinates `z = [v, δ, y_u, ẏ_u]` with validated `p`.
    pub fn from_section_unchecked(p: &Params, z: [f64; 4], opts: SimOptions) -> Self {
        let sys = Dynamics::new(
            *p,
            Phase::Stance {
                foot_x: p.leg_length * p.touchdown_angle.cos(),
            },
        );
        let s0 = Self::state_from_section(p, z);
        let solver = Solver::new(&sys, opts.integrator, 0.0, s0);
        let failed = if s0.iter().all(|v| v.is_finite()) {
            None
        } else {
            Some(Failure {
                reason: FailureReason::NonFinite,
                time: 0.0,
                stride: 0,
            })
        };
        Simulation {
            p: *p,
            opts,
            solver,
            origin_x: 0.0,
            stride: 0,
            section: z,
            failed,
            started: false,
        }
    }

    /// The state at touchdown for section coordinates `z`, with `x = 0`.
    pub fn state_from_section(p: &Params, z: [f64; 4]) -> State {
        let (v, d) = (z[0], z[1]);
        let y0 = p.touchdown_height();
        let vy = -v * d.sin();
        let (yu, vyu) = if p.single_mass() {
            (y0, vy)
        } else {
            (z[2], z[3])
        };
        [0.0, y0, v * d.cos(), vy, yu, vyu, 0.0, 0.0]
    }

    /// Section coordinates of a touchdown state.
    pub fn section_of(p: &Params, s: &State) -> [f64; 4] {
        let v = s[VX].hypot(s[VY]);
        let d = (-s[VY]).atan2(s[VX]);
        if p.single_mass() {
            [v, d, p.touchdown_height(), -v * d.sin()]
        } else {
            [v, d, s[YU], s[VYU]]
        }
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.p
    }
    /// The touchdown state the next stride starts from.
    pub fn section(&self) -> [f64; 4] {
        self.section
    }
    /// Strides completed so far.
    pub fn strides_done(&self) -> u32 {
        self.stride
    }
    /// Current time (s).
    pub fn time(&self) -> f64 {
        self.solver.t()
    }
    /// Integrator counters.
    pub fn solver_stats(&self) -> crate::integrate::Stats {
        self.solver.stats()
    }

    /// Runs one stride from the current touchdown to the next.
    pub fn run_stride<O: Observer>(&mut self, obs: &mut O) -> StrideOutcome {
        if let Some(f) = self.failed {
            return StrideOutcome::Failed(f);
        }
        let p = self.p;
        let foot_x = p.leg_length * p.touchdown_angle.cos();
        let mut sys = Dynamics::new(p, Phase::Stance { foot_x });
        let t_td = self.solver.t();
        let z0 = self.section;
        if !self.started {
            self.started = true;
            if obs.active() {
                let mut s = *self.solver.y();
                s[X] += self.origin_x;
                obs.start(t_td, &s, sys.phase, &p);
            }
        }
        let mut acc = Acc::new();
        acc.see(&sys, self.solver.y());

        // ---- stance
        let (t_lo, s_lo) = match self.run_phase(&sys, &mut acc, obs) {
            PhaseEnd::Event(0, t, s) => (t, s),
            PhaseEnd::Event(i, t, _) => {
                let reason = if i == 1 {
                    FailureReason::BodyOnGround
                } else {
                    FailureReason::MovingBackwards
                };
                return self.fail(reason, t);
            }
            PhaseEnd::Failed(r, t) => return self.fail(r, t),
        };
        let liftoff_grf = stance_forces(&p, foot_x, &s_lo).vertical_grf();
        let hip_work = s_lo[W];
        let tau_sq = s_lo[Q];

        // ---- flight
        sys = Dynamics::new(p, Phase::Flight);
        if s_lo[VY] <= 0.0 && s_lo[Y] < p.touchdown_height() {
            return self.fail(FailureReason::ApexBelowTouchdown, t_lo);
        }
        self.solver.restart(&sys, t_lo, s_lo);
        let (t_next, s_td) = match self.run_phase(&sys, &mut acc, obs) {
            PhaseEnd::Event(0, t, s) => (t, s),
            PhaseEnd::Event(_, t, _) => return self.fail(FailureReason::ApexBelowTouchdown, t),
            PhaseEnd::Failed(r, t) => return self.fail(r, t),
        };

        // ---- touchdown: re-centre on the new touchdown point
        let z1 = Self::section_of(&p, &s_td);
        if !z1.iter().all(|v| v.is_finite()) {
            return self.fail(FailureReason::NonFinite, t_next);
        }
        let length = s_td[X];
        let x_td = self.origin_x;
        self.origin_x += length;
        let s_new = Self::state_from_section(&p, z1);
        let sys_next = Dynamics::new(p, Phase::Stance { foot_x });
        self.solver.restart(&sys_next, t_next, s_new);
        let rec = StrideRecord {
            index: self.stride,
            touchdown: z0,
            next_touchdown: z1,
            t_touchdown: t_td,
            t_liftoff: t_lo,
            duration: t_next - t_td,
            stance_duration: t_lo - t_td,
            length,
            avg_speed: length / (t_next - t_td),
            peak_load_force: if p.single_mass() { 0.0 } else { acc.f_max },
            min_load_force: if p.single_mass() { 0.0 } else { acc.f_min },
            y_min: acc.y_min,
            y_max: acc.y_max,
            load_y_min: acc.yu_min,
            load_y_max: acc.yu_max,
            hip_work,
            torque_sq_integral: tau_sq,
            torque_max: acc.tau_max,
            x_touchdown: x_td,
            liftoff_grf,
        };
        // a finite state can still give an infinite force, work or torque (a
        // stiffness or gain near the largest double): that is a non-finite
        // solution too, and no record of it leaves the core
        let measured = [
            rec.duration,
            rec.length,
            rec.avg_speed,
            rec.peak_load_force,
            rec.min_load_force,
            rec.y_min,
            rec.y_max,
            rec.load_y_min,
            rec.load_y_max,
            rec.hip_work,
            rec.torque_sq_integral,
            rec.liftoff_grf,
        ];
        if !measured.iter().all(|v| v.is_finite()) || rec.torque_max.is_nan() {
            return self.fail(FailureReason::NonFinite, t_next);
        }
        self.stride += 1;
        self.section = z1;
        StrideOutcome::Completed(rec)
    }

    fn fail(&mut self, reason: FailureReason, time: f64) -> StrideOutcome {
        let f = Failure {
            reason,
            time,
            stride: self.stride,
        };
        self.failed = Some(f);
        StrideOutcome::Failed(f)
    }

    /// Integrates one phase until a terminal event.
    fn run_phase<O: Observer>(&mut self, sys: &Dynamics, acc: &mut Acc, obs: &mut O) -> PhaseEnd {
        let t_start = self.solver.t();
        let mut g0 = [0.0; N_EVENTS];
        events(sys, self.solver.y(), self.solver.dy(), &mut g0);
        let mut tr0 = torque_rate(sys, self.solver.dy());
        let y_td = self.p.touchdown_height();
        loop {
            if let Err(e) = self.solver.step(sys) {
                let r = match e {
                    IntegrateError::NonFinite { .. } => FailureReason::NonFinite,
                    _ => FailureReason::SolverFailure,
                };
                return PhaseEnd::Failed(r, self.solver.t());
            }
            let t1 = self.solver.t();
            let y1 = *self.solver.y();
            if !y1.iter().all(|v| v.is_finite()) {
                return PhaseEnd::Failed(FailureReason::NonFinite, t1);
            }
            let mut g1 = [0.0; N_EVENTS];
            events(sys, &y1, self.solver.dy(), &mut g1);
            let tr1 = torque_rate(sys, self.solver.dy());

            // earliest terminal event in this step
            let mut term: Option<(usize, f64, State)> = None;
            for i in 0..N_EVENTS {
                let (dir, kind) = spec(sys.phase, i);
                if kind == Kind::Extremum || !dir.crossed(g0[i], g1[i]) {
                    continue;
                }
                let (t, s) = self
                    .solver
                    .locate_by(sys, g0[i], g1[i], 0.0, |d, t| event_at(sys, d, t, i));
                if kind == Kind::Apex && s[Y] >= y_td {
                    acc.see(sys, &s);
                    continue;
                }
                if term.as_ref().is_none_or(|(_, tt, _)| t < *tt) {
                    term = Some((i, t, s));
                }
            }
            let t_end = term.as_ref().map_or(t1, |(_, t, _)| *t);
            // extrema up to the end of this piece
            for i in 0..N_EVENTS {
                let (dir, kind) = spec(sys.phase, i);
                if kind != Kind::Extremum || !dir.crossed(g0[i], g1[i]) {
                    continue;
                }
                // an extremum's value is flat in time to first order: EXTREMUM_T_TOL
                // (1e-6 s) puts its error near 1e-12 of the value
                let (t, s) = self
                    .solver
                    .locate_by(sys, g0[i], g1[i], EXTREMUM_T_TOL, |d, t| {
                        event_at(sys, d, t, i)
                    });
                if t <= t_end {
                    acc.see(sys, &s);
                }
            }
            if Direction::Either.crossed(tr0, tr1) {
                let (t, s) = self
                    .solver
                    .locate_within(sys, tr0, tr1, EXTREMUM_T_TOL, |t, s| {
                        let mut ds = [0.0; DIM];
                        crate::integrate::OdeSystem::rhs(sys, t, s, &mut ds);
                        torque_rate(sys, &ds)
                    });
                if t <= t_end {
                    acc.see(sys, &s);
                }
            }
            if obs.active() {
                let t0 = self.solver.t_prev();
                let mut seg = Segment {
                    solver: &mut self.solver,
                    sys,
                    t0,
                    t1: t_end,
                    origin_x: self.origin_x,
                };
                obs.segment(&mut seg);
            }
            if let Some((i, t, s)) = term {
                acc.see(sys, &s);
                return PhaseEnd::Event(i, t, s);
            }
            acc.see(sys, &y1);
            if t1 - t_start > self.opts.max_phase_time {
                let r = match sys.phase {
                    Phase::Stance { .. } => FailureReason::NoLiftoff,
                    Phase::Flight => FailureReason::NoTouchdown,
                };
                return PhaseEnd::Failed(r, t1);
            }
            g0 = g1;
            tr0 = tr1;
        }
    }
}

/// Event function `i` of the current phase (as [`events`]) on the dense output
/// at `t`, computing only what that one needs: a single component for the
/// state events, the stance forces for lift-off, the right-hand side only for
/// the load force's rate.
#[inline]
fn event_at(sys: &Dynamics, d: &DenseView<'_, DIM>, t: f64, i: usize) -> f64 {
    let p = &sys.p;
    let two = !p.single_mass();
    match (sys.phase, i) {
        // the forces read x, y, ẋ, ẏ; the right-hand side the six dynamical
        // components (not the quadratures W, Q)
        (Phase::Stance { foot_x }, 0) => {
            stance_forces(p, foot_x, &d.leading(t, VY + 1)).vertical_grf()
        }
        (Phase::Stance { .. }, 1) => d.component(t, Y),
        (Phase::Stance { .. }, 2) => d.component(t, VX),
        (Phase::Stance { .. }, 3) | (Phase::Flight, 1) => d.component(t, VY),
        (Phase::Stance { .. }, 4) | (Phase::Flight, 2) if two => d.component(t, VYU),
        (Phase::Flight, 0) => d.component(t, Y) - sys.touchdown_height,
        (Phase::Stance { .. }, 5) | (Phase::Flight, 3) if two => {
            // as in `events`
            let s = d.leading(t, VYU + 1);
            let mut ds = [0.0; DIM];
            crate::integrate::OdeSystem::rhs(sys, t, &s, &mut ds);
            -(p.suspension_stiffness * (s[VYU] - s[VY]) + p.suspension_damping * (ds[VYU] - ds[VY]))
        }
        _ => 0.0,
    }
}

/// Runs up to `strides` strides, calling `each` after every completed one; stops
/// at the first failure. Returns the failure, if any.
pub fn run<O: Observer>(
    sim: &mut Simulation,
    strides: u32,
    obs: &mut O,
    mut each: impl FnMut(&StrideRecord) -> bool,
) -> Option<Failure> {
    for _ in 0..strides {
        match sim.run_stride(obs) {
            StrideOutcome::Completed(r) => {
                if !each(&r) {
                    return None;
                }
            }
            StrideOutcome::Failed(f) => return Some(f),
        }
    }
    None
}
