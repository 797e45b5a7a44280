//! Integration tests: they run the real `riskroute` binary (one test binary, ripgrep-style).

mod util;

mod experiment;
mod risk_map;
