//! Log download, the I/O thread's side: it owns `<log-dir>/log`, carries out the core's
//! [`LogRequest`]s and answers the client itself, so that the thousands of LOG_DATA messages of a
//! download never pass through the lockstep thread. What to answer is decided by the pure
//! [`log_list`]; this file does the file work, always on tokio's blocking pool (directory
//! scans, reads, deletes), and streams the bytes.
//!
//! Streaming: the bytes of a request go out in bursts of [`BURST_BYTES`] (MAVSDK's and QGC's
//! download chunk, 512 LOG_DATA messages: about 56 kB on the wire, well inside a client's
//! default 208 kB UDP receive buffer). Clients that ask chunk by chunk (MAVSDK, QGC) get each
//! chunk at once in one burst, and pace the transfer themselves; a request for more (count
//! 0xFFFFFFFF, as MAVProxy asks) gets a burst every [`BURST_GAP`], about 4.6 MB/s (PX4 SITL's
//! links run at 4 MB/s), so a slower reader is not flooded. A new request of any kind ends
//! the transfer running (as PX4), and stale reads of an ended transfer are dropped
//! (`generation`). MAVSDK and QGC re-request the bins they missed.

use crate::link::ground::outbox::status_text;
use crate::link::ground::services::log_list::{
    self, chunks, no_data, plan_unlisted, DataPlan, Listing, LogFile, LOGS_SUBDIR, LOG_EXTENSION,
};
use crate::link::ground::services::logs::{LogOp, LogRequest};
use crate::link::ground::{Dest, Frame, Outgoing, Route};
use mavlink::dialects::common::{MavMessage, MavSeverity};
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;

/// The bytes of one burst: 512 LOG_DATA messages.
pub const BURST_BYTES: u32 = 512 * log_list::LOG_DATA_LEN as u32;
/// The pause between two bursts of one request.
pub const BURST_GAP: Duration = Duration::from_millis(10);
/// Results of blocking work not yet taken by the shell, at most.
pub const WORK_QUEUE: usize = 16;

/// The result of blocking work, for the shell's loop ([`LogServer::done`]).
#[derive(Debug)]
pub enum LogWork {
    Listed {
        route: Route,
        start: u16,
        end: u16,
        result: Result<Vec<LogFile>, String>,
    },
    Read {
        generation: u64,
        /// The file (opened for the first burst) and the bytes read.
        result: std::io::Result<(Arc<File>, Vec<u8>)>,
    },
    Erased {
        route: Route,
        result: Result<usize, String>,
    },
}

/// The request being streamed.
#[derive(Debug)]
struct Transfer {
    route: Route,
    id: u16,
    /// The next byte to send and the end of the request (within the listed size).
    next: u32,
    end: u32,
}

/// The log service of the I/O thread.
pub struct LogServer {
    /// `<log-dir>/log`.
    root: PathBuf,
    /// The snapshot of the last LOG_REQUEST_LIST (ids and sizes).
    listing: Option<Listing>,
    /// The open file of a log (kept from request to request of the same log).
    open: Option<(u16, Arc<File>)>,
    transfer: Option<Transfer>,
    /// Bumped by every request: reads of an ended transfer are dropped.
    generation: u64,
    work: mpsc::Sender<LogWork>,
}

/// A reply to `route`.
fn reply(route: Route, msg: MavMessage) -> Outgoing {
    Outgoing { dest: Dest::Reply(route), frame: Frame::Message(Box::new(msg)) }
}

impl LogServer {
    /// The service of the logs under `log_dir`; results of its blocking work go to `work`.
    pub fn new(log_dir: &Path, work: mpsc::Sender<LogWork>) -> Self {
        Self { root: log_dir.join(LOGS_SUBDIR), listing: None, open: None, transfer: None, generation: 0, work }
    }

    /// A request from the core: the frames to send now; any file work is started.
    pub fn request(&mut self, req: LogRequest) -> Vec<Outgoing> {
        self.generation += 1;
        self.transfer = None;
        match req.op {
            LogOp::List { start, end } => {
                let root = self.root.clone();
                self.blocking(move || LogWork::Listed { route: req.route, start, end, result: scan(&root) });
                Vec::new()
            }
            LogOp::Data { id, ofs, count } => {
                let plan = self.listing.as_ref().map_or_else(|| plan_unlisted(id, ofs), |l| l.plan(id, ofs, count));
                self.data(req.route, plan)
            }
            LogOp::End => Vec::new(),
            LogOp::Erase => {
                self.listing = None;
                self.open = None;
                let root = self.root.clone();
                self.blocking(move || LogWork::Erased { route: req.route, result: erase(&root) });
                Vec::new()
            }
        }
    }

