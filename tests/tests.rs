//! Integration tests: they run the real `riskroute` binary (one test binary, ripgrep-style).

mod util;

mod experiment;
mod inputs;
mod plan;
mod real_city;
mod report;
mod risk_map;
mod robustness;
