//! The plant process: the quadrotor of the `plant` crate behind a MAVLink HIL lockstep server.
//!
//! * [`link`]: the lockstep server, time master of the pair (see `sitl/README.md`), over UDP or
//!   TCP ([`wire`]);
//! * [`sim`]: plant + sensors + faults on the lockstep clock;
//! * [`sensors`]: HIL_SENSOR / HIL_GPS / HIL_STATE_QUATERNION / ODOMETRY from the true state,
//!   expressed in MAVLink's frames by [`ned_truth`];
//! * [`battery`]: the flight battery's BATTERY_STATUS;
//! * [`faults`]: motor efficiency and GPS loss, and the failures injected in flight;
//!   [`scenario`]: the scenario file (the plant's sections plus home, sensors and faults);
//! * [`world`]: the `SIM_*` parameters (inertia scale, extra w2, wind and gusts, motor
//!   efficiency, mass) set by the autopilot's ground stations while flying;
//! * [`profile`]: the plant defaults `--profile` selects (the paper's vehicle, a generic
//!   small quad);
//! * [`pacing`]: wall-clock pacing at `--speed N`; [`truth_log`]: the ground-truth CSV.
//!
//! The wire contract itself (actuator encoding, frames, geodesy, datagram parsing, ports) is
//! the `hil` crate, shared with the autopilot.

pub mod battery;
pub mod faults;
pub mod link;
pub mod ned_truth;
pub mod pacing;
pub mod profile;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod truth_log;
pub mod wire;
pub mod world;

pub use scenario::Scenario;
