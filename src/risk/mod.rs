//! The risk model (SPEC §3): per-voxel fatality, property-damage and noise costs, and obstacles.

pub mod build;
pub mod fit;
pub mod map;
pub mod model;
pub mod property;
pub mod restrict;
pub mod sidecar;

pub use map::{RiskMap, Weights};
pub use model::{Constants, UavProfile};
pub use restrict::{RestrictError, RiskCategory};
