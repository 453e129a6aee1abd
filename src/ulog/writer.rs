//! The ULog writer thread: files are created, written, synced and closed here, never on the
//! lockstep thread, which only hands over encoded buffers.
//!
//! The queue is bounded for data: at most [`QUEUE_CHUNKS`] buffers of [`CHUNK`] bytes wait
//! for the disk (16 MiB: seconds of a full-rate log at any speed). When it is full,
//! [`Writer::chunk`] refuses the buffer and the caller drops its data, as PX4's logger does,
//! writing a dropout (`O`) message in its place; the lockstep thread never waits for the
//! disk. Starting and stopping a file are never refused (they are rare and small).

use super::files::create_log_file;
use std::fs::File;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{channel, sync_channel, Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Bytes encoded before a buffer goes to the writer.
pub const CHUNK: usize = 1 << 16;
/// Room past [`CHUNK`] in a buffer, so that the record that crosses it does not reallocate.
pub const CHUNK_SLACK: usize = 1 << 12;
/// Data buffers waiting for the disk, at most.
pub const QUEUE_CHUNKS: usize = 256;
/// Empty buffers kept for reuse.
const RECYCLED: usize = 8;

/// What the lockstep thread sends.
enum Job {
    /// Open a new file (closing any open one) and write `head` (header and definitions).
    Start { unix_usec: u64, dirs_max: usize, head: Vec<u8> },
    /// Append to the open file.
    Chunk(Vec<u8>),
    /// Flush, sync and close the open file.
    Stop,
}

/// What the writer thread shares.
#[derive(Default)]
struct Shared {
    /// Data buffers queued and not yet written.
    queued: AtomicUsize,
    /// The file being written, if any.
    current: Mutex<Option<PathBuf>>,
    /// Bytes written to files so far.
    written: AtomicUsize,
}

/// The sending end, owned by the lockstep thread.
pub struct Writer {
    tx: Option<Sender<Job>>,
    recycled: Receiver<Vec<u8>>,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl Writer {
    /// Starts the writer thread; files go under `log_dir` ([`super::files`]).
    pub fn spawn(log_dir: PathBuf) -> std::io::Result<Self> {
        let (tx, rx) = channel::<Job>();
        let (recycle_tx, recycled) = sync_channel(RECYCLED);
        let shared = Arc::new(Shared::default());
        let s = shared.clone();
        let thread =
            std::thread::Builder::new().name("ulog".into()).spawn(move || run(&log_dir, &rx, &recycle_tx, &s))?;
        Ok(Self { tx: Some(tx), recycled, shared, thread: Some(thread) })
    }

    fn send(&self, job: Job) {
        // A stopped writer (it panicked) loses the log, never the flight.
        if let Some(tx) = &self.tx {
            if tx.send(job).is_err() {
                tracing::warn!("ulog: the writer thread has stopped; the log is lost");
            }
        }
    }

    /// Starts a file: `head` is its header and definitions.
    pub fn start(&self, unix_usec: u64, dirs_max: usize, head: Vec<u8>) {
        self.send(Job::Start { unix_usec, dirs_max, head });
    }

    /// Queues a data buffer; gives it back when the queue is full (its data is to be
    /// dropped).
    pub fn chunk(&self, buf: Vec<u8>) -> Result<(), Vec<u8>> {
        if self.shared.queued.load(Ordering::Acquire) >= QUEUE_CHUNKS {
            return Err(buf);
        }
        self.shared.queued.fetch_add(1, Ordering::AcqRel);
        self.send(Job::Chunk(buf));
        Ok(())
    }

    /// Makes the queue look full (or not): the dropout tests.
    #[cfg(test)]
    pub fn saturate(&self, full: bool) {
        if full {
            self.shared.queued.fetch_add(QUEUE_CHUNKS, Ordering::AcqRel);
        } else {
            self.shared.queued.fetch_sub(QUEUE_CHUNKS, Ordering::AcqRel);
        }
    }

    /// Closes the file.
    pub fn stop(&self) {
        self.send(Job::Stop);
    }

    /// An empty buffer (one the writer gave back, or a new one).
    pub fn buffer(&self) -> Vec<u8> {
        self.recycled.try_recv().unwrap_or_else(|_| Vec::with_capacity(CHUNK + CHUNK_SLACK))
    }

    /// The file being written now (None between logs).
    pub fn current(&self) -> Option<PathBuf> {
        self.shared.current.lock().map_or(None, |c| c.clone())
    }

    /// Bytes written to files so far.
    pub fn written(&self) -> usize {
        self.shared.written.load(Ordering::Relaxed)
    }

    /// Closes the open file and waits for the writer.
    pub fn finish(&mut self) {
        self.tx = None;
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                tracing::warn!("ulog: the writer thread panicked");
            }
        }
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        self.finish();
    }
}

/// The open file.
struct Open {
    path: PathBuf,
    file: File,
    /// A write failed: the rest of this file is skipped (reported once).
    failed: bool,
}

impl Open {
    fn write(&mut self, bytes: &[u8], shared: &Shared) {
        if self.failed {
            return;
        }
        match self.file.write_all(bytes) {
            Ok(()) => {
                shared.written.fetch_add(bytes.len(), Ordering::Relaxed);
            }
            Err(e) => {
                tracing::warn!("ulog: writing {}: {e}; the rest of this log is lost", self.path.display());
                self.failed = true;
            }
        }
    }

    fn close(self, shared: &Shared) {
        if let Err(e) = self.file.sync_data() {
            tracing::warn!("ulog: syncing {}: {e}", self.path.display());
        }
        if let Ok(mut c) = shared.current.lock() {
            *c = None;
        }
    }
}

/// The writer thread: until the lockstep thread drops its end.
fn run(log_dir: &std::path::Path, rx: &Receiver<Job>, recycle: &SyncSender<Vec<u8>>, shared: &Shared) {
    let mut open: Option<Open> = None;
    for job in rx {
        match job {
            Job::Start { unix_usec, dirs_max, head } => {
                if let Some(o) = open.take() {
                    o.close(shared);
                }
                match create_log_file(log_dir, unix_usec, dirs_max) {
                    Ok((path, file)) => {
                        if let Ok(mut c) = shared.current.lock() {
                            *c = Some(path.clone());
                        }
                        let mut o = Open { path, file, failed: false };
                        o.write(&head, shared);
                        open = Some(o);
                    }
                    Err(e) => tracing::warn!("ulog: creating a log under {}: {e}", log_dir.display()),
                }
            }
            Job::Chunk(mut buf) => {
                if let Some(o) = open.as_mut() {
                    o.write(&buf, shared);
                }
                shared.queued.fetch_sub(1, Ordering::AcqRel);
                buf.clear();
                // Full: the buffer is freed instead.
                let _unused = recycle.try_send(buf);
            }
            Job::Stop => {
                if let Some(o) = open.take() {
                    o.close(shared);
                }
            }
        }
    }
    if let Some(o) = open.take() {
        o.close(shared);
    }
}