    /// Starts answering a LOG_REQUEST_DATA.
    fn data(&mut self, route: Route, plan: DataPlan) -> Vec<Outgoing> {
        match plan {
            DataPlan::Refused { id, ofs, why } => refused(route, id, ofs, &why),
            DataPlan::End { id, ofs } => vec![reply(route, MavMessage::LOG_DATA(no_data(id, ofs)))],
            DataPlan::Send { id, range } => {
                if self.open.as_ref().is_some_and(|(open, _)| *open != id) {
                    self.open = None;
                }
                self.transfer = Some(Transfer { route, id, next: range.start, end: range.end });
                self.read_next(None);
                Vec::new()
            }
        }
    }

    /// Reads the next burst of the transfer, after `pause`.
    fn read_next(&self, pause: Option<Duration>) {
        let (Some(t), Some(listing)) = (&self.transfer, &self.listing) else { return };
        let Some(log) = listing.get(t.id) else { return };
        let (path, ofs, len) = (log.path.clone(), t.next, (t.end - t.next).min(BURST_BYTES));
        let file = self.open.as_ref().map(|(_, f)| Arc::clone(f));
        let generation = self.generation;
        self.blocking(move || {
            if let Some(p) = pause {
                std::thread::sleep(p);
            }
            let result = file.map_or_else(|| File::open(&path).map(Arc::new), Ok).and_then(|f| {
                let bytes = read_at_most(&f, ofs, len)?;
                Ok((f, bytes))
            });
            LogWork::Read { generation, result }
        });
    }

    /// Runs `work` on the blocking pool; its result comes back through the work queue.
    fn blocking(&self, work: impl FnOnce() -> LogWork + Send + 'static) {
        let tx = self.work.clone();
        tokio::task::spawn_blocking(move || {
            // Refused only when the shell has stopped: no one is left to answer.
            if tx.blocking_send(work()).is_err() {
                tracing::debug!("autopilot: log work finished after the GCS links stopped");
            }
        });
    }

    /// The result of blocking work: the frames to send.
    pub fn done(&mut self, work: LogWork) -> Vec<Outgoing> {
        match work {
            LogWork::Listed { route, start, end, result } => {
                let (listing, mut frames) = match result {
                    Ok(logs) => (Listing::new(logs), Vec::new()),
                    Err(e) => (Listing::default(), vec![warning(route, &format!("Log list: {e}"))]),
                };
                let entries = listing.entries(start, end).into_iter().map(|e| reply(route, MavMessage::LOG_ENTRY(e)));
                frames.splice(0..0, entries);
                self.listing = Some(listing);
                frames
            }
            LogWork::Read { generation, result } if generation == self.generation => self.read_done(result),
            LogWork::Read { .. } => Vec::new(),
            LogWork::Erased { route, result } => {
                let text = match result {
                    Ok(n) => {
                        return vec![reply(
                            route,
                            status_text(MavSeverity::MAV_SEVERITY_INFO, &format!("Erased {n} logs")),
                        )]
                    }
                    Err(e) => format!("Log erase: {e}"),
                };
                vec![warning(route, &text)]
            }
        }
    }

    /// A burst read: its LOG_DATA, and the next burst started.
    fn read_done(&mut self, result: std::io::Result<(Arc<File>, Vec<u8>)>) -> Vec<Outgoing> {
        let Some(t) = self.transfer.as_mut() else { return Vec::new() };
        let (route, id, ofs) = (t.route, t.id, t.next);
        let (file, bytes) = match result {
            Ok(read) => read,
            Err(e) => {
                self.transfer = None;
                self.open = None;
                let why = match e.kind() {
                    std::io::ErrorKind::NotFound => format!("Log {id}: the file is gone"),
                    _ => format!("Log {id}: {e}"),
                };
                return refused(route, id, ofs, &why);
            }
        };
        self.open = Some((id, file));
        let asked = (t.end - t.next).min(BURST_BYTES) as usize;
        if bytes.is_empty() {
            // The file is shorter than listed: its end.
            self.transfer = None;
            return vec![reply(route, MavMessage::LOG_DATA(no_data(id, ofs)))];
        }
        t.next += bytes.len() as u32;
        let frames = chunks(id, ofs, &bytes).map(|d| reply(route, MavMessage::LOG_DATA(d))).collect();
        if t.next < t.end && bytes.len() == asked {
            self.read_next(Some(BURST_GAP));
        } else {
            self.transfer = None;
        }
        frames
    }
}

