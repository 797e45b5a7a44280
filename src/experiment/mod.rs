//! The paper's experiments (SPEC §6; paper §5, Tables 1–4, Figs. 12–14) as library functions:
//! random urban patterns, planner runs with timing, statistics and plots. Pure: no file or
//! terminal I/O (the `riskroute experiment` command prints the tables and writes the files);
//! progress is reported through a callback.
//!
//! Results and the exact commands that produced them: `src/experiment/README.md`.

pub mod patterns;
pub mod plot;
pub mod run;
pub mod stats;

/// The paper's published figures, printed beside ours.
pub mod paper {
    /// Table 1 (Dijkstra, ACO, EDA-RA*, EDA-FRA*): risk index, distance km, time s.
    pub const TABLE1: [(&str, f64, f64, f64); 4] = [
        ("Dijkstra", 1102.60, 9.73, 3806.21),
        ("ACO", 1119.32, 9.85, 29916.15),
        ("EDA-RA*", 1126.26, 10.11, 984.87),
        ("EDA-FRA*", 1153.07, 9.53, 116.22),
    ];
    /// Table 2 (Path1–Path4): risk index, distance km.
    pub const TABLE2: [(&str, f64, f64); 4] = [
        ("Path1", 1698.25, 8.35),
        ("Path2", 1296.02, 10.22),
        ("Path3", 1195.18, 10.01),
        ("Path4", 1153.10, 9.53),
    ];
    /// Table 3: n, mean and variance of the mitigated and unmitigated groups, and the 95 % CI.
    pub const TABLE3_MITIGATED: (f64, f64) = (18584.0, 1594657.0);
    /// Table 3, unmitigated group (mean, variance).
    pub const TABLE3_UNMITIGATED: (f64, f64) = (32831.0, 4859067.0);
    /// Table 3's 95 % confidence interval of the mitigation.
    pub const TABLE3_CI: (f64, f64) = (0.4264, 0.4415);
    /// Table 4 (Dijkstra, EDA-RA*, EDA-FRA*): cost ratio, sd, distance ratio, sd, time s,
    /// time ratio.
    pub const TABLE4: [(&str, f64, f64, f64, f64, f64, f64); 3] = [
        ("Dijkstra", 1.0, 0.0, 1.0, 0.0, 4120.35, 1.0),
        ("EDA-RA*", 1.0276, 0.0129, 0.9983, 0.0218, 993.68, 0.2412),
        ("EDA-FRA*", 1.0547, 0.0254, 0.9960, 0.0429, 85.24, 0.0207),
    ];
}
