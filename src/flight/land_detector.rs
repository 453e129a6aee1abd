//! Landed or airborne, from contact and motion (after PX4's multicopter land detector).
//!
//! Absolute height cannot tell: a plant's ground need not be at home's height, and a
//! vehicle may land on a roof. What tells is the physics of contact: a vehicle that is still
//! (speed below [`STILL_SPEED`], rotation below [`STILL_ROTATION`]) while its thrust is well
//! below its weight (below [`CONTACT_THRUST`] of the modelled hover thrust) is held up by
//! something, the ground; so is one that is still with its motors off, and one that a
//! descending reference (a landing) has left more than [`CONTACT_LAG`] behind without it
//! moving: the loop pushes down and nothing gives. (Only a descent counts for that: a
//! vehicle lighter than its model hovers still above a fixed target.) Seen so for
//! [`LAND_DETECT_TIME`], it is landed, and the height it stands at is its ground. It is
//! airborne again once it rises [`LIFTOFF_HEIGHT`] above that ground or climbs faster than
//! [`LIFTOFF_SPEED`].
//!
//! The first state seen decides the start: still with the motors off is landed (on the
//! ground at boot); moving, or motors running, is airborne.

use crate::control::Measurement;

/// m/s: slower than this the vehicle is still.
pub const STILL_SPEED: f64 = 0.3;
/// rad/s: rotating slower than this (PX4's LNDMC_ROT_MAX, 20 °/s) the vehicle is still.
pub const STILL_ROTATION: f64 = 0.35;
/// Thrust over the modelled hover thrust below which a still vehicle is on the ground.
pub const CONTACT_THRUST: f64 = 0.3;
/// m: a descending reference this far below a still vehicle means the ground holds it.
pub const CONTACT_LAG: f64 = 0.3;
/// s: contact this long is a landing.
pub const LAND_DETECT_TIME: f64 = 0.3;
/// m above the ground it landed on: airborne.
pub const LIFTOFF_HEIGHT: f64 = 0.2;
/// m/s of climb: airborne.
pub const LIFTOFF_SPEED: f64 = 0.5;

/// The land detector's state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LandDetector {
    /// None until the first measurement.
    landed: Option<bool>,
    /// Height of the ground it stands on (paper frame, Up), m.
    ground: f64,
    contact_since: Option<f64>,
    /// The last thrust command over the modelled hover thrust (None: unknown).
    thrust_ratio: Option<f64>,
}

impl LandDetector {
    /// True while on the ground (also before the first measurement).
    pub fn landed(&self) -> bool {
        self.landed.unwrap_or(true)
    }

    /// The height of the ground it last stood on (paper frame, Up), m.
    pub fn ground_height(&self) -> f64 {
        self.ground
    }

    /// The thrust just commanded, over the modelled hover thrust.
    pub fn set_thrust_ratio(&mut self, ratio: f64) {
        self.thrust_ratio = ratio.is_finite().then_some(ratio);
    }

