//! The telemetry log (`--tlog FILE`): every MAVLink frame of the ground-station links, both
//! directions, as QGroundControl and MAVProxy write it: per frame an 8-byte big-endian Unix
//! time in µs, then the raw frame (signature included). pymavlink reads it
//! (`mavlogdump.py FILE`).
//!
//! The I/O thread appends frames to a [`TlogBatch`] (one per datagram, TCP read or outgoing
//! batch) and hands it to the writer thread through a bounded queue; a batch that finds the
//! queue full is dropped and its frames counted, so a slow disk never holds up the links.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;

/// Batches queued for the writer, at most.
pub const QUEUE: usize = 1024;
/// The writer's buffer.
const WRITE_BUFFER: usize = 1 << 16;

/// Frames of one moment, encoded as tlog records.
#[derive(Debug, Default)]
pub struct TlogBatch {
    bytes: Vec<u8>,
    frames: u64,
}

impl TlogBatch {
    /// Appends one frame stamped `unix_usec`.
    pub fn push_at(&mut self, unix_usec: u64, frame: &[u8]) {
        self.bytes.extend_from_slice(&unix_usec.to_be_bytes());
        self.bytes.extend_from_slice(frame);
        self.frames += 1;
    }

    /// Appends one frame stamped now.
    pub fn push(&mut self, frame: &[u8]) {
        self.push_at(unix_usec_now(), frame);
    }

    pub fn is_empty(&self) -> bool {
        self.frames == 0
    }
}

/// The wall clock as Unix time, µs (0 before 1970).
fn unix_usec_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_micros() as u64)
}

#[derive(Debug, Default)]
struct Counts {
    written: AtomicU64,
    dropped: AtomicU64,
}

/// The handle the links record through (cheap to clone).
#[derive(Clone, Debug)]
pub struct Tlog {
    tx: SyncSender<TlogBatch>,
    counts: Arc<Counts>,
}

impl Tlog {
    /// Queues `batch` for the writer; dropped and counted when the queue is full.
    pub fn record(&self, batch: TlogBatch) {
        if batch.is_empty() {
            return;
        }
        let frames = batch.frames;
        match self.tx.try_send(batch) {
            Ok(()) => {}
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.counts.dropped.fetch_add(frames, Ordering::Relaxed);
            }
        }
    }
}

/// The writer thread; [`TlogWriter::finish`] waits for it once every [`Tlog`] is gone.
pub struct TlogWriter {
    path: PathBuf,
    counts: Arc<Counts>,
    thread: std::thread::JoinHandle<std::io::Result<()>>,
}

/// Creates (truncates) `path` and starts its writer thread.
pub fn start(path: &Path) -> std::io::Result<(Tlog, TlogWriter)> {
    let file = std::fs::File::create(path)
        .map_err(|e| std::io::Error::new(e.kind(), format!("--tlog {}: {e}", path.display())))?;
    let (tx, rx) = mpsc::sync_channel(QUEUE);
    let counts = Arc::new(Counts::default());
    let c = Arc::clone(&counts);
    let thread = std::thread::Builder::new().name("tlog".into()).spawn(move || write_all(file, &rx, &c))?;
    Ok((Tlog { tx, counts: Arc::clone(&counts) }, TlogWriter { path: path.to_path_buf(), counts, thread }))
}

/// Writes every batch until the last sender is gone, flushing whenever the queue is empty.
fn write_all(file: std::fs::File, rx: &Receiver<TlogBatch>, counts: &Counts) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::with_capacity(WRITE_BUFFER, file);
    while let Ok(batch) = rx.recv() {
        out.write_all(&batch.bytes)?;
        counts.written.fetch_add(batch.frames, Ordering::Relaxed);
        while let Ok(more) = rx.try_recv() {
            out.write_all(&more.bytes)?;
            counts.written.fetch_add(more.frames, Ordering::Relaxed);
        }
        out.flush()?;
    }
    out.flush()?;
    out.into_inner().map_err(std::io::IntoInnerError::into_error)?.sync_all()
}

impl TlogWriter {
    /// Waits for the writer (every [`Tlog`] must be dropped first) and reports the counts.
    pub fn finish(self) -> anyhow::Result<()> {
        let result = self.thread.join().map_err(|_| anyhow::anyhow!("the tlog writer panicked"))?;
        result.map_err(|e| anyhow::anyhow!("--tlog {}: {e}", self.path.display()))?;
        tracing::info!(
            "autopilot: tlog {}: {} frames written, {} dropped (queue full)",
            self.path.display(),
            self.counts.written.load(Ordering::Relaxed),
            self.counts.dropped.load(Ordering::Relaxed)
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_a_big_endian_time_then_the_frame_and_all_reach_the_file() {
        let path = std::env::temp_dir().join(format!("tlog-test-{}.tlog", std::process::id()));
        let (tlog, writer) = start(&path).unwrap();
        let mut b = TlogBatch::default();
        b.push_at(0x0102_0304_0506_0708, &[0xFD, 9, 9]);
        b.push_at(1, &[0xFE]);
        tlog.record(b);
        tlog.record(TlogBatch::default());
        drop(tlog);
        writer.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes, [1, 2, 3, 4, 5, 6, 7, 8, 0xFD, 9, 9, 0, 0, 0, 0, 0, 0, 0, 1, 0xFE]);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_full_queue_drops_and_counts_whole_batches() {
        let (tx, _rx) = mpsc::sync_channel(1);
        let tlog = Tlog { tx, counts: Arc::default() };
        for _ in 0..3 {
            let mut b = TlogBatch::default();
            b.push(&[1, 2]);
            b.push(&[3]);
            tlog.record(b);
        }
        assert_eq!(tlog.counts.dropped.load(Ordering::Relaxed), 4);
    }
}
