//! The quadrotor plant of the paper, for software-in-the-loop simulation.
//!
//! * [`dynamics`]: the rigid body of eqs (1)-(4) with linear drag (Table 1 defaults).
//! * [`rotors`]: the paper's ideal wrench, or quad-X rotors with first-order lag and limits.
//! * [`scenario`]: inertia schedule, disturbance w2(t), wind, initial state and seed, from TOML;
//!   plus the `sitl` process's home, sensors and faults.
//! * [`plant`]: fixed-step RK4 with events (inertia switches) on step boundaries.
//!
//! The `sitl` process (see `sitl/README.md`) adds:
//!
//! * [`frames`]: paper frames → PX4's NED/FRD; [`geo`]: local tangent plane around home;
//! * [`sensors`]: HIL_SENSOR / HIL_GPS / HIL_STATE_QUATERNION / ODOMETRY from the truth;
//! * [`faults`]: motor efficiency and GPS loss; [`sim`]: all of it on the lockstep clock;
//! * [`controls`]: HIL_ACTUATOR_CONTROLS decoding; [`link`]: the UDP lockstep server;
//!   [`pacing`]: wall-clock pacing; [`truth_log`]: the ground-truth CSV; [`udp`]: batched
//!   sends and CPU pinning.
//!
//! Frames: the paper writes the inertial frame with z **up** and the body frame with the thrust
//! along +z. We take the inertial frame as North-West-Up and the body frame as
//! Forward-Left-Up, so converting to PX4's NED/FRD flips the sign of y and z.

pub mod controls;
pub mod disturbance;
pub mod dynamics;
pub mod faults;
pub mod frames;
pub mod geo;
pub mod integrator;
pub mod kinematics;
pub mod link;
pub mod pacing;
pub mod plant;
pub mod rotors;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod state;
pub mod truth_log;
pub mod udp;
pub mod vehicle;

pub use nalgebra::{Vector3, Vector4};
pub use plant::{ActuatorInput, Plant};
pub use scenario::Scenario;
pub use state::PlantState;
pub use vehicle::Vehicle;
