//! The battery's `BATTERY_STATUS`, sent with the step at [`BATTERY_RATE_HZ`] of simulated time.
//!
//! Fields as the common dialect defines them: cell voltages in mV (cells 1-10 in `voltages`,
//! 11-14 in `voltages_ext`; unused cells `UINT16_MAX` in the first array and 0 in the
//! extension), `current_battery` in cA, `current_consumed` in mAh, `energy_consumed` in hJ,
//! `battery_remaining` in whole per cent (truncated, as PX4 sends it), `time_remaining` in s at
//! the present current (0 = not known). The plant does not judge the charge: `charge_state`
//! is UNDEFINED, the autopilot's thresholds decide.

use mavlink::dialects::common::{
    MavBatteryChargeState, MavBatteryFault, MavBatteryFunction, MavBatteryMode, MavBatteryType, BATTERY_STATUS_DATA,
};
use plant::battery::{Battery, AS_PER_MAH};

/// How often BATTERY_STATUS goes out, Hz of simulated time.
pub const BATTERY_RATE_HZ: u64 = 10;
/// Cells in `voltages`; the rest go to `voltages_ext`.
const MAIN_CELLS: usize = 10;
/// An unused cell in `voltages`.
const NO_CELL: u16 = u16::MAX;
/// Unknown temperature.
const NO_TEMPERATURE: i16 = i16::MAX;

fn clamp_i32(v: f64) -> i32 {
    if v.is_finite() {
        v.round().clamp(0.0, f64::from(i32::MAX)) as i32
    } else {
        0
    }
}

/// The BATTERY_STATUS of `b`.
pub fn battery_status(b: &Battery) -> BATTERY_STATUS_DATA {
    let p = b.params();
    let cells = usize::from(p.cells);
    let cell_mv = (b.voltage() / f64::from(p.cells) * 1e3).round().clamp(0.0, f64::from(NO_CELL - 1)) as u16;
    let mut voltages = [NO_CELL; MAIN_CELLS];
    let mut voltages_ext = [0u16; 4];
    for i in 0..cells {
        match voltages.get_mut(i) {
            Some(v) => *v = cell_mv,
            None => voltages_ext[i - MAIN_CELLS] = cell_mv,
        }
    }
    let current = b.current();
    let left_mah = b.charge() * p.capacity_mah;
    BATTERY_STATUS_DATA {
        id: 0,
        battery_function: MavBatteryFunction::MAV_BATTERY_FUNCTION_ALL,
        mavtype: MavBatteryType::MAV_BATTERY_TYPE_LIPO,
        temperature: NO_TEMPERATURE,
        voltages,
        current_battery: (current * 100.0).round().clamp(0.0, f64::from(i16::MAX)) as i16,
        current_consumed: clamp_i32(b.consumed_mah()),
        energy_consumed: clamp_i32(b.consumed_joules() / 100.0),
        battery_remaining: (b.charge() * 100.0).floor().clamp(0.0, 100.0) as i8,
        time_remaining: if current > 0.0 { clamp_i32(left_mah * AS_PER_MAH / current) } else { 0 },
        charge_state: MavBatteryChargeState::MAV_BATTERY_CHARGE_STATE_UNDEFINED,
        voltages_ext,
        mode: MavBatteryMode::MAV_BATTERY_MODE_UNKNOWN,
        fault_bitmask: MavBatteryFault::empty(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::battery::BatteryParams;

    #[test]
    fn a_4s_pack_fills_four_cells_and_marks_the_rest_unused() {
        let mut b = Battery::new(BatteryParams { capacity_mah: 1000.0, ..Default::default() });
        b.draw_power(252.0, 36.0); // 15.336 A for 36 s: 153.36 mAh
        let m = battery_status(&b);
        assert_eq!(&m.voltages[..4], &[4108; 4]); // 16.43194 V / 4
        assert!(m.voltages[4..].iter().all(|&v| v == u16::MAX));
        assert_eq!(m.voltages_ext, [0; 4]);
        assert_eq!(m.current_battery, 1534);
        assert_eq!(m.current_consumed, 153);
        assert_eq!(m.energy_consumed, 91); // 252 W · 36 s = 9072 J
        assert_eq!(m.battery_remaining, 84); // 84.66 % truncated
        assert_eq!(m.fault_bitmask, MavBatteryFault::empty());
    }

    #[test]
    fn a_12s_pack_goes_on_in_the_extension() {
        let b = Battery::new(BatteryParams { cells: 12, ..Default::default() });
        let m = battery_status(&b);
        assert!(m.voltages.iter().all(|&v| v == 4200));
        assert_eq!(m.voltages_ext, [4200, 4200, 0, 0]);
        assert_eq!((m.battery_remaining, m.time_remaining), (100, 0));
    }
}
