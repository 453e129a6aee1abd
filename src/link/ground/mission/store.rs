//! The stored plans: mission, geofence and rally items kept verbatim as the ground station
//! sent them (frame, command, parameters, position), each plan with its opaque id, and their
//! file format.
//!
//! Files are QGroundControl's "QGC WPL 110" text, one item a line, tab-separated:
//! `seq current frame command p1 p2 p3 p4 x y z autocontinue`, where x and y are degrees for
//! the global frames (printed with the seven decimals of the wire's degE7, so they read back
//! exactly) and the raw value otherwise. MAVProxy and QGroundControl read and write the same
//! format, so a stored mission can be opened with them.

#![allow(deprecated)]

use mavlink::dialects::common::{MavCmd, MavFrame, MavMissionType, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA};
use num_traits::{FromPrimitive, ToPrimitive};

/// The first line of a plan file.
pub const WPL_HEADER: &str = "QGC WPL 110";

/// One item, as the ground station sent it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StoredItem {
    pub frame: MavFrame,
    pub command: MavCmd,
    pub autocontinue: u8,
    pub params: [f32; 4],
    /// Latitude / longitude in degE7 for the global frames, the raw value otherwise.
    pub x: i32,
    pub y: i32,
    pub z: f32,
}

/// True for the frames whose x / y are latitude / longitude.
pub fn is_global(frame: MavFrame) -> bool {
    use MavFrame as F;
    matches!(
        frame,
        F::MAV_FRAME_GLOBAL
            | F::MAV_FRAME_GLOBAL_INT
            | F::MAV_FRAME_GLOBAL_RELATIVE_ALT
            | F::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            | F::MAV_FRAME_GLOBAL_TERRAIN_ALT
            | F::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT
    )
}

impl StoredItem {
    pub fn from_int(m: &MISSION_ITEM_INT_DATA) -> Self {
        Self {
            frame: m.frame,
            command: m.command,
            autocontinue: m.autocontinue,
            params: [m.param1, m.param2, m.param3, m.param4],
            x: m.x,
            y: m.y,
            z: m.z,
        }
    }

    /// A legacy MISSION_ITEM (float degrees). `None` in the result when x or y is not a
    /// number (the caller refuses it with the parameter's error).
    pub fn from_float(m: &MISSION_ITEM_DATA) -> Result<Self, (bool, f32)> {
        let scale = if is_global(m.frame) { 1e7 } else { 1.0 };
        let int = |v: f32| -> Option<i32> {
            let s = f64::from(v) * scale;
            (s.is_finite() && s.abs() <= f64::from(i32::MAX)).then(|| s.round() as i32)
        };
        let x = int(m.x).ok_or((true, m.x))?;
        let y = int(m.y).ok_or((false, m.y))?;
        Ok(Self {
            frame: m.frame,
            command: m.command,
            autocontinue: m.autocontinue,
            params: [m.param1, m.param2, m.param3, m.param4],
            x,
            y,
            z: m.z,
        })
    }

    /// x and y as the legacy message and the file carry them (degrees for global frames).
    pub fn float_xy(&self) -> (f64, f64) {
        if is_global(self.frame) {
            (f64::from(self.x) * 1e-7, f64::from(self.y) * 1e-7)
        } else {
            (f64::from(self.x), f64::from(self.y))
        }
    }

    pub fn to_int(self, seq: u16, kind: MavMissionType, current: bool, target: (u8, u8)) -> MISSION_ITEM_INT_DATA {
        MISSION_ITEM_INT_DATA {
            param1: self.params[0],
            param2: self.params[1],
            param3: self.params[2],
            param4: self.params[3],
            x: self.x,
            y: self.y,
            z: self.z,
            seq,
            command: self.command,
            target_system: target.0,
            target_component: target.1,
            frame: self.frame,
            current: u8::from(current),
            autocontinue: self.autocontinue,
            mission_type: kind,
        }
    }

