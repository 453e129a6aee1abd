//! The `--log` CSV: ground truth in the paper's frame (NWU/FLU), one row for the initial state
//! and one after each lockstep step.
//!
//! Columns `t,x,y,z,vx,vy,vz,phi,theta,psi,p,q,r`; numbers use Rust's shortest round-trip
//! formatting (`{}`), so the file is a pure function of the scenario, the seed and the
//! actuator answers: independent of `--speed` and of the machine's timing.

use plant::PlantState;
use std::io::{self, BufWriter, Write};

/// The CSV header line.
pub const HEADER: &str = "t,x,y,z,vx,vy,vz,phi,theta,psi,p,q,r";

/// A buffered truth log.
pub struct TruthLog<W: Write> {
    out: BufWriter<W>,
}

impl<W: Write> TruthLog<W> {
    /// Wraps `out` and writes the header.
    pub fn new(out: W) -> io::Result<Self> {
        let mut out = BufWriter::with_capacity(1 << 16, out);
        writeln!(out, "{HEADER}")?;
        Ok(Self { out })
    }

    /// Appends the state at sim time `t` (s).
    pub fn row(&mut self, t: f64, s: &PlantState) -> io::Result<()> {
        let (p, v, e, w) = (&s.position, &s.velocity, &s.euler, &s.rates);
        writeln!(
            self.out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{}",
            t, p.x, p.y, p.z, v.x, v.y, v.z, e.x, e.y, e.z, w.x, w.y, w.z
        )
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn rows_round_trip_exactly() {
        let mut buf = Vec::new();
        let s = PlantState { position: Vector3::new(0.1, -1.0 / 3.0, 1e-300), ..Default::default() };
        {
            let mut log = TruthLog::new(&mut buf).unwrap();
            log.row(0.001, &s).unwrap();
            log.flush().unwrap();
        }
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(HEADER));
        let row: Vec<f64> = lines.next().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(row.len(), 13);
        assert_eq!(row[0], 0.001);
        assert_eq!(row[2], -1.0 / 3.0);
        assert_eq!(row[3], 1e-300);
    }
}
