//! MAVLink I/O. [`frame`]: one datagram = one parse; [`sim`]: the HIL lockstep client that flies
//! a plant speaking PX4's simulator interface; [`gcs`]: the ground-station links.

pub mod frame;
pub mod gcs;
pub mod ground;
pub mod personality;
pub mod sim;
pub mod telemetry;
