//! The flight battery: a LiPo pack with an internal resistance, drained by the rotors.
//!
//! Model (deterministic, evaluated once per step with the rotor thrusts held):
//!
//! * Rotor power, momentum theory: the ideal induced power of a rotor of disc area A in hover
//!   is P_i = T^{3/2} / √(2 ρ A); the shaft power is P_i / FM (figure of merit), the electrical
//!   power drawn from the pack P_i / (FM · η) with η the motor and ESC efficiency. The pack
//!   also feeds the avionics (a constant P_0).
//! * Pack: n cells in series, open-circuit voltage V_oc = n · v_cell(SoC) from a LiPo discharge
//!   curve ([`CELL_OCV`], linear between its points), internal resistance R = n · r_cell.
//!   The terminal voltage under a current I is V = V_oc − I R (the voltage sag), and the
//!   current that delivers a power P solves P = (V_oc − I R) I:
//!   I = (V_oc − √(V_oc² − 4 R P)) / 2R, computed as 2P / (V_oc + √(V_oc² − 4 R P)) (no
//!   cancellation, and P / V_oc when R = 0). A demand above the pack's maximum V_oc² / 4R
//!   draws I = V_oc / 2R (the maximum-power point).
//! * Charge: the consumed charge integrates the current, Q += I · dt (1 mAh = 3.6 A·s); the
//!   state of charge is SoC = SoC_0 − Q / C, down to 0 (empty: the ESCs cut out).
//!
//! Defaults: a 4S 5000 mAh pack, 6 mΩ per cell, 13" rotors (FM 0.65, η 0.75), 5 W of
//! avionics. The paper's 2.4 kg vehicle then hovers on about 260 W (17 A at 15 V) and
//! reaches 15 % after about 15 minutes.

use serde::{Deserialize, Serialize};

/// One mAh in A·s.
pub const AS_PER_MAH: f64 = 3.6;

/// LiPo open-circuit voltage per cell, V, at state of charge 0, 0.1, …, 1.
pub const CELL_OCV: [f64; 11] = [3.27, 3.69, 3.73, 3.77, 3.79, 3.82, 3.87, 3.92, 3.98, 4.06, 4.20];

/// The `[battery]` section of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    /// Capacity C, mAh.
    pub capacity_mah: f64,
    /// Cells in series n.
    pub cells: u8,
    /// State of charge at t = 0, fraction of the capacity.
    pub start_charge: f64,
    /// Internal resistance per cell r_cell, Ω.
    pub cell_resistance: f64,
    /// Rotor diameter, m (disc area A = π d² / 4).
    pub rotor_diameter: f64,
    /// Rotor figure of merit FM (ideal induced power / shaft power).
    pub figure_of_merit: f64,
    /// Motor and ESC efficiency η (shaft power / electrical power).
    pub efficiency: f64,
    /// Air density ρ, kg/m³.
    pub air_density: f64,
    /// Avionics power P_0, W.
    pub avionics_power: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            capacity_mah: 5000.0,
            cells: 4,
            start_charge: 1.0,
            cell_resistance: 0.006,
            rotor_diameter: 0.33,
            figure_of_merit: 0.65,
            efficiency: 0.75,
            air_density: 1.225,
            avionics_power: 5.0,
        }
    }
}

/// Largest cell count (MAVLink's BATTERY_STATUS carries 14 cell voltages).
pub const MAX_CELLS: u8 = 14;
/// Largest capacity accepted, mAh.
pub const MAX_CAPACITY_MAH: f64 = 1e6;

impl BatteryParams {
    /// Why these parameters are unusable, if they are: `(field, reason)`.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        let positive = |field: &'static str, v: f64, max: f64| {
            if v.is_finite() && v > 0.0 && v <= max {
                Ok(())
            } else {
                Err((field, format!("must be in (0, {max}], got {v}")))
            }
        };
        positive("capacity_mah", self.capacity_mah, MAX_CAPACITY_MAH)?;
        if !(1..=MAX_CELLS).contains(&self.cells) {
            return Err(("cells", format!("must be 1 to {MAX_CELLS}, got {}", self.cells)));
        }
        if !(self.start_charge.is_finite() && (0.0..=1.0).contains(&self.start_charge)) {
            return Err(("start_charge", format!("must be in [0, 1], got {}", self.start_charge)));
        }
        if !(self.cell_resistance.is_finite() && (0.0..=1.0).contains(&self.cell_resistance)) {
            return Err(("cell_resistance", format!("must be in [0, 1] ohm, got {}", self.cell_resistance)));
        }
        positive("rotor_diameter", self.rotor_diameter, 10.0)?;
        positive("figure_of_merit", self.figure_of_merit, 1.0)?;
        positive("efficiency", self.efficiency, 1.0)?;
        positive("air_density", self.air_density, 10.0)?;
        if !(self.avionics_power.is_finite() && (0.0..=1e4).contains(&self.avionics_power)) {
            return Err(("avionics_power", format!("must be in [0, 10000] W, got {}", self.avionics_power)));
        }
        Ok(())
    }

    /// Internal resistance of the pack R = n · r_cell, Ω.
    pub fn resistance(&self) -> f64 {
        f64::from(self.cells) * self.cell_resistance
    }

    /// Electrical power the rotors draw at these thrusts (N, each clamped at 0), W, plus the
    /// avionics: Σ T_i^{3/2} / (√(2 ρ A) · FM · η) + P_0.
    pub fn power(&self, thrusts: &[f64; 4]) -> f64 {
        let area = std::f64::consts::PI * self.rotor_diameter * self.rotor_diameter / 4.0;
        let induced = (2.0 * self.air_density * area).sqrt();
        let per_rotor = |t: f64| if t.is_finite() && t > 0.0 { t * t.sqrt() } else { 0.0 };
        let rotors: f64 = thrusts.iter().map(|&t| per_rotor(t)).sum();
        rotors / (induced * self.figure_of_merit * self.efficiency) + self.avionics_power
    }
}

