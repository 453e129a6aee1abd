//! What a plan may contain. Each item is checked as it arrives and the whole plan once
//! complete; a refusal names the MAV_MISSION_RESULT and says why, and the upload ends with
//! the stored plan untouched.
//!
//! * frames: GLOBAL, GLOBAL_RELATIVE_ALT and their _INT forms; MISSION too for items
//!   without a position. Anything else (local, terrain, body frames) is UNSUPPORTED_FRAME.
//! * missions: the navigation commands this vehicle flies (waypoint, take-off, land, return,
//!   loiter time / unlimited, delay), DO_CHANGE_SPEED, DO_JUMP, DO_SET_HOME; other navigation
//!   commands are UNSUPPORTED; every other command (camera, gimbal, ...) is kept and skipped
//!   in flight.
//! * fences: polygon inclusion / exclusion vertices (param1 the vertex count, at least 3,
//!   the same for each vertex of one polygon), circles (param1 the radius), return point.
//! * rally: rally points.
//! * positions: latitude within ±90°, longitude within ±180°, a finite altitude within
//!   ±[`MAX_ALTITUDE`] m.

#![allow(deprecated)]

use super::store::{is_global, StoredItem};
use mavlink::dialects::common::{MavCmd, MavFrame, MavMissionResult, MavMissionType};
use num_traits::ToPrimitive;

/// Most items per plan.
pub const MISSION_CAPACITY: usize = 2000;
pub const FENCE_CAPACITY: usize = 1000;
pub const RALLY_CAPACITY: usize = 100;
/// The largest altitude an item may ask for, m.
pub const MAX_ALTITUDE: f32 = 10_000.0;
/// MAV_CMD ids below this are navigation commands (MAV_CMD_NAV_LAST is 95).
const NAV_LAST: u32 = 95;

/// A refusal: the result code and why.
pub type Refusal = (MavMissionResult, String);

/// The capacity of a plan type.
pub fn capacity(kind: MavMissionType) -> usize {
    match kind {
        MavMissionType::MAV_MISSION_TYPE_FENCE => FENCE_CAPACITY,
        MavMissionType::MAV_MISSION_TYPE_RALLY => RALLY_CAPACITY,
        _ => MISSION_CAPACITY,
    }
}

fn refuse<T>(result: MavMissionResult, why: String) -> Result<T, Refusal> {
    Err((result, why))
}

/// True for the frames a positional item may use: the global ones, but not the terrain
/// frames (the SITL has no terrain data).
fn global_frame(frame: MavFrame) -> bool {
    is_global(frame)
        && !matches!(frame, MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
}

/// Whether a command carries a position, or is flown without one, or is not flown at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Positional,
    /// Flown, without a position (or with an optional one: DO_SET_HOME).
    Plain,
    /// Kept and skipped in flight.
    Skipped,
}

fn mission_kind(c: MavCmd) -> Result<Kind, ()> {
    use MavCmd as C;
    match c {
        C::MAV_CMD_NAV_WAYPOINT
        | C::MAV_CMD_NAV_TAKEOFF
        | C::MAV_CMD_NAV_LAND
        | C::MAV_CMD_NAV_LOITER_TIME
        | C::MAV_CMD_NAV_LOITER_UNLIM => Ok(Kind::Positional),
        C::MAV_CMD_NAV_RETURN_TO_LAUNCH
        | C::MAV_CMD_NAV_DELAY
        | C::MAV_CMD_DO_CHANGE_SPEED
        | C::MAV_CMD_DO_JUMP
        | C::MAV_CMD_DO_SET_HOME => Ok(Kind::Plain),
        other if other.to_u32().is_some_and(|n| n <= NAV_LAST) => Err(()),
        C::MAV_CMD_NAV_FENCE_RETURN_POINT
        | C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
        | C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        | C::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
        | C::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        | C::MAV_CMD_NAV_RALLY_POINT => Err(()),
        _ => Ok(Kind::Skipped),
    }
}

/// The position of a positional item: in range and finite.
fn check_position(item: &StoredItem, seq: usize) -> Result<(), Refusal> {
    let (lat, lon) = item.float_xy();
    if lat.abs() > 90.0 {
        return refuse(
            MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            format!("item {seq}: latitude {lat} out of range"),
        );
    }
    if lon.abs() > 180.0 {
        return refuse(
            MavMissionResult::MAV_MISSION_INVALID_PARAM6_Y,
            format!("item {seq}: longitude {lon} out of range"),
        );
    }
    if !(item.z.is_finite() && item.z.abs() <= MAX_ALTITUDE) {
        return refuse(
            MavMissionResult::MAV_MISSION_INVALID_PARAM7,
            format!("item {seq}: altitude {} invalid", item.z),
        );
    }
    Ok(())
}

