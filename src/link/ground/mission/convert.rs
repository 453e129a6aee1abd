//! From the stored (checked) items to what the flight layer flies: positions from
//! latitude / longitude / altitude to the paper frame (North-West-Up around home), headings
//! from degrees clockwise from north to the paper's ψ (counter-clockwise, rad), and every
//! number clamped to what the vehicle can do.
//!
//! Altitudes: GLOBAL / GLOBAL_INT are above mean sea level, the RELATIVE_ALT frames above
//! home. Latitude and longitude both 0 mean "where the vehicle is", as ArduPilot reads them.

#![allow(deprecated)]

use super::store::StoredItem;
use crate::control::V3;
use crate::flight::geofence::Zone;
use crate::flight::mission::{Item, Mission, Target};
use hil::frames::flip_yz;
use hil::geo::{Geodetic, Home, LocalTangentPlane};
use mavlink::dialects::common::{MavCmd, MavFrame};
use num_traits::ToPrimitive;

/// DO_CHANGE_SPEED is clamped to this (MPC_XY_CRUISE's largest value), m/s.
pub const MAX_SPEED: f64 = 20.0;
/// Hold, loiter and delay times are clamped to a day, s.
pub const MAX_WAIT: f64 = 86_400.0;

/// Converts between the ground station's global positions and the paper frame.
pub struct Geo<'a> {
    pub home: &'a Home,
    pub plane: &'a LocalTangentPlane,
}

impl Geo<'_> {
    /// Height above home's altitude of an item's z.
    fn height(&self, it: &StoredItem) -> f64 {
        let z = f64::from(it.z);
        match it.frame {
            MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => z - self.home.alt,
            _ => z,
        }
    }

    /// The paper-frame point of an item (`None` for lat/lon 0, 0).
    fn horizontal(&self, it: &StoredItem) -> Option<[f64; 2]> {
        if it.x == 0 && it.y == 0 {
            return None;
        }
        let (lat, lon) = it.float_xy();
        let ned = self.plane.to_ned(&Geodetic { lat, lon, alt: self.home.alt });
        let p = flip_yz(&V3::from(ned));
        Some([p.x, p.y])
    }

    fn target(&self, it: &StoredItem) -> Target {
        Target { horizontal: self.horizontal(it), height: Some(self.height(it)) }
    }

    /// The point of an item in the paper frame (lat/lon 0, 0: home's).
    pub fn point(&self, it: &StoredItem) -> V3 {
        let [x, y] = self.horizontal(it).unwrap_or([0.0, 0.0]);
        V3::new(x, y, self.height(it))
    }
}

/// A time parameter: NaN or negative is 0, at most [`MAX_WAIT`].
fn seconds(v: f32) -> f64 {
    if v.is_finite() {
        f64::from(v).clamp(0.0, MAX_WAIT)
    } else {
        0.0
    }
}

/// A heading in degrees (clockwise from north), NaN for "not given", as the paper's ψ.
fn heading(v: f32) -> Option<f64> {
    v.is_finite().then(|| -f64::from(v).to_radians())
}

/// One mission item as flown.
fn mission_item(it: &StoredItem, geo: &Geo) -> Item {
    use MavCmd as C;
    let [p1, p2, _, p4] = it.params;
    match it.command {
        C::MAV_CMD_NAV_WAYPOINT => Item::Waypoint {
            at: geo.target(it),
            hold: seconds(p1),
            acceptance: (p2.is_finite() && p2 > 0.0).then(|| f64::from(p2).min(200.0)),
            yaw: heading(p4),
        },
        C::MAV_CMD_NAV_TAKEOFF => Item::Takeoff { at: geo.target(it) },
        C::MAV_CMD_NAV_LAND => Item::Land { at: geo.target(it) },
        C::MAV_CMD_NAV_RETURN_TO_LAUNCH => Item::ReturnToLaunch,
        C::MAV_CMD_NAV_LOITER_TIME => Item::LoiterTime { at: geo.target(it), time: seconds(p1) },
        C::MAV_CMD_NAV_LOITER_UNLIM => Item::LoiterUnlimited { at: geo.target(it) },
        C::MAV_CMD_NAV_DELAY => Item::Delay { time: seconds(p1) },
        C::MAV_CMD_DO_CHANGE_SPEED if p2.is_finite() && p2 > 0.0 => Item::ChangeSpeed(f64::from(p2).min(MAX_SPEED)),
        C::MAV_CMD_DO_CHANGE_SPEED => Item::ChangeSpeed(0.0),
        C::MAV_CMD_DO_JUMP => Item::Jump {
            target: p1.max(0.0) as usize,
            repeat: if p2.is_finite() { p2.clamp(-1.0, 1e6) as i32 } else { 0 },
        },
        C::MAV_CMD_DO_SET_HOME => Item::SetHome((p1 != 1.0).then(|| geo.point(it))),
        other => Item::Skip { command: other.to_u16().unwrap_or(0) },
    }
}

/// A stored mission as flown; `first` is the first item flown (ArduCopter: 1, item 0 is home).
pub fn mission(items: &[StoredItem], geo: &Geo, first: usize) -> Mission {
    Mission { items: items.iter().map(|it| mission_item(it, geo)).collect(), first }
}

