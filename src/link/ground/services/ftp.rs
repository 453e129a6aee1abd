//! MAVLink FTP (FILE_TRANSFER_PROTOCOL). This vehicle has no file system, and every request is
//! answered at once, so that clients give up or fall back without waiting for their timeouts
//! (MAVProxy asks for `@PARAM/param.pck` first and falls back to PARAM_REQUEST_LIST on the
//! NAK; MAVSDK's FTP calls return the error).
//!
//! The payload: bytes 0–1 the sequence number (u16 LE), 2 the session, 3 the opcode, 4 the
//! size of the data, 5 the request's opcode (in answers), 6 burst complete, 7 padding, 8–11
//! the offset (u32 LE), 12… the data. An answer carries the request's sequence number + 1, its
//! session and its opcode as `req_opcode`; a NAK carries 1 byte of data, the error code.
//!
//! Answers:
//!
//! * None, TerminateSession, ResetSessions: ACK (no session is open, which is what they ask
//!   for);
//! * the requests on a path that read or change what exists (ListDirectory(WithTime),
//!   OpenFileRO, RemoveFile, RemoveDirectory, TruncateFile, Rename, CalcFileCRC32): NAK
//!   FileNotFound, since nothing exists;
//! * the requests that would create something (CreateFile, OpenFileWO, CreateDirectory): NAK
//!   FileProtected, since nothing can be written;
//! * the requests within a session (ReadFile, BurstReadFile, WriteFile): NAK InvalidSession,
//!   since no session is ever open;
//! * any other opcode: NAK UnknownCommand.
//!
//! ACKs and NAKs that arrive (a server's answers) are not answered.

use crate::link::ground::outbox::Outbox;
use crate::link::ground::Sender;
use mavlink::dialects::common::{MavFtpErr, MavFtpOpcode, MavMessage, FILE_TRANSFER_PROTOCOL_DATA};

/// The FILE_TRANSFER_PROTOCOL payload's length.
pub const PAYLOAD_LEN: usize = 251;

// Offsets in the payload.
const SEQ: usize = 0;
const SESSION: usize = 2;
const OPCODE: usize = 3;
const SIZE: usize = 4;
const REQ_OPCODE: usize = 5;
const DATA: usize = 12;

/// An opcode's byte.
const fn op(o: MavFtpOpcode) -> u8 {
    o as u8
}

/// An error code's byte.
const fn err(e: MavFtpErr) -> u8 {
    e as u8
}

const NONE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_NONE);
const TERMINATE_SESSION: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_TERMINATESESSION);
const RESET_SESSIONS: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_RESETSESSION);
const LIST_DIRECTORY: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_LISTDIRECTORY);
const OPEN_FILE_RO: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_OPENFILERO);
const READ_FILE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_READFILE);
const CREATE_FILE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_CREATEFILE);
const WRITE_FILE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_WRITEFILE);
const REMOVE_FILE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_REMOVEFILE);
const CREATE_DIRECTORY: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_CREATEDIRECTORY);
const REMOVE_DIRECTORY: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_REMOVEDIRECTORY);
const OPEN_FILE_WO: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_OPENFILEWO);
const TRUNCATE_FILE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_TRUNCATEFILE);
const RENAME: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_RENAME);
const CALC_FILE_CRC32: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_CALCFILECRC);
const BURST_READ_FILE: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_BURSTREADFILE);
const LIST_DIRECTORY_WITH_TIME: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_LISTDIRECTORYWITHTIME);
/// The answers' opcodes.
pub const ACK: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_ACK);
pub const NAK: u8 = op(MavFtpOpcode::MAV_FTP_OPCODE_NAK);

/// The NAK error codes used here.
pub const FILE_NOT_FOUND: u8 = err(MavFtpErr::MAV_FTP_ERR_FILENOTFOUND);
pub const FILE_PROTECTED: u8 = err(MavFtpErr::MAV_FTP_ERR_FILEPROTECTED);
pub const INVALID_SESSION: u8 = err(MavFtpErr::MAV_FTP_ERR_INVALIDSESSION);
pub const UNKNOWN_COMMAND: u8 = err(MavFtpErr::MAV_FTP_ERR_UNKNOWNCOMMAND);

/// How a request is answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Answer {
    Ack,
    /// NAK with this error code.
    Nak(u8),
    /// Not a request (an ACK or a NAK): no answer.
    None,
}

/// The answer to a request with `opcode`.
pub fn answer_to(opcode: u8) -> Answer {
    match opcode {
        NONE | TERMINATE_SESSION | RESET_SESSIONS => Answer::Ack,
        LIST_DIRECTORY
        | LIST_DIRECTORY_WITH_TIME
        | OPEN_FILE_RO
        | REMOVE_FILE
        | REMOVE_DIRECTORY
        | TRUNCATE_FILE
        | RENAME
        | CALC_FILE_CRC32 => Answer::Nak(FILE_NOT_FOUND),
        CREATE_FILE | OPEN_FILE_WO | CREATE_DIRECTORY => Answer::Nak(FILE_PROTECTED),
        READ_FILE | BURST_READ_FILE | WRITE_FILE => Answer::Nak(INVALID_SESSION),
        ACK | NAK => Answer::None,
        _ => Answer::Nak(UNKNOWN_COMMAND),
    }
}