fn check_frame(item: &StoredItem, seq: usize, positional: bool) -> Result<(), Refusal> {
    let ok = global_frame(item.frame) || (!positional && item.frame == MavFrame::MAV_FRAME_MISSION);
    if ok {
        Ok(())
    } else {
        refuse(
            MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            format!("item {seq}: frame {:?} not supported", item.frame),
        )
    }
}

/// Checks item `seq` of a plan of `count` items.
pub fn item(kind: MavMissionType, it: &StoredItem, seq: usize, count: usize) -> Result<(), Refusal> {
    match kind {
        MavMissionType::MAV_MISSION_TYPE_FENCE => fence_item(it, seq),
        MavMissionType::MAV_MISSION_TYPE_RALLY => {
            if it.command != MavCmd::MAV_CMD_NAV_RALLY_POINT {
                return refuse(
                    MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    format!("rally item {seq}: {:?}", it.command),
                );
            }
            check_frame(it, seq, true)?;
            check_position(it, seq)
        }
        _ => mission_item(it, seq, count),
    }
}

fn mission_item(it: &StoredItem, seq: usize, count: usize) -> Result<(), Refusal> {
    let Ok(kind) = mission_kind(it.command) else {
        return refuse(
            MavMissionResult::MAV_MISSION_UNSUPPORTED,
            format!("item {seq}: {:?} not supported", it.command),
        );
    };
    let [p1, p2, ..] = it.params;
    let set_home_at_point = it.command == MavCmd::MAV_CMD_DO_SET_HOME && p1 != 1.0;
    let positional = kind == Kind::Positional || set_home_at_point;
    if kind != Kind::Skipped {
        check_frame(it, seq, positional)?;
    }
    if positional {
        check_position(it, seq)?;
    }
    let bad = |r, what: &str| refuse(r, format!("item {seq}: {what}"));
    match it.command {
        MavCmd::MAV_CMD_NAV_LOITER_TIME | MavCmd::MAV_CMD_NAV_DELAY if !(p1.is_finite() && p1 >= 0.0) => {
            bad(MavMissionResult::MAV_MISSION_INVALID_PARAM1, "time must be a non-negative number")
        }
        MavCmd::MAV_CMD_DO_JUMP => {
            let target_ok = p1.is_finite() && p1 >= 0.0 && (p1 as usize) < count && p1 as usize != seq;
            if !target_ok {
                return bad(MavMissionResult::MAV_MISSION_INVALID_PARAM1, &format!("DO_JUMP target {p1} invalid"));
            }
            if !p2.is_finite() {
                return bad(MavMissionResult::MAV_MISSION_INVALID_PARAM2, "DO_JUMP repeat count invalid");
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

fn fence_item(it: &StoredItem, seq: usize) -> Result<(), Refusal> {
    use MavCmd as C;
    let p1 = it.params[0];
    match it.command {
        C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION | C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
            if !(p1.is_finite() && p1 >= 3.0) =>
        {
            refuse(
                MavMissionResult::MAV_MISSION_INVALID_PARAM1,
                format!("fence item {seq}: a polygon needs 3+ vertices"),
            )
        }
        C::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION | C::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
            if !(p1.is_finite() && p1 > 0.0) =>
        {
            refuse(MavMissionResult::MAV_MISSION_INVALID_PARAM1, format!("fence item {seq}: radius {p1} invalid"))
        }
        C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
        | C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        | C::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
        | C::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
        | C::MAV_CMD_NAV_FENCE_RETURN_POINT => {
            check_frame(it, seq, true)?;
            check_position(it, seq)
        }
        other => {
            refuse(MavMissionResult::MAV_MISSION_UNSUPPORTED, format!("fence item {seq}: {other:?} not supported"))
        }
    }
}

/// Checks a complete plan: a fence's polygons must have as many vertices as they say.
pub fn plan(kind: MavMissionType, items: &[StoredItem]) -> Result<(), Refusal> {
    if kind != MavMissionType::MAV_MISSION_TYPE_FENCE {
        return Ok(());
    }
    let mut i = 0;
    while i < items.len() {
        let it = &items[i];
        let polygon = matches!(
            it.command,
            MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION | MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        );
        if !polygon {
            i += 1;
            continue;
        }
        let n = it.params[0] as usize;
        let same = items[i..].iter().take(n).filter(|v| v.command == it.command && v.params[0] == it.params[0]).count();
        if same != n {
            return refuse(
                MavMissionResult::MAV_MISSION_INVALID,
                format!("fence item {i}: polygon of {n} vertices has {same}"),
            );
        }
        i += n;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item_of(command: MavCmd, frame: MavFrame, p1: f32, lat_e7: i32, z: f32) -> StoredItem {
        StoredItem { frame, command, autocontinue: 1, params: [p1, 0.0, 0.0, 0.0], x: lat_e7, y: 85_000_000, z }
    }

    const REL: MavFrame = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
    const MIS: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

    #[test]
    fn every_refusal_kind_has_its_own_result() {
        use MavMissionResult as R;
        let code = |it: StoredItem| item(MIS, &it, 1, 5).err().map(|e| e.0);
        let wp = |frame, lat, z| item_of(MavCmd::MAV_CMD_NAV_WAYPOINT, frame, 0.0, lat, z);
        assert_eq!(code(wp(REL, 473_000_000, 10.0)), None);
        assert_eq!(code(wp(MavFrame::MAV_FRAME_LOCAL_NED, 0, 10.0)), Some(R::MAV_MISSION_UNSUPPORTED_FRAME));
        assert_eq!(code(wp(MavFrame::MAV_FRAME_MISSION, 0, 10.0)), Some(R::MAV_MISSION_UNSUPPORTED_FRAME));
        assert_eq!(code(wp(REL, 910_000_000, 10.0)), Some(R::MAV_MISSION_INVALID_PARAM5_X));
        assert_eq!(code(StoredItem { y: 1_810_000_000, ..wp(REL, 0, 10.0) }), Some(R::MAV_MISSION_INVALID_PARAM6_Y));
        assert_eq!(code(wp(REL, 0, f32::NAN)), Some(R::MAV_MISSION_INVALID_PARAM7));
        assert_eq!(code(item_of(MavCmd::MAV_CMD_NAV_LOITER_TURNS, REL, 0.0, 0, 5.0)), Some(R::MAV_MISSION_UNSUPPORTED));
        assert_eq!(
            code(item_of(MavCmd::MAV_CMD_NAV_SPLINE_WAYPOINT, REL, 0.0, 0, 5.0)),
            Some(R::MAV_MISSION_UNSUPPORTED)
        );
        let jump = |to: f32| item_of(MavCmd::MAV_CMD_DO_JUMP, MavFrame::MAV_FRAME_MISSION, to, 0, 0.0);
        assert_eq!(code(jump(0.0)), None);
        assert_eq!(code(jump(1.0)), Some(R::MAV_MISSION_INVALID_PARAM1), "a jump to itself");
        assert_eq!(code(jump(5.0)), Some(R::MAV_MISSION_INVALID_PARAM1), "past the end");
        assert_eq!(
            code(item_of(MavCmd::MAV_CMD_NAV_LOITER_TIME, REL, f32::NAN, 0, 5.0)),
            Some(R::MAV_MISSION_INVALID_PARAM1)
        );
        // A camera item in any frame is kept (and skipped in flight).
        assert_eq!(
            code(item_of(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, MavFrame::MAV_FRAME_LOCAL_NED, 0.0, 0, 0.0)),
            None
        );
    }

    #[test]
    fn fences_need_consistent_polygons_and_rally_only_rally_points() {
        let v = |n: f32| item_of(MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, REL, n, 470_000_000, 0.0);
        let fence = MavMissionType::MAV_MISSION_TYPE_FENCE;
        assert!(item(fence, &v(3.0), 0, 3).is_ok());
        assert_eq!(item(fence, &v(2.0), 0, 3).unwrap_err().0, MavMissionResult::MAV_MISSION_INVALID_PARAM1);
        assert!(plan(fence, &[v(3.0), v(3.0), v(3.0)]).is_ok());
        assert_eq!(plan(fence, &[v(4.0), v(4.0), v(4.0)]).unwrap_err().0, MavMissionResult::MAV_MISSION_INVALID);
        let wp = item_of(MavCmd::MAV_CMD_NAV_WAYPOINT, REL, 0.0, 0, 0.0);
        assert_eq!(item(fence, &wp, 0, 1).unwrap_err().0, MavMissionResult::MAV_MISSION_UNSUPPORTED);
        let rally = MavMissionType::MAV_MISSION_TYPE_RALLY;
        assert_eq!(item(rally, &wp, 0, 1).unwrap_err().0, MavMissionResult::MAV_MISSION_UNSUPPORTED);
        assert!(item(rally, &item_of(MavCmd::MAV_CMD_NAV_RALLY_POINT, REL, 0.0, 0, 10.0), 0, 1).is_ok());
        assert_eq!(capacity(MIS), 2000);
    }
}