/// Open-circuit voltage of one cell at state of charge `soc` (clamped to [0, 1]), V.
pub fn cell_ocv(soc: f64) -> f64 {
    let s = if soc.is_finite() { soc.clamp(0.0, 1.0) } else { 0.0 };
    let last = CELL_OCV.len() - 1;
    let x = s * last as f64;
    let i = (x.floor() as usize).min(last - 1);
    let f = x - i as f64;
    CELL_OCV[i] + f * (CELL_OCV[i + 1] - CELL_OCV[i])
}

/// The current (A) a source of open-circuit voltage `v_oc` and internal resistance `r`
/// delivers to a load of power `p` (module docs), and whether the load asked more than the
/// source's maximum power.
pub fn load_current(v_oc: f64, r: f64, p: f64) -> (f64, bool) {
    let p = if p.is_finite() { p.max(0.0) } else { 0.0 };
    if v_oc <= 0.0 {
        return (0.0, p > 0.0);
    }
    let disc = v_oc * v_oc - 4.0 * r * p;
    if disc < 0.0 {
        (v_oc / (2.0 * r), true)
    } else {
        (2.0 * p / (v_oc + disc.sqrt()), false)
    }
}

/// The battery's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    params: BatteryParams,
    /// Consumed charge Q, mAh.
    consumed_mah: f64,
    /// Consumed energy, J.
    consumed_j: f64,
    /// Current of the last step, A.
    current: f64,
    /// Terminal voltage under that current, V.
    voltage: f64,
}

impl Battery {
    /// A pack at its start charge, at rest.
    pub fn new(params: BatteryParams) -> Self {
        let mut b = Self { params, consumed_mah: 0.0, consumed_j: 0.0, current: 0.0, voltage: 0.0 };
        b.voltage = b.open_circuit_voltage();
        b
    }

    pub fn params(&self) -> &BatteryParams {
        &self.params
    }

    /// State of charge, fraction of the capacity: SoC_0 − Q / C, at least 0.
    pub fn charge(&self) -> f64 {
        (self.params.start_charge - self.consumed_mah / self.params.capacity_mah).max(0.0)
    }

    /// True once the charge is gone: the pack delivers nothing.
    pub fn is_empty(&self) -> bool {
        self.charge() <= 0.0
    }

    /// V_oc = n · v_cell(SoC), V.
    pub fn open_circuit_voltage(&self) -> f64 {
        f64::from(self.params.cells) * cell_ocv(self.charge())
    }

    /// Terminal voltage of the last step, V.
    pub fn voltage(&self) -> f64 {
        self.voltage
    }

    /// Current of the last step, A.
    pub fn current(&self) -> f64 {
        self.current
    }

    /// Consumed charge, mAh.
    pub fn consumed_mah(&self) -> f64 {
        self.consumed_mah
    }

    /// Consumed energy, J.
    pub fn consumed_joules(&self) -> f64 {
        self.consumed_j
    }

    /// Draws the power of `thrusts` (N per rotor) for `dt` seconds.
    pub fn draw(&mut self, thrusts: &[f64; 4], dt: f64) {
        self.draw_power(self.params.power(thrusts), dt);
    }

