//! Summary metrics over a run of strides (MODEL.md, "Metrics over a steady
//! stride"; thesis chapter 4, Eqs. 4.1–4.2).

use super::stride::StrideRecord;
use std::f64::consts::PI;

/// The summary of the API (`summary` object).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// Strides measured.
    pub strides: u32,
    /// Average horizontal speed Δx / Δt (m/s).
    pub avg_speed: f64,
    /// Strides per second (Hz), Eq. (4.1).
    pub stride_frequency_hz: f64,
    /// `2π ×` the above (rad/s), Eq. (4.2).
    pub stride_frequency_rad_s: f64,
    /// Mean stride length (m).
    pub stride_length: f64,
    /// Mean stance duration (s).
    pub stance_duration: f64,
    /// Half the peak-to-peak body height (m).
    pub body_amplitude: f64,
    /// Half the peak-to-peak load height (m); 0 for the single-mass model.
    pub load_amplitude: f64,
    /// Largest force of the load on the body (N).
    pub peak_load_force: f64,
    /// Smallest force of the load on the body (N).
    pub min_load_force: f64,
    /// Hip work over stance time (W).
    pub stance_power_mean: f64,
    /// Hip work over stride time (W).
    pub stride_power_mean: f64,
    /// Largest hip torque in stance (N·m).
    pub hip_torque_max: f64,
    /// RMS hip torque over stance (N·m).
    pub hip_torque_rms: f64,
}

/// Summarises `strides` (all of them); `None` for an empty slice.
pub fn summarize(strides: &[StrideRecord], single_mass: bool) -> Option<Summary> {
    if strides.is_empty() {
        return None;
    }
    let n = strides.len() as f64;
    let mut dur = 0.0;
    let mut len = 0.0;
    let mut stance = 0.0;
    let mut work = 0.0;
    let mut q = 0.0;
    let (mut y_lo, mut y_hi, mut u_lo, mut u_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let (mut f_hi, mut f_lo, mut tau) = (f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for r in strides {
        dur += r.duration;
        len += r.length;
        stance += r.stance_duration;
        work += r.hip_work;
        q += r.torque_sq_integral;
        y_lo = y_lo.min(r.y_min);
        y_hi = y_hi.max(r.y_max);
        u_lo = u_lo.min(r.load_y_min);
        u_hi = u_hi.max(r.load_y_max);
        f_hi = f_hi.max(r.peak_load_force);
        f_lo = f_lo.min(r.min_load_force);
        tau = tau.max(r.torque_max);
    }
    let hz = n / dur;
    Some(Summary {
        strides: strides.len() as u32,
        avg_speed: len / dur,
        stride_frequency_hz: hz,
        stride_frequency_rad_s: 2.0 * PI * hz,
        stride_length: len / n,
        stance_duration: stance / n,
        body_amplitude: 0.5 * (y_hi - y_lo),
        load_amplitude: if single_mass {
            0.0
        } else {
            0.5 * (u_hi - u_lo)
        },
        peak_load_force: f_hi,
        min_load_force: f_lo,
        stance_power_mean: work / stance,
        stride_power_mean: work / dur,
        hip_torque_max: tau,
        hip_torque_rms: (q / stance).sqrt(),
    })
}
