//! The touchdown-to-touchdown map `P` (MODEL.md, "Return map and fixed points").
//!
//! Coordinates `z = [v, δ, y_u, ẏ_u]` (m/s, rad, m, m/s); the single-mass model
//! uses the first two. A stride that fails makes the map undefined there: the
//! failure is returned, not raised.

use crate::model::{
    Failure, NoObserver, Params, SimOptions, Simulation, StrideOutcome, StrideRecord,
};

/// Why the map could not be evaluated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MapError {
    /// The gait failed within the stride.
    Fell(Failure),
}

/// `P` for one parameter set.
#[derive(Clone, Copy, Debug)]
pub struct ReturnMap {
    pub params: Params,
    pub opts: SimOptions,
}

impl ReturnMap {
    /// The map of validated parameters `p`.
    pub fn new(params: Params, opts: SimOptions) -> Self {
        ReturnMap { params, opts }
    }

    /// Dimension of the section: 4, or 2 for the single-mass model.
    pub fn dim(&self) -> usize {
        if self.params.single_mass() {
            2
        } else {
            4
        }
    }

    /// Embeds section coordinates of length `dim` into `[v, δ, y_u, ẏ_u]`.
    pub fn full(&self, z: &[f64]) -> [f64; 4] {
        let mut f = [0.0; 4];
        f[..z.len().min(4)].copy_from_slice(&z[..z.len().min(4)]);
        f
    }

    /// `Pⁿ(z)`, with the record of the last stride.
    pub fn iterate(&self, z: &[f64], n: u32) -> Result<(Vec<f64>, StrideRecord), MapError> {
        let mut sim = Simulation::from_section_unchecked(&self.params, self.full(z), self.opts);
        let mut last = None;
        for _ in 0..n.max(1) {
            match sim.run_stride(&mut NoObserver) {
                StrideOutcome::Completed(r) => last = Some(r),
                StrideOutcome::Failed(f) => return Err(MapError::Fell(f)),
            }
        }
        let out = sim.section();
        let rec = last.expect("at least one stride ran");
        Ok((out[..self.dim()].to_vec(), rec))
    }

    /// `P(z)`.
    pub fn apply(&self, z: &[f64]) -> Result<Vec<f64>, MapError> {
        self.iterate(z, 1).map(|(v, _)| v)
    }

    /// Whether a section point is admissible (finite, positive speed, |δ| < 90°).
    pub fn admissible(&self, z: &[f64]) -> bool {
        z.iter().all(|v| v.is_finite()) && z[0] > 0.0 && z[1].abs() < std::f64::consts::FRAC_PI_2
    }
}
