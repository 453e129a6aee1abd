//! The per-step CSV (`--log FILE`): the autopilot's measured state and commands at every
//! lockstep step, written by its own thread.
//!
//! Columns (the paper's frames: North-West-Up inertial, Forward-Left-Up body):
//! `t` (s), `x,y,z` (m), `vx,vy,vz` (m/s), `phi,theta,psi` (rad), `p,q,r` (rad/s), `thrust` (N),
//! `tau_p,tau_q,tau_r` (N·m), `p_d,q_d,r_d` (the commanded rates ν2d, rad/s). Numbers use
//! Rust's shortest round-trip formatting, so a log is a pure function of the flight: the same
//! at any `--speed`.
//!
//! The truth log (`--truth FILE`) is the same machinery with the plant's truth report
//! ([`crate::link::sim::SimTruth`]): `t` (s), `ix,iy,iz` (the true inertia, kg·m²),
//! `w2_p,w2_q,w2_r` (the true disturbance w2(t), rad/s², Forward-Left-Up), one row per step
//! that carried a report ([`TRUTH_HEADER`]).
//!
//! The lockstep thread only formats rows into a buffer; full buffers go through a bounded
//! queue to the writer thread. Nothing is dropped: if the disk falls a whole queue behind, the
//! lockstep thread waits for it (backpressure) rather than lose rows.

use crate::control::{CascadeOutput, Measurement};
use std::fmt::Write as _;
use std::io::Write;
use std::path::Path;
use std::sync::mpsc::{sync_channel, SyncSender};
use std::thread::JoinHandle;

/// The CSV header line.
pub const HEADER: &str = "t,x,y,z,vx,vy,vz,phi,theta,psi,p,q,r,thrust,tau_p,tau_q,tau_r,p_d,q_d,r_d";
/// The truth log's header line.
pub const TRUTH_HEADER: &str = "t,ix,iy,iz,w2_p,w2_q,w2_r";
/// Bytes formatted before a buffer goes to the writer.
const CHUNK: usize = 1 << 16;
/// Buffers in flight, at most (then the lockstep thread waits).
const QUEUE: usize = 16;

/// An open step log.
pub struct StepLog {
    chunk: String,
    tx: Option<SyncSender<String>>,
    writer: Option<JoinHandle<std::io::Result<()>>>,
}

impl StepLog {
    /// Creates `path` and starts its writer thread.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Self::open(path, HEADER)
    }

    /// Creates the truth log `path` ([`TRUTH_HEADER`], rows by [`Self::truth_row`]).
    pub fn create_truth(path: &Path) -> std::io::Result<Self> {
        Self::open(path, TRUTH_HEADER)
    }

    fn open(path: &Path, header: &str) -> std::io::Result<Self> {
        let file = std::fs::File::create(path)?;
        let (tx, rx) = sync_channel::<String>(QUEUE);
        let writer = std::thread::Builder::new().name("step-log".into()).spawn(move || {
            let mut out = std::io::BufWriter::new(file);
            for chunk in rx {
                out.write_all(chunk.as_bytes())?;
            }
            out.flush()
        })?;
        let mut chunk = String::with_capacity(CHUNK + 512);
        chunk.push_str(header);
        chunk.push('\n');
        Ok(Self { chunk, tx: Some(tx), writer: Some(writer) })
    }

    /// Appends the row of step `time_usec`.
    #[allow(clippy::let_underscore_must_use)] // `write!` to a String cannot fail
    pub fn row(&mut self, time_usec: u64, m: &Measurement, o: &CascadeOutput) {
        let t = time_usec as f64 * 1e-6;
        let _ = write!(self.chunk, "{t}");
        for v in [m.position, m.velocity, m.euler, m.rates].iter().flat_map(|v| v.iter()) {
            let _ = write!(self.chunk, ",{v}");
        }
        let _ = write!(self.chunk, ",{}", o.thrust);
        for v in o.torque.iter().chain(o.rate_command.iter()) {
            let _ = write!(self.chunk, ",{v}");
        }
        self.chunk.push('\n');
        if self.chunk.len() >= CHUNK {
            self.hand_over();
        }
    }

    /// Appends a row of the plant's truth report.
    #[allow(clippy::let_underscore_must_use)] // `write!` to a String cannot fail
    pub fn truth_row(&mut self, truth: &crate::link::sim::SimTruth) {
        let _ = write!(self.chunk, "{}", truth.time_usec as f64 / 1e6);
        for v in truth.inertia.iter().chain(truth.disturbance.iter()) {
            let _ = write!(self.chunk, ",{v}");
        }
        self.chunk.push('\n');
        if self.chunk.len() >= CHUNK {
            self.hand_over();
        }
    }

    fn hand_over(&mut self) {
        let chunk = std::mem::replace(&mut self.chunk, String::with_capacity(CHUNK + 512));
        if let Some(tx) = &self.tx {
            if tx.send(chunk).is_err() {
                // The writer stopped on an error; `finish` reports it.
                self.tx = None;
            }
        }
    }

    /// Writes what is left, waits for the writer and reports its first error.
    pub fn finish(mut self) -> std::io::Result<()> {
        self.hand_over();
        self.tx = None;
        match self.writer.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(std::io::Error::other("the step-log writer panicked")),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::V3;

    #[test]
    fn rows_round_trip_exactly_through_the_writer_thread() {
        let path = std::env::temp_dir().join(format!("steplog-test-{}.csv", std::process::id()));
        let mut log = StepLog::create(&path).unwrap();
        let m = Measurement { position: V3::new(0.1, -1.0 / 3.0, 1e-300), ..Default::default() };
        let o = CascadeOutput { thrust: 23.52, ..Default::default() };
        for k in 0..5000 {
            log.row(k * 1000, &m, &o);
        }
        log.finish().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some(HEADER));
        let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        assert_eq!(rows.len(), 5000);
        assert_eq!(rows[4999][0], 4.999);
        assert_eq!((rows[7][2], rows[7][3], rows[7][13]), (-1.0 / 3.0, 1e-300, 23.52));
        assert!(rows.iter().all(|r| r.len() == 20));
    }
}
