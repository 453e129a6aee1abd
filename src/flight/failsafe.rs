//! Failsafes against a client that went away, with PX4's parameters:
//!
//! * **ground-station link loss**: no HEARTBEAT from any ground station for COM_DL_LOSS_T
//!   takes NAV_DLL_ACT (off by default, as in PX4); it arms only once a ground station has
//!   been heard;
//! * **offboard loss**: offboard set points older than COM_OF_LOSS_T leave offboard for
//!   COM_OBL_RC_ACT (PX4's default: position mode, a hold here), and a hold then lands after
//!   COM_OBL_LAND_T (0: holds).
//!
//! * **position loss**: the estimator's horizontal position goes invalid (no GPS for longer
//!   than its dead reckoning lasts, EKF2_NOAID_TOUT): a vehicle in the air lands in place on
//!   its vertical estimate (barometer), as PX4's descend; until the position is back, actions
//!   that fly somewhere are refused.
//!
//! The first two timeouts are against the client's wall clock, so they are multiplied by the speed
//! factor ([`super::FlightLimits::client_timeout`]). Each failsafe is announced once
//! ([`super::Event::Notice`]), shows as the mode it flies, and as
//! [`Flight::failsafe`] (HEARTBEAT's system status CRITICAL) until a client takes over.
//! (Stick loss and the geofence live with the sticks and the fence.)

use super::{Flight, Phase, Setpoint};
use crate::control::Measurement;

/// What a failsafe does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reaction {
    /// Only the announcement.
    Warn,
    Hold,
    Return,
    Land,
}

impl Reaction {
    /// NAV_DLL_ACT: 0 off, 1 hold, 2 return, 3 land, 5 terminate and 6 lockdown (flown as land:
    /// a SITL has nothing to terminate, and stopping the motors in the air is no test).
    pub fn of_link_loss(value: i32) -> Self {
        match value {
            0 => Self::Warn,
            2 => Self::Return,
            3 | 5 | 6 => Self::Land,
            _ => Self::Hold,
        }
    }

    /// COM_OBL_RC_ACT: 0 position, 1 altitude, 2 manual and 5 hold are holds, 3 return, 4 land;
    /// 6 terminate and 7 disarm are flown as land.
    pub fn of_offboard_loss(value: i32) -> Self {
        match value {
            3 => Self::Return,
            4 | 6 | 7 => Self::Land,
            _ => Self::Hold,
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Self::Warn => "warning only",
            Self::Hold => "holding",
            Self::Return => "returning",
            Self::Land => "landing",
        }
    }
}

/// Which failsafe is flying the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Failsafe {
    DataLink,
    Offboard,
    Position,
}

/// What the failsafes remember.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Watch {
    /// Simulated time of the last ground-station HEARTBEAT (none heard yet: `None`).
    pub last_heartbeat: Option<f64>,
    /// The data link is declared lost.
    pub link_lost: bool,
    /// The failsafe in charge, until a client's action.
    pub active: Option<Failsafe>,
    /// A failsafe hold lands at this time.
    pub land_at: Option<f64>,
    /// The estimator's horizontal position is invalid.
    pub position_lost: bool,
    /// What the estimator last said (applied at the next update).
    pub position_valid: Option<bool>,
}

impl Flight {
    /// A ground station's HEARTBEAT arrived (now).
    pub fn ground_station_heartbeat(&mut self) {
        self.watch.last_heartbeat = Some(self.now);
    }

    /// The estimator's verdict on its horizontal position (checked at the next update).
    pub fn set_position_valid(&mut self, valid: bool) {
        self.watch.position_valid = Some(valid);
    }

    /// True while the horizontal position is invalid.
    pub fn position_lost(&self) -> bool {
        self.watch.position_lost
    }

