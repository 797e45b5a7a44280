//! Integration tests: they run the real `riskroute` binary (one test binary, ripgrep-style).

mod util;

mod experiment;
mod flight;
mod inputs;
mod plan;
mod report;
mod risk_map;
mod robustness;
