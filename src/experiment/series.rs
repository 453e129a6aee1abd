//! Recorded time series of one closed-loop run, at a fixed output interval.

use crate::control::V3;
use std::io::Write;
use std::path::Path;

/// One output sample. Angles in rad, rates in rad/s, paper frame (NWU / FLU).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// t, s.
    pub t: f64,
    /// η1 and η1d, m.
    pub position: V3,
    pub position_d: V3,
    /// η2 and η2d = (φd, θd, ψd).
    pub euler: V3,
    pub euler_d: V3,
    /// ν2 and ν2d.
    pub rates: V3,
    pub rates_d: V3,
    /// τ, N·m, and u, N.
    pub torque: V3,
    pub thrust: f64,
    /// Effective estimates θ̂1 (→ w1), θ̂2 (→ l, follows w2), θ̂3 (→ I_M); for ASMC θ̂2 holds K̂.
    pub est_w1: V3,
    pub est_w2: V3,
    pub est_w3: V3,
    /// The true values at this instant: w1, w2(t), I_M(t).
    pub true_w1: V3,
    pub true_w2: V3,
    pub true_inertia: V3,
}

/// A recorded run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    /// Short label, e.g. "ecaa".
    pub label: String,
    pub samples: Vec<Sample>,
}

const HEADER: &str =
    "t,x,y,z,x_d,y_d,z_d,phi,theta,psi,phi_d,theta_d,psi_d,p,q,r,p_d,q_d,r_d,tau_p,tau_q,tau_r,thrust,\
est_w1_p,est_w1_q,est_w1_r,est_w2_p,est_w2_q,est_w2_r,est_w3_p,est_w3_q,est_w3_r,\
true_w1_p,true_w1_q,true_w1_r,true_w2_p,true_w2_q,true_w2_r,true_i_x,true_i_y,true_i_z";

impl TimeSeries {
    /// Writes the series as CSV (header above; one row per sample; `{:e}`-free shortest
    /// round-trip decimal so that identical runs give identical files).
    pub fn write_csv(&self, w: &mut impl Write) -> std::io::Result<()> {
        writeln!(w, "{HEADER}")?;
        for s in &self.samples {
            let mut row = String::with_capacity(512);
            row.push_str(&s.t.to_string());
            for v in [&s.position, &s.position_d, &s.euler, &s.euler_d, &s.rates, &s.rates_d, &s.torque] {
                for x in v.iter() {
                    row.push(',');
                    row.push_str(&x.to_string());
                }
            }
            row.push(',');
            row.push_str(&s.thrust.to_string());
            for v in [&s.est_w1, &s.est_w2, &s.est_w3, &s.true_w1, &s.true_w2, &s.true_inertia] {
                for x in v.iter() {
                    row.push(',');
                    row.push_str(&x.to_string());
                }
            }
            writeln!(w, "{row}")?;
        }
        Ok(())
    }

    /// Writes the CSV atomically (temporary file in the same directory, then rename).
    pub fn save_csv(&self, path: &Path) -> std::io::Result<()> {
        crate::fsutil::write_atomically(path, |w| self.write_csv(w))
    }
}