    pub fn to_float(self, seq: u16, kind: MavMissionType, current: bool, target: (u8, u8)) -> MISSION_ITEM_DATA {
        let (x, y) = self.float_xy();
        MISSION_ITEM_DATA {
            param1: self.params[0],
            param2: self.params[1],
            param3: self.params[2],
            param4: self.params[3],
            x: x as f32,
            y: y as f32,
            z: self.z,
            seq,
            command: self.command,
            target_system: target.0,
            target_component: target.1,
            frame: self.frame,
            current: u8::from(current),
            autocontinue: self.autocontinue,
            mission_type: kind,
        }
    }
}

/// One plan and its opaque id (a hash of its items: the same plan has the same id, across
/// restarts too, so ground stations can keep their cached copy).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plan {
    pub items: Vec<StoredItem>,
}

impl Plan {
    /// FNV-1a over every field of every item; 0 for an empty plan (MAVLink: "no plan
    /// loaded"), never 0 otherwise.
    pub fn id(&self) -> u32 {
        if self.items.is_empty() {
            return 0;
        }
        let mut h: u32 = 0x811c_9dc5;
        let mut eat = |bytes: &[u8]| {
            for b in bytes {
                h = (h ^ u32::from(*b)).wrapping_mul(0x0100_0193);
            }
        };
        for i in &self.items {
            eat(&i.frame.to_u32().unwrap_or(0).to_le_bytes());
            eat(&i.command.to_u32().unwrap_or(0).to_le_bytes());
            eat(&[i.autocontinue]);
            for p in i.params {
                eat(&p.to_bits().to_le_bytes());
            }
            eat(&i.x.to_le_bytes());
            eat(&i.y.to_le_bytes());
            eat(&i.z.to_bits().to_le_bytes());
        }
        h.max(1)
    }

    /// The plan as a QGC WPL 110 file.
    pub fn to_wpl(&self) -> String {
        let mut s = format!("{WPL_HEADER}\n");
        for (seq, i) in self.items.iter().enumerate() {
            let (x, y) = i.float_xy();
            let [p1, p2, p3, p4] = i.params;
            let decimals = if is_global(i.frame) { 7 } else { 0 };
            s.push_str(&format!(
                "{seq}\t0\t{}\t{}\t{p1:?}\t{p2:?}\t{p3:?}\t{p4:?}\t{x:.decimals$}\t{y:.decimals$}\t{:?}\t{}\n",
                i.frame.to_u32().unwrap_or(0),
                i.command.to_u32().unwrap_or(0),
                i.z,
                i.autocontinue
            ));
        }
        s
    }

    /// Reads a QGC WPL 110 file; errors name the line and the field.
    pub fn from_wpl(text: &str) -> Result<Self, String> {
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
        match lines.next() {
            Some((_, l)) if l.trim() == WPL_HEADER => {}
            _ => return Err(format!("line 1: expected `{WPL_HEADER}`")),
        }
        let mut items = Vec::new();
        for (n, line) in lines {
            let f: Vec<&str> = line.split_whitespace().collect();
            let at = |what: &str| format!("line {}: {what}", n + 1);
            if f.len() != 12 {
                return Err(at(&format!("{} fields, expected 12", f.len())));
            }
            let num = |k: usize, name: &str| f[k].parse::<f64>().map_err(|_| at(&format!("{name} `{}`", f[k])));
            let frame = MavFrame::from_u32(num(2, "frame")? as u32).ok_or_else(|| at("unknown frame"))?;
            let command = MavCmd::from_u32(num(3, "command")? as u32).ok_or_else(|| at("unknown command"))?;
            let scale = if is_global(frame) { 1e7 } else { 1.0 };
            let (x, y) = (num(8, "x")? * scale, num(9, "y")? * scale);
            if !(x.is_finite() && y.is_finite() && x.abs() <= f64::from(i32::MAX) && y.abs() <= f64::from(i32::MAX)) {
                return Err(at("x / y out of range"));
            }
            items.push(StoredItem {
                frame,
                command,
                autocontinue: num(11, "autocontinue")? as u8,
                params: [
                    num(4, "param1")? as f32,
                    num(5, "param2")? as f32,
                    num(6, "param3")? as f32,
                    num(7, "param4")? as f32,
                ],
                x: x.round() as i32,
                y: y.round() as i32,
                z: num(10, "z")? as f32,
            });
        }
        Ok(Self { items })
    }
}

