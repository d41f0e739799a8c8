//! Trajectories sampled at a fixed rate from the dense output. Sampling never
//! changes the solution: step selection does not depend on it.

use super::dynamics::{load_force, Phase, State, VX, VY, VYU, X, Y, YU};
use super::params::Params;
use super::stride::{Observer, Segment};

/// Columns of a sampled trajectory (SI units).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub load_y: Vec<f64>,
    pub load_vy: Vec<f64>,
    /// Force of the load on the body `−F_V` (N).
    pub load_force: Vec<f64>,
    /// Hip torque (N·m), 0 in flight.
    pub hip_torque: Vec<f64>,
    /// `"stance"` or `"flight"`.
    pub phase: Vec<&'static str>,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Adds a sample; one with a value that is not a number or infinite (a
    /// solution that stopped being finite, which ends the run as a failure) is
    /// left out, so the trajectory holds numbers only.
    fn push(&mut self, t: f64, s: &State, p: &Params, phase: Phase, torque: f64) {
        let force = load_force(p, s);
        if !(t.is_finite()
            && s[..=VYU].iter().all(|v| v.is_finite())
            && force.is_finite()
            && torque.is_finite())
        {
            return;
        }
        self.t.push(t);
        self.x.push(s[X]);
        self.y.push(s[Y]);
        self.vx.push(s[VX]);
        self.vy.push(s[VY]);
        self.load_y.push(s[YU]);
        self.load_vy.push(s[VYU]);
        self.load_force.push(force);
        self.hip_torque.push(torque);
        self.phase.push(match phase {
            Phase::Stance { .. } => "stance",
            Phase::Flight => "flight",
        });
    }
}

/// Samples at `k / rate` for `k = 0, 1, …` up to `max_samples` samples, within
/// `[from, ∞)` (samples before `from` are skipped: used to keep only the
/// measured strides).
#[derive(Clone, Debug)]
pub struct TrajectorySampler {
    rate: f64,
    next_k: u64,
    max_samples: usize,
    from: f64,
    /// The samples so far.
    pub out: Trajectory,
}

impl TrajectorySampler {
    /// A sampler at `rate` Hz (> 0), keeping at most `max_samples`.
    pub fn new(rate: f64, max_samples: usize) -> Self {
        TrajectorySampler {
            rate,
            next_k: 0,
            max_samples,
            from: f64::NEG_INFINITY,
            out: Trajectory::default(),
        }
    }
    /// Skip samples before `t`.
    pub fn from_time(mut self, t: f64) -> Self {
        self.from = t;
        self
    }
    /// Skip samples before `t` (from now on).
    pub fn set_from(&mut self, t: f64) {
        self.from = t;
        self.next_k = self.next_k.max((t * self.rate).ceil() as u64);
    }
    fn full(&self) -> bool {
        self.out.len() >= self.max_samples
    }
}

impl Observer for TrajectorySampler {
    fn active(&self) -> bool {
        self.rate > 0.0 && !self.full()
    }
    fn start(&mut self, t: f64, s: &State, phase: Phase, p: &Params) {
        if t >= self.from && !self.full() {
            let torque = match phase {
                Phase::Stance { .. } => p.hip_torque.torque(s[VX]),
                Phase::Flight => 0.0,
            };
            self.out.push(t, s, p, phase, torque);
        }
        self.next_k = (t * self.rate).floor() as u64 + 1;
    }
    fn segment(&mut self, seg: &mut Segment<'_>) {
        loop {
            let t = self.next_k as f64 / self.rate;
            if t > seg.t1 || self.full() {
                break;
            }
            self.next_k += 1;
            if t < seg.t0 || t < self.from {
                continue;
            }
            let s = seg.state_at(t);
            let torque = seg.torque(&s);
            let p = *seg.params();
            let phase = seg.phase();
            self.out.push(t, &s, &p, phase, torque);
        }
    }
}
