//! What the city-scale benches share: the city's scenario and the process's memory figures.

/// The benchmark city's scenario (`benches/city-20km.toml`).
pub const CITY_TOML: &str = include_str!("../city-20km.toml");

/// A `/proc/self/status` figure in KiB (`VmRSS:`, `VmHWM:`), 0 where it cannot be read.
pub fn status_kib(key: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .unwrap_or_default()
        .lines()
        .find(|l| l.starts_with(key))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}