    /// The reason to refuse `action` while the horizontal position is invalid, if it needs one.
    pub(super) fn needs_position(&self, action: &super::Action) -> Option<&'static str> {
        use super::Action;
        let fine = matches!(
            action,
            Action::Land | Action::Disarm | Action::Sticks(_) | Action::ChangeSpeed(_) | Action::Setpoint(_)
        );
        (self.watch.position_lost && !fine).then_some("no position estimate (GPS lost): only landing")
    }

    /// The position check of each update.
    pub(super) fn check_position(&mut self, t: f64, m: &Measurement) {
        let Some(valid) = self.watch.position_valid else { return };
        if valid != self.watch.position_lost {
            return;
        }
        self.watch.position_lost = !valid;
        if valid {
            self.notice("Position estimate regained".into(), false);
            return;
        }
        let flying = self.flying() && !matches!(self.phase, Phase::Land { .. });
        let reaction = if flying { Reaction::Land } else { Reaction::Warn };
        self.react(Failsafe::Position, reaction, t, m);
        self.notice(format!("Position estimate lost (no GPS): {}", reaction.describe()), true);
    }

    /// The failsafe flying the vehicle, if any.
    pub fn failsafe(&self) -> Option<Failsafe> {
        self.watch.active
    }

    /// A client took over: the failsafe hands back.
    pub(super) fn clear_failsafe(&mut self) {
        self.watch.active = None;
        self.watch.land_at = None;
    }

    /// The data-link check of each update.
    pub(super) fn check_data_link(&mut self, t: f64, m: &Measurement) {
        let Some(last) = self.watch.last_heartbeat else { return };
        let lost = t - last > self.limits.client_timeout(self.limits.link_timeout);
        if lost == self.watch.link_lost {
            return;
        }
        self.watch.link_lost = lost;
        if !lost {
            self.notice("Data link regained".into(), false);
            return;
        }
        let flying = self.flying() && !matches!(self.phase, Phase::Land { .. });
        let reaction = if flying { Reaction::of_link_loss(self.limits.link_loss_action) } else { Reaction::Warn };
        self.react(Failsafe::DataLink, reaction, t, m);
        self.notice(format!("Data link lost: {}", reaction.describe()), true);
    }

    /// Offboard set points stopped (PX4; ArduPilot's GUIDED holds in place, announced once).
    pub(super) fn offboard_lost(&mut self, guided: bool, t: f64, m: &Measurement) {
        if guided {
            self.notice("Guided set points stopped: holding".into(), true);
            return;
        }
        let reaction = Reaction::of_offboard_loss(self.limits.offboard_loss_action);
        self.react(Failsafe::Offboard, reaction, t, m);
        self.notice(format!("Offboard lost: {}", reaction.describe()), true);
    }

    fn react(&mut self, which: Failsafe, reaction: Reaction, t: f64, m: &Measurement) {
        match reaction {
            Reaction::Warn => return,
            Reaction::Hold => {
                self.brake_to_hold(t, m);
                let wait = self.limits.hold_before_land;
                self.watch.land_at = (which == Failsafe::Offboard && wait > 0.0).then_some(t + wait);
            }
            Reaction::Return => {
                self.hold(self.reference_point(m), m.euler.z);
                self.return_to_launch(t, m);
            }
            Reaction::Land => {
                self.ramp = (t, m.position.z);
                self.phase = Phase::Land { x: m.position.x, y: m.position.y, yaw: m.euler.z };
            }
        }
        self.pause_mission();
        self.watch.active = Some(which);
    }

    /// A failsafe hold whose time is up lands.
    pub(super) fn check_failsafe_landing(&mut self, t: f64, m: &Measurement) {
        let Some(at) = self.watch.land_at else { return };
        let holding = matches!(self.phase, Phase::Hold { .. } | Phase::Move { guided: false, .. });
        if !holding {
            self.watch.land_at = None;
        } else if t >= at {
            self.watch.land_at = None;
            self.notice("Failsafe hold over: landing".into(), true);
            self.ramp = (t, m.position.z);
            self.phase = Phase::Land { x: m.position.x, y: m.position.y, yaw: m.euler.z };
        }
    }
}

/// True when `sp` is a set point that a lost stream leaves in place (ArduPilot's GUIDED keeps
/// its last position target).
pub fn persists_in_guided(sp: Option<Setpoint>) -> bool {
    matches!(sp, Some(Setpoint::Position { position: Some(_), .. }))
}
