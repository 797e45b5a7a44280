//! The paper's published figures (§5, Tables 1–4), printed beside ours and used for the quality
//! bars. Ratios are fractions (1.0276 is 102.76 %), as published (not recomputed from the
//! rounded values).

use super::stats::{Interval, SampleSummary};

/// One planner's column of Table 1 (the paper's default city, MATLAB).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table1Column {
    /// The planner's name.
    pub planner: &'static str,
    /// Risk cost index of its path (the paper's scale, not ours).
    pub risk_index: f64,
    /// Path length, km.
    pub distance_km: f64,
    /// Computation time, s.
    pub time_s: f64,
}

/// Table 1: Dijkstra, ACO, EDA-RA*, EDA-FRA*.
pub const TABLE1: [Table1Column; 4] = [
    Table1Column {
        planner: "Dijkstra",
        risk_index: 1102.60,
        distance_km: 9.73,
        time_s: 3806.21,
    },
    Table1Column {
        planner: "ACO",
        risk_index: 1119.32,
        distance_km: 9.85,
        time_s: 29916.15,
    },
    Table1Column {
        planner: "EDA-RA*",
        risk_index: 1126.26,
        distance_km: 10.11,
        time_s: 984.87,
    },
    Table1Column {
        planner: "EDA-FRA*",
        risk_index: 1153.07,
        distance_km: 9.53,
        time_s: 116.22,
    },
];

/// One path's column of Table 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table2Column {
    /// "Path1" … "Path4".
    pub path: &'static str,
    /// Risk cost index on the full map.
    pub risk_index: f64,
    /// Travel distance, km.
    pub distance_km: f64,
    /// Risk index / Path1's, as published.
    pub risk_ratio: f64,
    /// Distance / Path1's, as published.
    pub distance_ratio: f64,
}

/// Table 2: Path1 (no risk), Path2 (fatality), Path3 (fatality + property), Path4 (all three).
pub const TABLE2: [Table2Column; 4] = [
    Table2Column {
        path: "Path1",
        risk_index: 1698.25,
        distance_km: 8.35,
        risk_ratio: 1.0,
        distance_ratio: 1.0,
    },
    Table2Column {
        path: "Path2",
        risk_index: 1296.02,
        distance_km: 10.22,
        risk_ratio: 0.7632,
        distance_ratio: 1.2232,
    },
    Table2Column {
        path: "Path3",
        risk_index: 1195.18,
        distance_km: 10.01,
        risk_ratio: 0.7038,
        distance_ratio: 1.1988,
    },
    Table2Column {
        path: "Path4",
        risk_index: 1153.10,
        distance_km: 9.53,
        risk_ratio: 0.6790,
        distance_ratio: 1.1408,
    },
];

/// Table 3: the two groups' statistics and the published 95 % interval of the mitigation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table3 {
    /// Group 1, the mitigated (risk-based) risk indices.
    pub mitigated: SampleSummary,
    /// Group 2, the unmitigated (distance-only) risk indices.
    pub unmitigated: SampleSummary,
    /// The published interval of (μ2 − μ1) / x̄2.
    pub ci: Interval,
}

/// Table 3 as published.
pub const TABLE3: Table3 = Table3 {
    mitigated: SampleSummary {
        n: 100,
        mean: 18584.0,
        variance: 1594657.0,
    },
    unmitigated: SampleSummary {
        n: 100,
        mean: 32831.0,
        variance: 4859067.0,
    },
    ci: Interval {
        low: 0.4264,
        high: 0.4415,
    },
};

/// One planner's row of Table 4 (100 random patterns, ratios to Dijkstra on each).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table4Row {
    /// The planner's name.
    pub planner: &'static str,
    /// Mean ratio of the path's total risk cost to Dijkstra's.
    pub cost_ratio: f64,
    /// Its standard deviation.
    pub cost_ratio_sd: f64,
    /// Mean ratio of the path's length to Dijkstra's.
    pub distance_ratio: f64,
    /// Its standard deviation.
    pub distance_ratio_sd: f64,
    /// Mean computation time, s.
    pub time_s: f64,
    /// Mean time / Dijkstra's.
    pub time_ratio: f64,
}

/// Table 4: Dijkstra, EDA-RA*, EDA-FRA*.
pub const TABLE4: [Table4Row; 3] = [TABLE4_DIJKSTRA, TABLE4_EDA_RA, TABLE4_EDA_FRA];

/// Table 4's Dijkstra row.
pub const TABLE4_DIJKSTRA: Table4Row = Table4Row {
    planner: "Dijkstra",
    cost_ratio: 1.0,
    cost_ratio_sd: 0.0,
    distance_ratio: 1.0,
    distance_ratio_sd: 0.0,
    time_s: 4120.35,
    time_ratio: 1.0,
};

/// Table 4's EDA-RA* row (its cost ratio is our quality bar for EDA-RA*).
pub const TABLE4_EDA_RA: Table4Row = Table4Row {
    planner: "EDA-RA*",
    cost_ratio: 1.0276,
    cost_ratio_sd: 0.0129,
    distance_ratio: 0.9983,
    distance_ratio_sd: 0.0218,
    time_s: 993.68,
    time_ratio: 0.2412,
};

/// Table 4's EDA-FRA* row (its cost ratio is our quality bar for EDA-FRA*).
pub const TABLE4_EDA_FRA: Table4Row = Table4Row {
    planner: "EDA-FRA*",
    cost_ratio: 1.0547,
    cost_ratio_sd: 0.0254,
    distance_ratio: 0.9960,
    distance_ratio_sd: 0.0429,
    time_s: 85.24,
    time_ratio: 0.0207,
};

#[cfg(test)]
mod tests {
    use super::*;

    /// The published ratios agree with the published values to their rounding (a typo in a
    /// constant shows here).
    #[test]
    fn published_ratios_match_published_values() {
        for c in TABLE2 {
            let p1 = TABLE2[0];
            assert!(
                (c.risk_index / p1.risk_index - c.risk_ratio).abs() < 1e-4,
                "{c:?}"
            );
            // Table 2's distance ratios come from unrounded distances (8.35 km is rounded).
            assert!(
                (c.distance_km / p1.distance_km - c.distance_ratio).abs() < 2e-3,
                "{c:?}"
            );
        }
        for r in TABLE4 {
            assert!(
                (r.time_s / TABLE4_DIJKSTRA.time_s - r.time_ratio).abs() < 1e-4,
                "{r:?}"
            );
        }
        assert_eq!(TABLE1.map(|c| c.planner)[0], TABLE4[0].planner);
    }
}
