//! riskroute: minimum-risk UAV path planning over a 3D urban risk map (Pang et al.), exported as
//! MAVLink missions that never exceed the 120 m ceiling.
//!
//! Pipeline, one module per stage: [`scenario`] → [`city`] → [`grid`] → [`risk`] → [`planner`]
//! → waypoints → [`mission`] → export / upload. [`pipeline`] runs the stages from a scenario and
//! a route to a checked mission and its files, as the `riskroute` binary and batch planning call
//! it.
#![warn(missing_docs)]

pub mod airspace;
pub mod city;
pub mod experiment;
pub mod export;
pub mod flight;
pub mod fsio;
pub mod geo;
pub mod grid;
pub mod link;
pub mod metrics;
pub mod mission;
pub mod npy;
pub mod pipeline;
pub mod planner;
pub mod render;
pub mod report;
pub mod risk;
mod rounding;
pub mod scenario;
pub mod seeded;
pub mod waypoints;

#[cfg(test)]
mod geo_ref_test;

/// An error's message with every source after it, `: `-separated (what `{:#}` prints with
/// anyhow): the whole line for a message that is not printed through anyhow.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}
