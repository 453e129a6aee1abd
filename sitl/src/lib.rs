//! The quadrotor plant of the paper, for software-in-the-loop simulation.
//!
//! * [`dynamics`]: the rigid body of eqs (1)-(4) with linear drag (Table 1 defaults).
//! * [`rotors`]: the paper's ideal wrench, or quad-X rotors with first-order lag and limits.
//! * [`scenario`]: inertia schedule, disturbance w2(t), wind, initial state and seed, from TOML.
//! * [`plant`]: fixed-step RK4 with events (inertia switches) on step boundaries.
//!
//! Frames: the paper writes the inertial frame with z **up** and the body frame with the thrust
//! along +z. We take the inertial frame as North-West-Up and the body frame as
//! Forward-Left-Up, so converting to PX4's NED/FRD flips the sign of y and z.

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
pub use scenario::Scenario;
pub use state::PlantState;
pub use vehicle::Vehicle;
