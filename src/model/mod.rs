//! Pure dynamics of the double-mass hip-actuated SLIP (thesis chapter 3,
//! MODEL.md): parameters and validation, right-hand sides, events, the hybrid
//! stride, metrics, and trajectory sampling. Knows nothing of HTTP, async,
//! storage or JSON.

pub mod dynamics;
pub mod errata;
pub mod metrics;
pub mod params;
pub mod stride;
pub mod trajectory;

pub use dynamics::{Phase, State};
pub use metrics::{summarize, Summary};
pub use params::{HipTorque, ParamError, Params, Preset, Touchdown};
pub use stride::{
    Failure, FailureReason, NoObserver, Observer, SimOptions, Simulation, StrideOutcome,
    StrideRecord,
};
pub use trajectory::{Trajectory, TrajectorySampler};
