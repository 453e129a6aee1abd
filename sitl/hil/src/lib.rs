//! The HIL wire contract between the autopilot and the plant, written once and used by both
//! processes.
//!
//! The link is PX4's "Simulator MAVLink API" carried over UDP (or TCP) in strict lockstep:
//!
//! 1. The autopilot speaks first (a HEARTBEAT) so that the plant knows where to send.
//! 2. For step k the plant sends, stamped with `time_usec` = k·dt: `HIL_GPS` (when due),
//!    `HIL_STATE_QUATERNION` (ground truth), `ODOMETRY` (the same truth at full f32 precision)
//!    and last `HIL_SENSOR` with `id` 0, which is PX4's lockstep trigger.
//! 3. The autopilot runs one control step and answers with `HIL_ACTUATOR_CONTROLS` carrying the
//!    same `time_usec` ([`actuation`]).
//! 4. Only then does the plant integrate [t_k, t_{k+1}) and send step k+1. A lost datagram is
//!    resent byte for byte, never skipped, so simulated time is a pure function of the answers.
//!
//! The modules hold every piece both sides must agree on:
//!
//! * [`actuation`]: `HIL_ACTUATOR_CONTROLS` encoded and decoded to one [`Actuation`] type
//!   (PX4's normalized quad-X motors, or this project's wrench extension);
//! * [`frames`]: the paper's North-West-Up / Forward-Left-Up frames against MAVLink's
//!   North-East-Down / Forward-Right-Down, for vectors, Euler angles and quaternions;
//! * [`geo`]: home and the local tangent plane (GPS positions ↔ local metres);
//! * [`datagram`]: every UDP datagram parsed on its own, MAVLink 1 and 2 accepted, with the
//!   framing and its fast checksum in [`codec`];
//! * [`ports`]: the port and identity arithmetic of instances;
//! * [`sim_params`]: the plant's `SIM_*` parameters, failure injection and truth report, carried
//!   in the step datagrams;
//! * [`transport`]: the lockstep socket tricks both ends use (the idle strategy that waits for
//!   the peer, batched sends, CPU pinning);
//! * [`stream`] and [`tcp`]: the same link over TCP (PX4's default simulator transport: the
//!   plant listens, the autopilot connects), its frames reassembled from the byte stream.

pub mod actuation;
pub mod codec;
pub mod datagram;
pub mod frames;
pub mod geo;
pub mod ports;
pub mod sim_params;
pub mod stream;
pub mod tcp;
pub mod transport;

pub use actuation::Actuation;
pub use geo::{Geodetic, Home, LocalTangentPlane};
pub use nalgebra::{Matrix3, Rotation3, Vector3};
