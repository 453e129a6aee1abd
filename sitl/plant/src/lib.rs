//! The quadrotor of the paper as a pure plant: no sockets, no clocks, no files.
//!
//! * [`dynamics`]: the rigid body of eqs (1)-(4) with linear drag (Table 1 defaults);
//! * [`kinematics`]: the rotation J1 and the Euler-rate map J2 of eq (1);
//! * [`rotors`]: the paper's ideal wrench, or quad-X rotors with first-order lag and limits;
//! * [`battery`]: the flight battery (LiPo pack, internal resistance, current from rotor power);
//! * [`disturbance`]: the time-varying disturbance w2(t) of the paper's scenarios;
//! * [`scenario`]: vehicle, initial state, inertia schedule, disturbance, wind, actuator and seed,
//!   from TOML;
//! * [`plant`]: fixed-step RK4 ([`integrator`]) with events (inertia switches, ground contact)
//!   on step boundaries.
//!
//! Both the `sitl` process (lockstep over MAVLink) and the autopilot's in-process experiment
//! harness fly this crate, so the paper's study and the SITL share one model.
//!
//! Frames: the paper writes the inertial frame with z **up** and the body frame with the thrust
//! along +z. This crate takes the inertial frame as North-West-Up and the body frame as
//! Forward-Left-Up; the `hil` crate converts to PX4's NED/FRD.

pub mod battery;
pub mod disturbance;
pub mod dynamics;
pub mod integrator;
pub mod kinematics;
pub mod plant;
pub mod rotors;
pub mod scenario;
pub mod state;
pub mod vehicle;

pub use nalgebra::{Vector3, Vector4};
pub use plant::{ActuatorInput, Plant};
pub use scenario::{Scenario, ScenarioError};
pub use state::PlantState;
pub use vehicle::Vehicle;