/// A warning STATUSTEXT to `route`.
fn warning(route: Route, text: &str) -> Outgoing {
    reply(route, status_text(MavSeverity::MAV_SEVERITY_WARNING, text))
}

/// The answer to a LOG_REQUEST_DATA that cannot be served: no data at `ofs`, and why.
fn refused(route: Route, id: u16, ofs: u32, why: &str) -> Vec<Outgoing> {
    tracing::warn!("autopilot: {why}");
    vec![reply(route, MavMessage::LOG_DATA(no_data(id, ofs))), warning(route, why)]
}

/// Up to `len` bytes of `file` from `ofs` (fewer only at its end).
fn read_at_most(file: &File, ofs: u32, len: u32) -> std::io::Result<Vec<u8>> {
    let mut buf = vec![0u8; len as usize];
    let mut filled = 0;
    while filled < buf.len() {
        match file.read_at(&mut buf[filled..], u64::from(ofs) + filled as u64) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    buf.truncate(filled);
    Ok(buf)
}

/// An I/O error of `p`, with its path.
fn at(p: &Path) -> impl Fn(std::io::Error) -> String + '_ {
    move |e| format!("{}: {e}", p.display())
}

/// The `.ulg` files in the date directories under `root` (none when `root` does not exist).
pub fn scan(root: &Path) -> Result<Vec<LogFile>, String> {
    let dirs = match std::fs::read_dir(root) {
        Ok(d) => d,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(at(root)(e)),
    };
    let mut logs = Vec::new();
    for dir in dirs {
        let dir = dir.map_err(at(root))?;
        if !dir.file_type().map_err(at(&dir.path()))?.is_dir() {
            continue;
        }
        let date = dir.file_name().to_string_lossy().into_owned();
        for file in std::fs::read_dir(dir.path()).map_err(at(&dir.path()))? {
            let file = file.map_err(at(&dir.path()))?;
            let path = file.path();
            if path.extension().is_none_or(|e| e != LOG_EXTENSION) {
                continue;
            }
            // A log erased or renamed while we look is simply not listed.
            let Ok(meta) = file.metadata() else { continue };
            if !meta.is_file() {
                continue;
            }
            let mtime = || meta.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?.as_secs().try_into().ok();
            let name = file.file_name().to_string_lossy().into_owned();
            let time_utc = log_list::time_from_name(&date, &name).or_else(mtime).unwrap_or(0);
            let size = u32::try_from(meta.len()).unwrap_or(u32::MAX);
            logs.push(LogFile { path, size, time_utc });
        }
    }
    Ok(logs)
}

