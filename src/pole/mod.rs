//! The beam model of a carrying pole and pole design (thesis chapter 7,
//! MODEL.md "Pole design"). Pure: no HTTP, async, storage or JSON.

pub mod beam;
pub mod design;
pub mod kmax;
pub mod species;

pub use beam::{Pole, Section};
pub use design::{design_region, judge_pole, Constraints, Judgement, RegionRow, Verdict};
pub use species::{Material, Species, WallRule};
