//! `K_max` from the model (thesis §7.6.2, Figure 7.15): the suspension stiffness
//! at which the steady peak force of the load on the body reaches
//! `ratio × M g`, on the periodic orbit of the kram preset with the carrier's
//! masses. Bisection on `K`; a stiffness without a gait counts as too stiff.

use crate::analysis::{find_fixed_point, FixedPointOptions, ReturnMap, Silent};
use crate::model::{HipTorque, Params, Preset, SimOptions, Touchdown};

/// The carrier and the gait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Carrier {
    pub body_mass: f64,
    pub load_mass: f64,
    /// Target speed of the velocity-feedback runner (m/s). Default 3.
    pub target_speed: f64,
    /// Suspension damping (N·s/m); Kram's poles: 1.77.
    pub damping: f64,
}

impl Carrier {
    /// The model for suspension stiffness `k`.
    pub fn params(&self, k: f64) -> Params {
        let base = Preset::KramPoles.params();
        Params {
            body_mass: self.body_mass,
            load_mass: self.load_mass,
            suspension_stiffness: k,
            suspension_damping: self.damping,
            hip_torque: match base.hip_torque {
                HipTorque::VelocityFeedback { gain, .. } => HipTorque::VelocityFeedback {
                    gain,
                    target_speed: self.target_speed,
                },
                other => other,
            },
            ..base
        }
    }
}

/// Steady peak force of the load on the body (N) at stiffness `k` and damping
/// `b`, on the periodic orbit; `None` when there is no gait. `guess` is updated.
pub fn steady_peak_force(
    carrier: &Carrier,
    k: f64,
    b: f64,
    guess: &mut Option<Vec<f64>>,
) -> Option<f64> {
    let p = Params {
        suspension_damping: b,
        ..carrier.params(k)
    };
    p.validate().ok()?;
    let map = ReturnMap::new(p, SimOptions::with_rtol(1e-10));
    let z0 = guess
        .clone()
        .unwrap_or_else(|| Touchdown::chapter4().resolve(&p).to_vec());
    let opts = FixedPointOptions {
        period: Some(1),
        tol: 1e-9,
        ..FixedPointOptions::default()
    };
    let mut fp = find_fixed_point(&map, &z0, &opts, &Silent).ok()?;
    if !fp.converged && guess.is_some() {
        fp = find_fixed_point(&map, &Touchdown::chapter4().resolve(&p), &opts, &Silent).ok()?;
    }
    if !fp.converged {
        return None;
    }
    *guess = Some(fp.z.clone());
    fp.summary.map(|s| s.peak_load_force)
}

/// `K_max` (N/m) for a peak-force cap of `ratio × M g`, within 0.1 N/m.
pub fn k_max(carrier: &Carrier, ratio: f64, g: f64) -> Option<f64> {
    let cap = ratio * carrier.load_mass * g;
    let mut guess = None;
    let mut lo = 25.0;
    let f_lo = steady_peak_force(carrier, lo, carrier.damping, &mut guess)?;
    if f_lo >= cap {
        return Some(lo);
    }
    let mut hi = lo;
    loop {
        hi *= 1.6;
        if hi > 1e6 {
            return None;
        }
        match steady_peak_force(carrier, hi, carrier.damping, &mut guess) {
            Some(f) if f < cap => lo = hi,
            _ => break,
        }
    }
    for _ in 0..60 {
        if hi - lo < 0.1 {
            break;
        }
        let mid = 0.5 * (lo + hi);
        match steady_peak_force(carrier, mid, carrier.damping, &mut guess) {
            Some(f) if f < cap => lo = mid,
            _ => hi = mid,
        }
    }
    Some(0.5 * (lo + hi))
}