/// Deletes every `.ulg` file under `root` and the date directories left empty; how many logs
/// were deleted.
pub fn erase(root: &Path) -> Result<usize, String> {
    let logs = scan(root)?;
    for log in &logs {
        match std::fs::remove_file(&log.path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(format!("{}: {e}", log.path.display())),
            _ => {}
        }
        if let Some(dir) = log.path.parent() {
            // Fails while the directory holds anything else: then it stays.
            if std::fs::remove_dir(dir).is_ok() {
                tracing::debug!("autopilot: removed {}", dir.display());
            }
        }
    }
    Ok(logs.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tempdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("logs-io-test-{name}-{}", std::process::id()));
        #[allow(clippy::let_underscore_must_use)]
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn the_scan_lists_ulg_files_of_the_date_directories_and_erase_deletes_them() {
        let dir = tempdir("scan");
        let root = dir.join(LOGS_SUBDIR);
        assert_eq!(scan(&root), Ok(Vec::new()), "no log directory: no logs");
        std::fs::create_dir_all(root.join("2024-05-06")).unwrap();
        std::fs::create_dir_all(root.join("2024-05-07")).unwrap();
        std::fs::write(root.join("2024-05-06/10_11_12.ulg"), [1u8; 300]).unwrap();
        std::fs::write(root.join("2024-05-07/01_02_03.ulg"), [2u8; 5]).unwrap();
        std::fs::write(root.join("2024-05-07/notes.txt"), b"x").unwrap();
        std::fs::write(root.join("stray.ulg"), b"x").unwrap();
        let listing = Listing::new(scan(&root).unwrap());
        assert_eq!(listing.len(), 2);
        let first = listing.get(0).unwrap();
        assert_eq!(
            (first.size, first.time_utc),
            (300, log_list::time_from_name("2024-05-06", "10_11_12.ulg").unwrap())
        );
        assert_eq!(listing.get(1).unwrap().size, 5);
        assert_eq!(erase(&root), Ok(2));
        assert!(!root.join("2024-05-06").exists(), "an emptied date directory goes");
        assert!(root.join("2024-05-07/notes.txt").exists(), "other files stay");
        assert_eq!(scan(&root), Ok(Vec::new()));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn reads_stop_at_the_end_of_the_file() {
        let dir = tempdir("read");
        let path = dir.join("a.ulg");
        std::fs::write(&path, (0..=255u8).collect::<Vec<_>>()).unwrap();
        let f = File::open(&path).unwrap();
        assert_eq!(read_at_most(&f, 250, 90).unwrap(), (250..=255u8).collect::<Vec<_>>());
        assert_eq!(read_at_most(&f, 256, 90).unwrap(), Vec::<u8>::new());
        assert_eq!(read_at_most(&f, 10, 3).unwrap(), [10, 11, 12]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[cfg(test)]
mod server_tests {
    use super::*;
    use crate::link::ground::LinkId;

    fn route() -> Route {
        Route { link: LinkId::Udp(1), peer: std::net::SocketAddr::from(([127, 0, 0, 1], 14540)) }
    }

    fn messages(frames: Vec<Outgoing>) -> Vec<MavMessage> {
        frames
            .into_iter()
            .map(|o| {
                assert_eq!(o.dest, Dest::Reply(route()), "answers go to the client that asked");
                match o.frame {
                    Frame::Message(m) => *m,
                    Frame::UnknownCommandAck { .. } => panic!("not a log answer"),
                }
            })
            .collect()
    }

    /// Serves `op` until the server has nothing more to do: every message it sent.
    async fn serve(server: &mut LogServer, rx: &mut mpsc::Receiver<LogWork>, op: LogOp) -> Vec<MavMessage> {
        let mut out = messages(server.request(LogRequest { route: route(), op }));
        // A listing and an erase end with their one result; data with the end of the transfer.
        let mut answered = !matches!(op, LogOp::List { .. } | LogOp::Erase);
        while !answered || server.transfer.is_some() {
            let work = rx.recv().await.expect("the server's work");
            answered |= matches!(work, LogWork::Listed { .. } | LogWork::Erased { .. });
            out.extend(messages(server.done(work)));
        }
        out
    }

    fn data_of(messages: &[MavMessage]) -> (Vec<(u32, u8)>, Vec<u8>) {
        let mut chunks = Vec::new();
        let mut bytes = Vec::new();
        for m in messages {
            if let MavMessage::LOG_DATA(d) = m {
                chunks.push((d.ofs, d.count));
                bytes.extend_from_slice(&d.data[..usize::from(d.count)]);
            }
        }
        (chunks, bytes)
    }

    #[test]
    fn a_listed_log_streams_in_bursts_to_the_end_and_never_past_the_listed_size() {
        let dir = std::env::temp_dir().join(format!("logs-server-test-{}", std::process::id()));
        #[allow(clippy::let_underscore_must_use)]
        let _ = std::fs::remove_dir_all(&dir);
        let day = dir.join(LOGS_SUBDIR).join("2024-05-06");
        std::fs::create_dir_all(&day).unwrap();
        let content: Vec<u8> = (0..100_003u32).map(|i| (i * 7 % 251) as u8).collect();
        std::fs::write(day.join("10_00_00.ulg"), &content).unwrap();
        let rt = tokio::runtime::Builder::new_current_thread().build().unwrap();
        rt.block_on(async {
            let (tx, mut rx) = mpsc::channel(WORK_QUEUE);
            let mut server = LogServer::new(&dir, tx);
            // Before any listing: refused, not silent.
            let out = serve(&mut server, &mut rx, LogOp::Data { id: 0, ofs: 0, count: 90 }).await;
            assert!(matches!(&out[..], [MavMessage::LOG_DATA(d), MavMessage::STATUSTEXT(_)] if d.count == 0));
            let out = serve(&mut server, &mut rx, LogOp::List { start: 0, end: log_list::LAST_LOG }).await;
            let [MavMessage::LOG_ENTRY(e)] = &out[..] else { panic!("{out:?}") };
            assert_eq!((e.id, e.num_logs, e.size), (0, 1, 100_003));
            // The file grows after the listing: the download stops at the listed size.
            let mut grown = content.clone();
            grown.extend_from_slice(&[0xEE; 500]);
            std::fs::write(day.join("10_00_00.ulg"), &grown).unwrap();
            let out = serve(&mut server, &mut rx, LogOp::Data { id: 0, ofs: 0, count: log_list::TO_THE_END }).await;
            let (chunks, bytes) = data_of(&out);
            assert_eq!(bytes, content);
            assert_eq!(chunks.len(), 100_003usize.div_ceil(90));
            assert_eq!(*chunks.last().unwrap(), (99_990, 13));
            assert!(chunks.windows(2).all(|w| w[1].0 == w[0].0 + 90), "in order, contiguous");
            // A window, the tail, and at or past the end.
            let out = serve(&mut server, &mut rx, LogOp::Data { id: 0, ofs: 1_001, count: 200 }).await;
            assert_eq!(data_of(&out), (vec![(1_001, 90), (1_091, 90), (1_181, 20)], content[1_001..1_201].to_vec()));
            let out = serve(&mut server, &mut rx, LogOp::Data { id: 0, ofs: 100_000, count: 1_000 }).await;
            assert_eq!(data_of(&out), (vec![(100_000, 3)], content[100_000..].to_vec()));
            for ofs in [100_003, 200_000] {
                let out = serve(&mut server, &mut rx, LogOp::Data { id: 0, ofs, count: 90 }).await;
                assert_eq!(data_of(&out).0, [(ofs, 0)], "one empty LOG_DATA at {ofs}");
            }
            // An unknown id: no data, and why.
            let out = serve(&mut server, &mut rx, LogOp::Data { id: 9, ofs: 0, count: 90 }).await;
            assert!(
                matches!(&out[..], [MavMessage::LOG_DATA(d), MavMessage::STATUSTEXT(_)] if d.count == 0 && d.id == 9)
            );
            // Erase: gone, and the next listing is the empty one.
            let out = serve(&mut server, &mut rx, LogOp::Erase).await;
            assert!(matches!(&out[..], [MavMessage::STATUSTEXT(_)]), "{out:?}");
            let out = serve(&mut server, &mut rx, LogOp::List { start: 0, end: log_list::LAST_LOG }).await;
            assert!(matches!(&out[..], [MavMessage::LOG_ENTRY(e)] if e.num_logs == 0));
        });
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_vanished_file_is_answered_and_a_new_request_ends_the_transfer() {
        let dir = std::env::temp_dir().join(format!("logs-vanish-test-{}", std::process::id()));
        #[allow(clippy::let_underscore_must_use)]
        let _ = std::fs::remove_dir_all(&dir);
        let day = dir.join(LOGS_SUBDIR).join("2024-05-06");
        std::fs::create_dir_all(&day).unwrap();
        std::fs::write(day.join("10_00_00.ulg"), vec![1u8; 300_000]).unwrap();
        std::fs::write(day.join("11_00_00.ulg"), vec![2u8; 10]).unwrap();
        let rt = tokio::runtime::Builder::new_current_thread().build().unwrap();
        rt.block_on(async {
            let (tx, mut rx) = mpsc::channel(WORK_QUEUE);
            let mut server = LogServer::new(&dir, tx);
            serve(&mut server, &mut rx, LogOp::List { start: 0, end: log_list::LAST_LOG }).await;
            // A long transfer, ended by LOG_REQUEST_END after its first burst.
            assert!(server
                .request(LogRequest { route: route(), op: LogOp::Data { id: 0, ofs: 0, count: 300_000 } })
                .is_empty());
            let first = messages(server.done(rx.recv().await.unwrap()));
            assert_eq!(data_of(&first).1.len(), BURST_BYTES as usize);
            assert!(server.request(LogRequest { route: route(), op: LogOp::End }).is_empty());
            assert!(server.transfer.is_none());
            let stale = rx.recv().await.unwrap();
            assert!(server.done(stale).is_empty(), "the read already started is dropped");
            // Log 1 deleted after the listing: its request is answered with why.
            std::fs::remove_file(day.join("11_00_00.ulg")).unwrap();
            let out = serve(&mut server, &mut rx, LogOp::Data { id: 1, ofs: 0, count: 90 }).await;
            let [MavMessage::LOG_DATA(d), MavMessage::STATUSTEXT(t)] = &out[..] else { panic!("{out:?}") };
            assert_eq!((d.id, d.count), (1, 0));
            assert!(t.text.to_str().unwrap().contains("gone"), "{:?}", t.text);
        });
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