/// The answer payload to `request`, or `None` when `request` is an answer itself.
pub fn reply_payload(request: &[u8; PAYLOAD_LEN]) -> Option<[u8; PAYLOAD_LEN]> {
    let opcode = request[OPCODE];
    let (code, error) = match answer_to(opcode) {
        Answer::Ack => (ACK, None),
        Answer::Nak(e) => (NAK, Some(e)),
        Answer::None => return None,
    };
    let seq = u16::from_le_bytes([request[SEQ], request[SEQ + 1]]).wrapping_add(1);
    let mut p = [0u8; PAYLOAD_LEN];
    p[SEQ..SEQ + 2].copy_from_slice(&seq.to_le_bytes());
    p[SESSION] = request[SESSION];
    p[OPCODE] = code;
    p[REQ_OPCODE] = opcode;
    if let Some(e) = error {
        p[SIZE] = 1;
        p[DATA] = e;
    }
    Some(p)
}

/// Answers one FILE_TRANSFER_PROTOCOL request (to the sender, network 0).
pub fn handle(from: Sender, request: &FILE_TRANSFER_PROTOCOL_DATA, out: &mut Outbox) {
    let Some(payload) = reply_payload(&request.payload) else { return };
    let (target_system, target_component) = from.target();
    let reply = FILE_TRANSFER_PROTOCOL_DATA { target_network: 0, target_system, target_component, payload };
    out.reply(from.route, MavMessage::FILE_TRANSFER_PROTOCOL(reply));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A request payload: `seq`, `session`, `opcode`, then `path` as its data.
    fn request(seq: u16, session: u8, opcode: u8, path: &str) -> [u8; PAYLOAD_LEN] {
        let mut p = [0u8; PAYLOAD_LEN];
        p[SEQ..SEQ + 2].copy_from_slice(&seq.to_le_bytes());
        p[SESSION] = session;
        p[OPCODE] = opcode;
        p[SIZE] = path.len() as u8;
        p[DATA..DATA + path.len()].copy_from_slice(path.as_bytes());
        p
    }

    #[test]
    fn opening_mavproxys_parameter_file_is_a_file_not_found_nak_with_the_next_sequence_number() {
        let p = reply_payload(&request(41, 3, OPEN_FILE_RO, "@PARAM/param.pck?withdefaults=1")).unwrap();
        assert_eq!(&p[..DATA + 2], &[42, 0, 3, NAK, 1, OPEN_FILE_RO, 0, 0, 0, 0, 0, 0, 10, 0]);
        assert!(p[DATA + 1..].iter().all(|&b| b == 0), "no path echoed");
    }

    #[test]
    fn every_opcode_gets_the_error_that_fits_a_vehicle_without_files() {
        let expected = [
            (NONE, Answer::Ack),
            (TERMINATE_SESSION, Answer::Ack),
            (RESET_SESSIONS, Answer::Ack),
            (LIST_DIRECTORY, Answer::Nak(FILE_NOT_FOUND)),
            (OPEN_FILE_RO, Answer::Nak(FILE_NOT_FOUND)),
            (READ_FILE, Answer::Nak(INVALID_SESSION)),
            (CREATE_FILE, Answer::Nak(FILE_PROTECTED)),
            (WRITE_FILE, Answer::Nak(INVALID_SESSION)),
            (REMOVE_FILE, Answer::Nak(FILE_NOT_FOUND)),
            (CREATE_DIRECTORY, Answer::Nak(FILE_PROTECTED)),
            (REMOVE_DIRECTORY, Answer::Nak(FILE_NOT_FOUND)),
            (OPEN_FILE_WO, Answer::Nak(FILE_PROTECTED)),
            (TRUNCATE_FILE, Answer::Nak(FILE_NOT_FOUND)),
            (RENAME, Answer::Nak(FILE_NOT_FOUND)),
            (CALC_FILE_CRC32, Answer::Nak(FILE_NOT_FOUND)),
            (BURST_READ_FILE, Answer::Nak(INVALID_SESSION)),
            (LIST_DIRECTORY_WITH_TIME, Answer::Nak(FILE_NOT_FOUND)),
            (17, Answer::Nak(UNKNOWN_COMMAND)),
            (127, Answer::Nak(UNKNOWN_COMMAND)),
            (ACK, Answer::None),
            (NAK, Answer::None),
            (255, Answer::Nak(UNKNOWN_COMMAND)),
        ];
        for (opcode, answer) in expected {
            assert_eq!(answer_to(opcode), answer, "opcode {opcode}");
        }
        // The spec's error numbers.
        assert_eq!((FILE_NOT_FOUND, FILE_PROTECTED, INVALID_SESSION, UNKNOWN_COMMAND), (10, 9, 4, 7));
        assert_eq!((ACK, NAK), (128, 129));
    }

    #[test]
    fn an_ack_has_no_data_and_the_sequence_number_wraps() {
        let p = reply_payload(&request(u16::MAX, 0, RESET_SESSIONS, "")).unwrap();
        assert_eq!(&p[..DATA + 1], &[0, 0, 0, ACK, 0, RESET_SESSIONS, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(reply_payload(&request(5, 0, NAK, "")), None, "a NAK is not answered");
    }
}
