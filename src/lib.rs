//! biandan (扁担, the carrying pole): the models of Potwar (2013), "Modeling of
//! Legged Locomotion with a Suspended Load in the Sagittal Plane", as a library
//! and a web service.
//!
//! Data flows one way: [`api`] → [`jobs`] → [`analysis`] → [`model`] →
//! [`integrate`]; [`pole`] sits beside [`analysis`]. The four core modules
//! (`model`, `integrate`, `analysis`, `pole`) know nothing of HTTP, async,
//! storage or JSON (a test keeps it so).

pub mod analysis;
pub mod api;
pub mod integrate;
pub mod jobs;
pub mod model;
pub mod plot;
pub mod pole;
