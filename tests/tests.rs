//! Integration tests: they run the real `riskroute` binary (one test binary, ripgrep-style).

mod fake_udp;
mod util;

mod experiment;
mod flight;
mod inputs;
mod link_upload;
mod plan;
mod real_city;
mod report;
mod risk_map;
mod robustness;
