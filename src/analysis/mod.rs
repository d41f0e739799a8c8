//! Periodic gaits and their stability (thesis chapters 5 and 6): the return map
//! on the touchdown section, fixed points and period-N orbits, Floquet
//! multipliers, continuation through folds, basins, and sweeps.
//! Pure: no HTTP, async, storage or JSON.

pub mod basin;
pub mod continuation;
pub mod fixed_point;
pub mod monodromy;
pub mod return_map;
pub mod sweep;

pub use fixed_point::{
    find_fixed_point, FixedPoint, FixedPointOptions, JacobianMethod, Multiplier, Stability,
};
pub use monodromy::monodromy;
pub use return_map::{MapError, ReturnMap};

/// A long computation's link to its caller: progress in [0, 1] and whether to stop.
pub trait Progress: Sync {
    /// Reports progress; returns `false` when the computation should stop.
    fn report(&self, fraction: f64) -> bool;
}

/// Never stops, reports nowhere.
pub struct Silent;
impl Progress for Silent {
    fn report(&self, _fraction: f64) -> bool {
        true
    }
}

/// Why an analysis stopped early.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// The caller asked to stop.
    #[error("stopped by the caller")]
    Stopped,
    /// A parameter was invalid.
    #[error(transparent)]
    Param(#[from] crate::model::ParamError),
}
