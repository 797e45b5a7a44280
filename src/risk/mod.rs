//! The risk model (SPEC §3): per-voxel fatality, property-damage and noise costs, and obstacles.

pub mod map;

pub use map::{RiskMap, Weights};