    /// Draws `power` (W) for `dt` seconds: the current and voltage at the start of the step,
    /// the charge integrated over it. An empty pack delivers nothing.
    pub fn draw_power(&mut self, power: f64, dt: f64) {
        let v_oc = self.open_circuit_voltage();
        if self.is_empty() {
            self.current = 0.0;
            self.voltage = v_oc;
            return;
        }
        let r = self.params.resistance();
        let (i, _) = load_current(v_oc, r, power);
        self.current = i;
        self.voltage = v_oc - i * r;
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        self.consumed_mah += i * dt / AS_PER_MAH;
        self.consumed_j += self.voltage * i * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn the_voltage_sags_as_the_hand_calculation_says() {
        // 4S at full charge: V_oc = 4 · 4.20 = 16.8 V, R = 4 · 0.006 = 0.024 Ω. For 252 W:
        // 0.024 I² − 16.8 I + 252 = 0 → I = (16.8 − √(282.24 − 24.192)) / 0.048
        // = (16.8 − 16.06387) / 0.048 = 15.3360 A, V = 16.8 − 0.024 · 15.3360 = 16.43194 V.
        let mut b = Battery::new(BatteryParams::default());
        assert_relative_eq!(b.voltage(), 16.8, epsilon = 1e-12);
        b.draw_power(252.0, 1e-3);
        assert_relative_eq!(b.current(), 15.33598, epsilon = 1e-4);
        assert_relative_eq!(b.voltage(), 16.43194, epsilon = 1e-4);
        assert_relative_eq!(b.voltage() * b.current(), 252.0, epsilon = 1e-9);
        // Without a resistance there is no sag: I = P / V_oc.
        let mut ideal = Battery::new(BatteryParams { cell_resistance: 0.0, ..Default::default() });
        ideal.draw_power(252.0, 1e-3);
        assert_relative_eq!(ideal.current(), 15.0, epsilon = 1e-12);
        assert_relative_eq!(ideal.voltage(), 16.8, epsilon = 1e-12);
    }

    #[test]
    fn beyond_the_maximum_power_the_pack_gives_its_maximum_power_point() {
        // V_oc² / 4R = 16.8² / 0.096 = 2940 W.
        let (i, over) = load_current(16.8, 0.024, 5000.0);
        assert!(over);
        assert_relative_eq!(i, 350.0, epsilon = 1e-9);
        let (i, over) = load_current(16.8, 0.024, 2940.0);
        assert!(!over);
        assert_relative_eq!(i, 350.0, epsilon = 1e-6);
    }

    #[test]
    fn the_consumed_charge_integrates_the_current() {
        // A constant 3.6 A·s per step of 1 s is 1 mAh per step; with R = 0 and the charge
        // staying on one linear piece of the curve the current is P / V_oc(SoC).
        let p = BatteryParams { cell_resistance: 0.0, capacity_mah: 1000.0, ..Default::default() };
        let mut b = Battery::new(p);
        let mut expect = 0.0;
        for _ in 0..100 {
            let i = 50.0 / b.open_circuit_voltage();
            expect += i / AS_PER_MAH;
            b.draw_power(50.0, 1.0);
        }
        assert_relative_eq!(b.consumed_mah(), expect, epsilon = 1e-9);
        assert_relative_eq!(b.charge(), 1.0 - expect / 1000.0, epsilon = 1e-12);
        // Energy: V · I · dt with V = V_oc here, i.e. exactly P · t.
        assert_relative_eq!(b.consumed_joules(), 5000.0, epsilon = 1e-9);
    }

    #[test]
    fn an_empty_pack_delivers_nothing_and_stays_empty() {
        let p = BatteryParams { start_charge: 0.0001, capacity_mah: 1.0, ..Default::default() };
        let mut b = Battery::new(p);
        for _ in 0..10 {
            b.draw_power(100.0, 1.0);
        }
        assert!(b.is_empty());
        assert_eq!(b.current(), 0.0);
        assert_eq!(b.charge(), 0.0);
        assert_relative_eq!(b.voltage(), 4.0 * 3.27, epsilon = 1e-12);
    }

    #[test]
    fn the_default_vehicle_hovers_for_about_a_quarter_of_an_hour() {
        // The paper's 2.4 kg at 9.8 m/s²: 5.88 N per rotor.
        let mut b = Battery::new(BatteryParams::default());
        let hover = [2.4 * 9.8 / 4.0; 4];
        let p = b.params().power(&hover);
        assert!((240.0..280.0).contains(&p), "hover power {p} W");
        let mut t = 0.0;
        while b.charge() > 0.15 {
            b.draw(&hover, 1.0);
            t += 1.0;
        }
        assert!((13.0 * 60.0..17.0 * 60.0).contains(&t), "15 % after {t} s");
    }

    #[test]
    fn the_discharge_curve_interpolates_and_clamps() {
        assert_relative_eq!(cell_ocv(1.0), 4.20);
        assert_relative_eq!(cell_ocv(0.0), 3.27);
        assert_relative_eq!(cell_ocv(0.95), 4.13, epsilon = 1e-12);
        assert_relative_eq!(cell_ocv(2.0), 4.20);
        assert_relative_eq!(cell_ocv(f64::NAN), 3.27);
        assert!(CELL_OCV.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = |p: BatteryParams| p.check().unwrap_err().0;
        let d = BatteryParams::default();
        assert!(d.check().is_ok());
        assert_eq!(bad(BatteryParams { capacity_mah: 0.0, ..d }), "capacity_mah");
        assert_eq!(bad(BatteryParams { capacity_mah: f64::NAN, ..d }), "capacity_mah");
        assert_eq!(bad(BatteryParams { cells: 0, ..d }), "cells");
        assert_eq!(bad(BatteryParams { cells: 15, ..d }), "cells");
        assert_eq!(bad(BatteryParams { start_charge: 1.5, ..d }), "start_charge");
        assert_eq!(bad(BatteryParams { efficiency: 0.0, ..d }), "efficiency");
        assert_eq!(bad(BatteryParams { avionics_power: -1.0, ..d }), "avionics_power");
    }
}
