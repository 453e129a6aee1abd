//! The autopilot's MAVLink: the ground-station core, its I/O shell, and the HIL client.
//!
//! ```text
//!  ground stations ──UDP 14550 / 14540+N, TCP 5760+10N──▶ io (tokio thread: sockets, peers,
//!                                                          parsing, encoding, file effects)
//!                                    Inbound │        ▲ Outgoing
//!                                            ▼        │
//!  lockstep thread:  ground (pure: message in → Outbox out) ◀─▶ pilot
//!                    sim (HIL client) ◀──UDP/TCP 4560+N──▶ plant process
//! ```
//!
//! * [`ground`]: the ground-station core. `GroundStation::handle(&mut Pilot, Incoming)`
//!   returns an [`ground::Outbox`]: the frames to send (replies and broadcasts), the effects for
//!   the shell (parameter files), and lines for the log. It opens no socket and reads no clock,
//!   so every command, refusal and mode change is unit-tested without a port.
//! * [`personality`]: every PX4/ArduPilot difference (identity, mode numbers, parameter
//!   encodings, protocol quirks).
//! * [`telemetry`]: the stream schedule in simulated time and one builder per message.
//! * [`io`]: the I/O shell on a tokio `current_thread` runtime: UDP links with PX4 SITL's ports
//!   and a peer table, a TCP server link with ArduPilot SITL's port; it only moves bytes.
//! * [`sim`]: the HIL lockstep client that flies any plant speaking PX4's simulator interface,
//!   over UDP or TCP ([`sim_wire`]).

pub mod ground;
pub mod io;
pub mod personality;
pub mod sim;
pub mod sim_wire;
pub mod telemetry;