/// The zones of a stored fence (checked: polygons are complete).
pub fn fence(items: &[StoredItem], geo: &Geo) -> Vec<Zone> {
    use MavCmd as C;
    let mut zones = Vec::new();
    let mut i = 0;
    while i < items.len() {
        let it = &items[i];
        let xy = |it: &StoredItem| {
            let p = geo.point(it);
            [p.x, p.y]
        };
        match it.command {
            C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION | C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION => {
                let n = (it.params[0] as usize).max(1);
                let vertices = items[i..].iter().take(n).map(xy).collect();
                let inclusion = it.command == C::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION;
                zones.push(Zone::Polygon { vertices, inclusion });
                i += n;
                continue;
            }
            C::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION | C::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION => {
                let inclusion = it.command == C::MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION;
                zones.push(Zone::Circle { center: xy(it), radius: f64::from(it.params[0]), inclusion });
            }
            _ => {}
        }
        i += 1;
    }
    zones
}

/// The rally points of a stored rally plan.
pub fn rally(items: &[StoredItem], geo: &Geo) -> Vec<V3> {
    items.iter().map(|it| geo.point(it)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(command: MavCmd, frame: MavFrame, params: [f32; 4], north: f64, east: f64, z: f32) -> StoredItem {
        let home = Home::default();
        let g = home.plane().to_geodetic(north, east, 0.0);
        let (x, y) = ((g.lat * 1e7).round() as i32, (g.lon * 1e7).round() as i32);
        StoredItem { frame, command, autocontinue: 1, params, x, y, z }
    }

    #[test]
    fn items_become_paper_frame_targets_with_clamped_numbers() {
        let home = Home::default();
        let plane = home.plane();
        let geo = Geo { home: &home, plane: &plane };
        let rel = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        let wp = item(MavCmd::MAV_CMD_NAV_WAYPOINT, rel, [2.0, 1.5, 0.0, 90.0], 20.0, 10.0, 5.0);
        let Item::Waypoint { at, hold, acceptance, yaw } = mission_item(&wp, &geo) else { panic!() };
        let p = at.resolve(V3::zeros());
        // North 20, East 10 is x = 20, y = −10 in North-West-Up.
        assert!((p - V3::new(20.0, -10.0, 5.0)).norm() < 0.02, "{p}");
        assert_eq!((hold, acceptance), (2.0, Some(1.5)));
        assert!((yaw.unwrap() + std::f64::consts::FRAC_PI_2).abs() < 1e-9, "east is ψ = −π/2");
        let amsl = item(MavCmd::MAV_CMD_NAV_WAYPOINT, MavFrame::MAV_FRAME_GLOBAL, [0.0; 4], 0.0, 0.0, 498.0);
        assert_eq!(geo.height(&amsl), 10.0);
        let speed =
            item(MavCmd::MAV_CMD_DO_CHANGE_SPEED, MavFrame::MAV_FRAME_MISSION, [1.0, 1e30, -1.0, 0.0], 0.0, 0.0, 0.0);
        assert_eq!(mission_item(&speed, &geo), Item::ChangeSpeed(MAX_SPEED));
        let here = StoredItem { x: 0, y: 0, ..item(MavCmd::MAV_CMD_NAV_LAND, rel, [0.0; 4], 0.0, 0.0, 0.0) };
        assert!(matches!(mission_item(&here, &geo), Item::Land { at } if at.horizontal.is_none()));
        let cam = item(MavCmd::MAV_CMD_IMAGE_START_CAPTURE, MavFrame::MAV_FRAME_MISSION, [0.0; 4], 0.0, 0.0, 0.0);
        assert_eq!(mission_item(&cam, &geo), Item::Skip { command: 2000 });
    }

    #[test]
    fn fences_group_polygon_vertices_and_rally_points_are_points() {
        let home = Home::default();
        let plane = home.plane();
        let geo = Geo { home: &home, plane: &plane };
        let rel = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
        let v = |n: f64, e: f64| {
            item(MavCmd::MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, rel, [3.0, 0.0, 0.0, 0.0], n, e, 0.0)
        };
        let c = item(MavCmd::MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, rel, [5.0, 0.0, 0.0, 0.0], 1.0, 1.0, 0.0);
        let zones = fence(&[v(0.0, 0.0), v(30.0, 0.0), v(0.0, 30.0), c], &geo);
        assert_eq!(zones.len(), 2);
        assert!(matches!(&zones[0], Zone::Polygon { vertices, inclusion: true } if vertices.len() == 3));
        assert!(zones[0].contains([5.0, -5.0]) && !zones[0].contains([5.0, 5.0]));
        assert!(matches!(zones[1], Zone::Circle { radius, inclusion: false, .. } if radius == 5.0));
        let r = rally(&[item(MavCmd::MAV_CMD_NAV_RALLY_POINT, rel, [0.0; 4], 15.0, 0.0, 10.0)], &geo);
        assert!((r[0] - V3::new(15.0, 0.0, 10.0)).norm() < 0.02);
    }
}
