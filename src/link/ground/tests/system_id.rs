//! A vehicle with another system id than 1 (`MAV_SYS_ID`, one of several vehicles): frames for
//! it or for everyone (0) are answered, frames for another vehicle are ignored.

use super::*;

const ARM: MavCmd = MavCmd::MAV_CMD_COMPONENT_ARM_DISARM;
/// This vehicle's system id (instance 2).
const OURS: u8 = 3;

fn rig() -> Rig {
    let mut rig = Rig::on_ground(Personality::Px4);
    rig.gs.system_id = OURS;
    rig
}

#[test]
fn commands_for_another_vehicle_are_ignored() {
    let mut rig = rig();
    for other in [1, 2, 4, 255] {
        let out = rig.send(long_msg(ARM, p12(1.0, 0.0), (other, 1)));
        assert!(out.frames.is_empty(), "system {other}: nothing at all, not even a refusal");
        assert!(!rig.pilot.armed());
        let out = rig.send(list_msg((other, 0)));
        assert!(param_values(&out).is_empty(), "system {other}: no parameters");
        let out = rig.send(set_mode_msg(4 << 16 | 3 << 24, other));
        assert!(out.frames.is_empty(), "system {other}: SET_MODE ignored");
        let out = rig.unknown_command(31_999, (other, 1));
        assert!(raw_acks(&out).is_empty(), "system {other}: an unknown command is not ours to refuse");
    }
}

#[test]
fn commands_for_this_vehicle_or_everyone_are_answered() {
    let mut rig = rig();
    let out = rig.send(long_msg(ARM, p12(1.0, 0.0), (OURS, 1)));
    assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED);
    assert!(rig.pilot.armed());
    let out = rig.send(long_msg(ARM, p12(0.0, 0.0), (0, 0)));
    assert_eq!(ack(&out, ARM), MavResult::MAV_RESULT_ACCEPTED, "a broadcast command");
    assert!(!rig.pilot.armed());
    assert_eq!(param_values(&rig.send(list_msg((OURS, 1)))).len(), DEFINITIONS.len());
    assert_eq!(param_values(&rig.send(list_msg((0, 0)))).len(), DEFINITIONS.len());
}
