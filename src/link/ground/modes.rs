//! Mode changes: MAV_CMD_DO_SET_MODE and the legacy SET_MODE message, decoded by the
//! personality into one of the flight layer's modes and applied as an [`Action`].

use super::outbox::Outbox;
use super::{refuse, GroundStation, Sender};
use crate::flight::{Action, Mode};
use crate::link::personality::ModeRequest;
use crate::params::Param;
use crate::pilot::Pilot;
use mavlink::dialects::common::MavResult;

/// The action that enters `mode`.
pub fn action_for(mode: Mode, pilot: &Pilot) -> Action {
    match mode {
        Mode::Hold => Action::Hold,
        Mode::Position => Action::PositionHold,
        Mode::Takeoff => Action::Takeoff { altitude: pilot.params().get(Param::MIS_TAKEOFF_ALT) },
        Mode::Land => Action::Land,
        Mode::ReturnToLaunch => Action::ReturnToLaunch,
        Mode::Offboard => Action::Offboard { guided: false },
        Mode::Guided => Action::Offboard { guided: true },
        Mode::Mission => Action::Mission,
    }
}

/// Enters the requested mode: ACCEPTED, DENIED when it does not fit the flight phase, or
/// UNSUPPORTED for a mode this vehicle does not fly (manual, acro, mission, ...).
pub fn set_mode(gs: &GroundStation, pilot: &mut Pilot, request: ModeRequest, out: &mut Outbox) -> MavResult {
    match request {
        ModeRequest::Unsupported => {
            refuse(out, "mode not supported");
            MavResult::MAV_RESULT_UNSUPPORTED
        }
        ModeRequest::Set(mode) => {
            let action = action_for(mode, pilot);
            gs.run(pilot, &action, out)
        }
    }
}

/// The SET_MODE message. PX4 does not acknowledge it; ArduPilot answers a COMMAND_ACK whose
/// command is SET_MODE's message id.
pub fn set_mode_message(gs: &GroundStation, pilot: &mut Pilot, from: Sender, custom_mode: u32, out: &mut Outbox) {
    let request = gs.personality.decode_set_mode(custom_mode);
    let result = set_mode(gs, pilot, request, out);
    if let Some(command) = gs.personality.set_mode_ack() {
        // SET_MODE's id is not a MAV_CMD, so the ack is built from the raw id.
        super::commands::raw_ack(out, from, command, result);
    }
}