    /// One observation at time `t` s; `motors_on` is false while disarmed or idle;
    /// `descent_lag` is how far a descending reference is below the vehicle, m (0 when the
    /// reference is not descending).
    pub fn update(&mut self, t: f64, m: &Measurement, motors_on: bool, descent_lag: f64) {
        let still = m.velocity.norm() < STILL_SPEED && m.rates.norm() < STILL_ROTATION;
        if !motors_on {
            self.thrust_ratio = None;
        }
        match self.landed {
            None => {
                self.landed = Some(still && !motors_on);
                self.ground = m.position.z;
            }
            Some(true) => {
                if m.position.z > self.ground + LIFTOFF_HEIGHT || m.velocity.z > LIFTOFF_SPEED {
                    self.landed = Some(false);
                    self.contact_since = None;
                }
            }
            Some(false) => {
                let held_up =
                    !motors_on || self.thrust_ratio.is_some_and(|r| r < CONTACT_THRUST) || descent_lag > CONTACT_LAG;
                if !(still && held_up) {
                    self.contact_since = None;
                } else if t - *self.contact_since.get_or_insert(t) >= LAND_DETECT_TIME {
                    self.landed = Some(true);
                    self.ground = m.position.z;
                    self.contact_since = None;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::V3;

    fn at(z: f64, vz: f64) -> Measurement {
        Measurement { position: V3::new(0.0, 0.0, z), velocity: V3::new(0.0, 0.0, vz), ..Default::default() }
    }

    #[test]
    fn contact_at_any_height_lands_and_climbing_off_it_takes_off() {
        let mut d = LandDetector::default();
        // Boot on a roof 30 m above home: still, so landed there.
        d.update(0.0, &at(30.0, 0.0), false, 0.0);
        assert!(d.landed());
        assert_eq!(d.ground_height(), 30.0);
        // Take-off: a climb of 0.2 m is not yet airborne, 0.25 m is.
        d.set_thrust_ratio(1.2);
        d.update(1.0, &at(30.15, 0.3), true, 0.0);
        assert!(d.landed());
        d.update(1.1, &at(30.25, 0.3), true, 0.0);
        assert!(!d.landed());
        // Hovering still at hover thrust is not contact, however long.
        d.set_thrust_ratio(1.0);
        (0..100).for_each(|k| d.update(2.0 + f64::from(k) * 0.1, &at(35.0, 0.0), true, 0.0));
        assert!(!d.landed());
        // Descending is not still.
        d.set_thrust_ratio(0.1);
        (0..10).for_each(|k| d.update(20.0 + f64::from(k) * 0.1, &at(29.0, -0.7), true, 0.0));
        assert!(!d.landed());
        // Touchdown on the ground 1 m below home: still and held up for LAND_DETECT_TIME.
        d.update(30.0, &at(-1.0, 0.0), true, 0.0);
        d.update(30.29, &at(-1.0, 0.0), true, 0.0);
        assert!(!d.landed());
        d.update(30.3, &at(-1.0, 0.0), true, 0.0);
        assert!(d.landed());
        assert_eq!(d.ground_height(), -1.0);
    }

    #[test]
    fn a_spinning_or_unknown_thrust_vehicle_is_not_taken_for_landed() {
        let mut d = LandDetector::default();
        d.update(0.0, &at(5.0, -2.0), false, 0.0);
        assert!(!d.landed(), "moving at boot: airborne");
        // Still, motors on, thrust unknown: no contact.
        (0..10).for_each(|k| d.update(f64::from(k), &at(5.0, 0.0), true, 0.0));
        assert!(!d.landed());
        // Low thrust but rotating fast (a tumbling vehicle): no contact.
        d.set_thrust_ratio(0.0);
        let spinning = Measurement { rates: V3::new(0.0, 0.0, 1.0), ..at(5.0, 0.0) };
        (0..10).for_each(|k| d.update(20.0 + f64::from(k), &spinning, true, 0.0));
        assert!(!d.landed());
        // Thrust at hover, but a landing's reference 0.5 m below and the vehicle still: the
        // ground holds it.
        let mut pushed = LandDetector::default();
        pushed.set_thrust_ratio(1.0);
        pushed.update(0.0, &at(2.0, -0.7), true, 0.0);
        pushed.update(1.0, &at(0.0, 0.0), true, 0.2);
        pushed.update(1.5, &at(0.0, 0.0), true, 0.2);
        assert!(!pushed.landed(), "0.2 m behind is still following");
        pushed.update(1.6, &at(0.0, 0.0), true, 0.5);
        pushed.update(2.0, &at(0.0, 0.0), true, 0.9);
        assert!(pushed.landed());
        // Motors off and still: on the ground.
        d.update(40.0, &at(0.0, 0.0), false, 0.0);
        d.update(40.5, &at(0.0, 0.0), false, 0.0);
        assert!(d.landed());
    }
}
