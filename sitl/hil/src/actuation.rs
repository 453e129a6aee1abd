//! `HIL_ACTUATOR_CONTROLS`: the autopilot's answer to one lockstep step.
//!
//! * `time_usec`: the step being answered (the `time_usec` of its `HIL_SENSOR`).
//! * `flags` bit 0 ([`FLAG_LOCKSTEP`]): lockstep, as PX4 sets it; the plant accepts it set or
//!   clear.
//! * `flags` bit 1 ([`FLAG_WRENCH`], this project's extension, "wrench mode"): `controls[0]` is
//!   the total thrust u (N) and `controls[1..4]` the body torque (τx, τy, τz) in **FRD** (N·m),
//!   applied exactly by the ideal-wrench plant of the paper.
//! * otherwise `controls[0..4]` are the four normalized rotor commands (0..1) in PX4's quad-X
//!   order (1 front-right, 2 rear-left, 3 front-left, 4 rear-right).
//! * `mode` has `MAV_MODE_FLAG_SAFETY_ARMED` while armed; without it nothing spins.
//!
//! Non-finite controls decode as 0: a plant must never integrate a NaN the wire carried.

use crate::frames::flip_yz;
use mavlink::dialects::common::{HilActuatorControlsFlags, MavModeFlag, HIL_ACTUATOR_CONTROLS_DATA};
use nalgebra::Vector3;

/// `flags` bit: lockstep enabled (PX4 sets it under its lockstep scheduler).
pub const FLAG_LOCKSTEP: u64 = HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP.bits();
/// `flags` bit: the controls carry thrust and FRD torque (this project's extension).
pub const FLAG_WRENCH: u64 = 1 << 1;

/// What the autopilot commands for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Actuation {
    /// Disarmed: nothing spins.
    Off,
    /// Normalized rotor commands in [0, 1], PX4 quad-X order.
    Motors([f64; 4]),
    /// Total thrust u (N) and body torque τ in the paper's Forward-Left-Up frame (N·m).
    Wrench { thrust: f64, torque: Vector3<f64> },
}

#[inline]
fn finite(v: f32) -> f64 {
    if v.is_finite() {
        f64::from(v)
    } else {
        0.0
    }
}

/// True when the message asks for wrench mode (armed or not).
#[inline]
pub fn is_wrench(msg: &HIL_ACTUATOR_CONTROLS_DATA) -> bool {
    msg.flags.bits() & FLAG_WRENCH != 0
}

impl Actuation {
    /// True unless [`Actuation::Off`].
    pub fn armed(&self) -> bool {
        !matches!(self, Actuation::Off)
    }

    /// The message that answers the step at `time_usec` (f32 on the wire).
    pub fn encode(&self, time_usec: u64) -> HIL_ACTUATOR_CONTROLS_DATA {
        let mut controls = [0f32; 16];
        let mut flags = FLAG_LOCKSTEP;
        match *self {
            Actuation::Off => {}
            Actuation::Motors(m) => {
                for (c, v) in controls.iter_mut().zip(m) {
                    *c = v as f32;
                }
            }
            Actuation::Wrench { thrust, torque } => {
                flags |= FLAG_WRENCH;
                let frd = flip_yz(&torque);
                controls[..4].copy_from_slice(&[thrust as f32, frd.x as f32, frd.y as f32, frd.z as f32]);
            }
        }
        let mode = if self.armed() { MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED } else { MavModeFlag::empty() };
        HIL_ACTUATOR_CONTROLS_DATA {
            time_usec,
            flags: HilActuatorControlsFlags::from_bits_retain(flags),
            controls,
            mode,
        }
    }

    /// What `msg` commands. Disarmed is [`Actuation::Off`] whatever the controls say.
    pub fn decode(msg: &HIL_ACTUATOR_CONTROLS_DATA) -> Self {
        if !msg.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED) {
            return Actuation::Off;
        }
        let c = |i: usize| finite(msg.controls[i]);
        if is_wrench(msg) {
            Actuation::Wrench { thrust: c(0), torque: flip_yz(&Vector3::new(c(1), c(2), c(3))) }
        } else {
            Actuation::Motors([c(0), c(1), c(2), c(3)])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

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
    fn motor_commands_pass_through_when_armed_with_or_without_the_lockstep_flag() {
        for flags in [0, FLAG_LOCKSTEP] {
            assert_eq!(
                Actuation::decode(&msg(flags, 128 | 1, [0.1, 0.2, 0.3, 0.4])),
                Actuation::Motors([0.1f32, 0.2, 0.3, 0.4].map(f64::from))
            );
        }
    }

    #[test]
    fn wrench_torque_travels_in_frd_and_arrives_in_flu() {
        let d = Actuation::decode(&msg(FLAG_LOCKSTEP | FLAG_WRENCH, 128, [23.5, 0.5, 0.25, -0.125]));
        assert_eq!(d, Actuation::Wrench { thrust: 23.5, torque: Vector3::new(0.5, -0.25, 0.125) });
        let m = Actuation::Wrench { thrust: 23.5, torque: Vector3::new(0.5, -0.25, 0.125) }.encode(7);
        assert_eq!(&m.controls[..4], &[23.5, 0.5, 0.25, -0.125]);
        assert_eq!(m.flags.bits(), FLAG_LOCKSTEP | FLAG_WRENCH);
        assert_eq!(m.time_usec, 7);
    }

    #[test]
    fn disarmed_is_off_and_non_finite_is_zero() {
        assert_eq!(Actuation::decode(&msg(0, 0, [1.0; 4])), Actuation::Off);
        assert_eq!(Actuation::decode(&msg(FLAG_WRENCH, 0, [30.0, 1.0, 1.0, 1.0])), Actuation::Off);
        assert_eq!(
            Actuation::decode(&msg(0, 128, [f32::NAN, f32::INFINITY, 0.5, f32::NEG_INFINITY])),
            Actuation::Motors([0.0, 0.0, 0.5, 0.0])
        );
        let off = Actuation::Off.encode(3);
        assert!(off.mode.is_empty() && off.controls.iter().all(|c| *c == 0.0));
    }

    proptest! {
        #[test]
        fn encode_then_decode_is_the_f32_rounding(
            m in proptest::array::uniform4(0.0f64..1.0),
            u in -100.0f64..100.0, t in proptest::array::uniform3(-10.0f64..10.0),
        ) {
            let r = |v: f64| f64::from(v as f32);
            let motors = Actuation::Motors(m);
            prop_assert_eq!(Actuation::decode(&motors.encode(1)), Actuation::Motors(m.map(r)));
            let torque = Vector3::from(t);
            let wrench = Actuation::Wrench { thrust: u, torque };
            prop_assert_eq!(
                Actuation::decode(&wrench.encode(1)),
                Actuation::Wrench { thrust: r(u), torque: torque.map(r) }
            );
        }
    }
}
