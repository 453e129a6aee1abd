//! Ports and identities of vehicle instances, as PX4's SITL numbers them.
//!
//! Instance N (0, 1, ...) of the plant listens on UDP `4560 + N`, PX4's simulator port, so
//! several plants can run side by side.

/// PX4's simulator port for instance 0.
pub const SIM_BASE_PORT: u16 = 4560;

/// MAVLink component id of the simulator's frames: a component id PX4 does not use.
pub const SIM_COMPONENT_ID: u8 = 51;

/// The plant's UDP port for `instance`, or `None` past the last port.
pub fn sim_port(instance: u16) -> Option<u16> {
    SIM_BASE_PORT.checked_add(instance)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn instances_count_up_from_px4s_simulator_port() {
        assert_eq!(sim_port(0), Some(4560));
        assert_eq!(sim_port(3), Some(4563));
        assert_eq!(sim_port(u16::MAX), None);
    }
}
