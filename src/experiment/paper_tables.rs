//! The numbers the paper reports (Tables 2-5), printed beside ours.

/// Per axis p, q, r and the average (fitness) or total (effort).
pub type Row4 = [f64; 4];

/// Table 2: fitness (%), scenario 1. (ASMC, ECAA, New).
pub const TABLE2_FITNESS_S1: [(&str, Row4); 3] = [
    ("asmc", [98.8427, 96.7089, 94.3836, 96.6451]),
    ("ecaa", [99.4601, 98.4171, 94.3892, 97.4221]),
    ("new", [98.9904, 98.6254, 96.4960, 98.0373]),
];

/// Table 3: "total effort of τ", scenario 1 (the paper does not define it; its per-axis ratios
/// fit ∫τ² dt over [0, 7] s best).
/// The printed totals are about 31 above the sums of the rows for New and ASMC.
pub const TABLE3_EFFORT_S1: [(&str, Row4); 3] = [
    ("asmc", [3.0323e4, 4.5003e4, 17.4044, 7.5374e4]),
    ("ecaa", [8.6303, 1.0896e3, 7.0189, 1.1052e3]),
    ("new", [8.2457, 449.8616, 7.0709, 496.0806]),
];

/// Table 4: fitness (%), scenario 2 (w2 × 1.5).
pub const TABLE4_FITNESS_S2: [(&str, Row4); 2] =
    [("ecaa", [99.2983, 98.1818, 91.5158, 96.3319]), ("new", [97.7358, 98.5850, 93.0648, 96.4619])];

/// Table 5: effort, scenario 2.
pub const TABLE5_EFFORT_S2: [(&str, Row4); 2] =
    [("ecaa", [42.8333, 1.6363e4, 7.0358, 1.6413e4]), ("new", [9.9299, 1.8858e3, 7.7456, 1.9344e3])];

/// The paper's value for a table, controller and row (0..4), if it reports one.
pub fn lookup(table: &[(&str, Row4)], controller: &str, row: usize) -> Option<f64> {
    table.iter().find(|(c, _)| *c == controller).map(|(_, r)| r[row])
}