/// The three plans, indexed by MAV_MISSION_TYPE.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Plans {
    pub mission: Plan,
    pub fence: Plan,
    pub rally: Plan,
}

impl Plans {
    pub fn get(&self, kind: MavMissionType) -> Option<&Plan> {
        match kind {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(&self.mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(&self.fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(&self.rally),
            _ => None,
        }
    }

    pub fn get_mut(&mut self, kind: MavMissionType) -> Option<&mut Plan> {
        match kind {
            MavMissionType::MAV_MISSION_TYPE_MISSION => Some(&mut self.mission),
            MavMissionType::MAV_MISSION_TYPE_FENCE => Some(&mut self.fence),
            MavMissionType::MAV_MISSION_TYPE_RALLY => Some(&mut self.rally),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub fn waypoint(lat_e7: i32, lon_e7: i32, z: f32) -> StoredItem {
        StoredItem {
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            autocontinue: 1,
            params: [0.0, 2.0, 0.0, f32::NAN],
            x: lat_e7,
            y: lon_e7,
            z,
        }
    }

    #[test]
    fn a_plan_file_reads_back_exactly_and_bad_lines_are_named() {
        let speed = StoredItem {
            frame: MavFrame::MAV_FRAME_MISSION,
            command: MavCmd::MAV_CMD_DO_CHANGE_SPEED,
            autocontinue: 1,
            params: [1.0, 3.5, -1.0, 0.0],
            x: 0,
            y: 0,
            z: f32::NAN,
        };
        let plan = Plan {
            items: vec![waypoint(473_977_420, 85_455_941, 10.0), speed, waypoint(-899_999_999, -1_799_999_999, 2.25)],
        };
        let back = Plan::from_wpl(&plan.to_wpl()).unwrap();
        // NaN != NaN: compare the files and the ids, which hash the bits.
        assert_eq!(back.to_wpl(), plan.to_wpl());
        assert_eq!(back.id(), plan.id());
        assert_eq!(back.items[2].y, -1_799_999_999);
        let e = Plan::from_wpl("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\tabc\t8.5\t10\t1\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("x `abc`"), "{e}");
        assert!(Plan::from_wpl("hello").unwrap_err().contains("line 1"));
    }

    #[test]
    fn ids_change_with_the_plan_and_are_never_zero() {
        let a = Plan { items: vec![waypoint(1, 2, 3.0)] };
        let b = Plan { items: vec![waypoint(1, 2, 3.5)] };
        assert_ne!(a.id(), b.id());
        assert_eq!(Plan::default().id(), 0, "no plan");
        assert_ne!(Plan { items: vec![waypoint(0, 0, 0.0)] }.id(), 0);
    }

    #[test]
    fn legacy_items_convert_degrees_and_refuse_nan() {
        let int =
            waypoint(473_977_420, 85_455_940, 10.0).to_int(3, MavMissionType::MAV_MISSION_TYPE_MISSION, false, (1, 1));
        let float = StoredItem::from_int(&int).to_float(3, MavMissionType::MAV_MISSION_TYPE_MISSION, false, (1, 1));
        assert!((float.x - 47.397742).abs() < 1e-5);
        let back = StoredItem::from_float(&float).unwrap();
        // f32 degrees resolve 2^-24 of 64°: about 4e-6°, 38 in degE7.
        assert!((back.x - 473_977_420).abs() <= 40, "{}", back.x);
        let nan = MISSION_ITEM_DATA { x: f32::NAN, ..float };
        assert!(StoredItem::from_float(&nan).unwrap_err().0, "x is the culprit");
    }
}
