//! Decoding of `HIL_ACTUATOR_CONTROLS` into a plant input.
//!
//! * `flags & 1`: lockstep (PX4 sets it); accepted either way.
//! * `flags & 2` (this project's extension, "wrench mode"): `controls[0]` = total thrust u (N),
//!   `controls[1..4]` = body torque (τx, τy, τz) in **FRD** (N·m). Converted to the plant's FLU
//!   body frame as (τx, −τy, −τz) and applied as [`ActuatorInput::Wrench`].
//! * otherwise `controls[0..4]` are the four normalized motor commands (PX4 quad-X order,
//!   0..1) applied as [`ActuatorInput::Motors`].
//! * `mode & 128 == 0` (MAV_MODE_FLAG_SAFETY_ARMED clear): zero motors / zero wrench.
//! * Non-finite values are replaced by 0.

use crate::plant::ActuatorInput;
use mavlink::dialects::common::HIL_ACTUATOR_CONTROLS_DATA;
use nalgebra::{Vector3, Vector4};

/// `HIL_ACTUATOR_CONTROLS.flags` bit: lockstep enabled (PX4).
pub const FLAG_LOCKSTEP: u64 = 1;
/// `HIL_ACTUATOR_CONTROLS.flags` bit: controls carry thrust and FRD torque (this project).
pub const FLAG_WRENCH: u64 = 2;
/// `MAV_MODE_FLAG_SAFETY_ARMED`.
pub const MODE_ARMED: u8 = 128;

#[inline]
fn finite(v: f32) -> f64 {
    if v.is_finite() {
        f64::from(v)
    } else {
        0.0
    }
}

/// True when the message asks for wrench mode.
#[inline]
pub fn is_wrench(msg: &HIL_ACTUATOR_CONTROLS_DATA) -> bool {
    msg.flags.bits() & FLAG_WRENCH != 0
}

/// The plant input that `msg` commands.
pub fn decode(msg: &HIL_ACTUATOR_CONTROLS_DATA) -> ActuatorInput {
    let armed = msg.mode.bits() & MODE_ARMED != 0;
    let c = |i: usize| if armed { finite(msg.controls[i]) } else { 0.0 };
    if is_wrench(msg) {
        ActuatorInput::Wrench { thrust: c(0), torque: Vector3::new(c(1), -c(2), -c(3)) }
    } else {
        ActuatorInput::Motors(Vector4::new(c(0), c(1), c(2), c(3)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{HilActuatorControlsFlags, MavModeFlag};

    fn msg(flags: u64, mode: u8, c: [f32; 4]) -> HIL_ACTUATOR_CONTROLS_DATA {
        let mut controls = [0.0; 16];
        controls[..4].copy_from_slice(&c);
        HIL_ACTUATOR_CONTROLS_DATA {
            time_usec: 0,
            flags: HilActuatorControlsFlags::from_bits_retain(flags),
            controls,
            mode: MavModeFlag::from_bits_retain(mode),
        }
    }

    #[test]
    fn motor_commands_pass_through_when_armed() {
        for flags in [0, FLAG_LOCKSTEP] {
            assert_eq!(
                decode(&msg(flags, 128 | 1, [0.1, 0.2, 0.3, 0.4])),
                ActuatorInput::Motors(Vector4::new(0.1f32, 0.2, 0.3, 0.4).cast())
            );
        }
    }

    #[test]
    fn wrench_torque_is_converted_from_frd_to_flu() {
        let d = decode(&msg(FLAG_LOCKSTEP | FLAG_WRENCH, 128, [23.5, 0.5, 0.25, -0.125]));
        assert_eq!(d, ActuatorInput::Wrench { thrust: 23.5, torque: Vector3::new(0.5, -0.25, 0.125) });
    }

    #[test]
    fn disarmed_is_zero_and_non_finite_is_zero() {
        assert_eq!(decode(&msg(0, 0, [1.0; 4])), ActuatorInput::Motors(Vector4::zeros()));
        assert_eq!(
            decode(&msg(FLAG_WRENCH, 0, [30.0, 1.0, 1.0, 1.0])),
            ActuatorInput::Wrench { thrust: 0.0, torque: Vector3::zeros() }
        );
        assert_eq!(
            decode(&msg(0, 128, [f32::NAN, f32::INFINITY, 0.5, f32::NEG_INFINITY])),
            ActuatorInput::Motors(Vector4::new(0.0, 0.0, 0.5, 0.0))
        );
    }
}
