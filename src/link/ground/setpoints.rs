//! Offboard / guided set points from their MAVLink messages to the flight layer's [`Setpoint`]
//! in the paper's frame (North-West-Up), or the reason they are refused.
//!
//! * SET_POSITION_TARGET_LOCAL_NED in LOCAL_NED, BODY_NED, BODY_FRD (rotated by the heading,
//!   relative to the vehicle) or LOCAL_OFFSET_NED (relative to the vehicle, not rotated);
//! * SET_POSITION_TARGET_GLOBAL_INT in GLOBAL(_INT) (AMSL) or the relative / terrain frames
//!   (altitude above home);
//! * SET_ATTITUDE_TARGET with an attitude quaternion and a normalized thrust in [0, 1].
//!
//! The type mask says which fields to use: position and velocity may each be absent, not both.
//!
//! Numbers are checked here, before they reach the flight layer: non-finite values, latitudes
//! and longitudes off the Earth and positions beyond [`bounds::MAX_TARGET_DISTANCE`] of home
//! are refused (a STATUSTEXT: set points have no ack); the flight layer clamps velocities to
//! MPC_XY_VEL_MAX / MPC_Z_VEL_MAX_UP / _DN and rate set points are clamped by the rate loop.

// Clients still send superseded messages, commands and frames (SET_MODE, PING, the *_INT
// frames, REQUEST_AUTOPILOT_CAPABILITIES): they must be understood.
#![allow(deprecated)]

use crate::control::V3;
use crate::flight::{bounds, Setpoint};
use crate::params::Param;
use crate::pilot::Pilot;
use hil::frames::{flip_yz, paper_attitude};
use hil::geo::{Geodetic, Home, LocalTangentPlane};
use mavlink::dialects::common::{
    AttitudeTargetTypemask, MavFrame, PositionTargetTypemask, SET_ATTITUDE_TARGET_DATA,
    SET_POSITION_TARGET_GLOBAL_INT_DATA, SET_POSITION_TARGET_LOCAL_NED_DATA,
};

/// The position, velocity and yaw parts of a position target (NED, as the message has them).
fn position_setpoint(
    mask: PositionTargetTypemask,
    pos_ned: V3,
    vel_ned: V3,
    yaw: f32,
    yaw_rate: f32,
    home: &V3,
) -> Result<Setpoint, String> {
    use PositionTargetTypemask as M;
    let ignores = |bits: M| mask.contains(bits);
    let position = (!ignores(
        M::POSITION_TARGET_TYPEMASK_X_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Z_IGNORE,
    ))
    .then(|| flip_yz(&pos_ned));
    let velocity = (!ignores(
        M::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE,
    ))
    .then(|| flip_yz(&vel_ned));
    if position.is_none() && velocity.is_none() {
        return Err("set point has neither position nor velocity".into());
    }
    let finite = |v: &Option<V3>| v.is_none_or(|v| v.iter().all(|x| x.is_finite()));
    if !finite(&position) || !finite(&velocity) {
        return Err("set point is not finite".into());
    }
    if let Some(p) = &position {
        bounds::check_target(p, home).map_err(|why| format!("Set point: {why}"))?;
    }
    // NED yaw is the paper's −ψ.
    let yaw = (!ignores(M::POSITION_TARGET_TYPEMASK_YAW_IGNORE) && yaw.is_finite()).then(|| -f64::from(yaw));
    let yaw_rate =
        (!ignores(M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE) && yaw_rate.is_finite()).then(|| -f64::from(yaw_rate));
    Ok(Setpoint::Position { position, velocity, yaw, yaw_rate })
}

/// SET_POSITION_TARGET_LOCAL_NED.
pub fn local(s: &SET_POSITION_TARGET_LOCAL_NED_DATA, pilot: &Pilot) -> Result<Setpoint, String> {
    let f = |v: f32| f64::from(v);
    let (mut pos, mut vel) = (V3::new(f(s.x), f(s.y), f(s.z)), V3::new(f(s.vx), f(s.vy), f(s.vz)));
    match s.coordinate_frame {
        MavFrame::MAV_FRAME_LOCAL_NED => {}
        MavFrame::MAV_FRAME_BODY_NED | MavFrame::MAV_FRAME_BODY_FRD | MavFrame::MAV_FRAME_LOCAL_OFFSET_NED => {
            // Body frames: rotate by the heading; offsets are relative to the vehicle.
            let m = pilot.last_measurement.unwrap_or_default();
            let (sy, cy) = (-m.euler.z).sin_cos();
            let rot = |v: V3| V3::new(cy * v.x - sy * v.y, sy * v.x + cy * v.y, v.z);
            if s.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_OFFSET_NED {
                vel = rot(vel);
                pos = rot(pos);
            }
            pos += flip_yz(&m.position);
        }
        _ => return Err("SET_POSITION_TARGET_LOCAL_NED: unsupported frame".into()),
    }
    position_setpoint(s.type_mask, pos, vel, s.yaw, s.yaw_rate, &pilot.home())
}

/// SET_POSITION_TARGET_GLOBAL_INT, relative to `home`.
pub fn global(
    s: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
    home: &Home,
    plane: &LocalTangentPlane,
    home_local: &V3,
) -> Result<Setpoint, String> {
    let relative = match s.coordinate_frame {
        MavFrame::MAV_FRAME_GLOBAL | MavFrame::MAV_FRAME_GLOBAL_INT => false,
        MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT
        | MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT
        | MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT => true,
        _ => return Err("SET_POSITION_TARGET_GLOBAL_INT: unsupported frame".into()),
    };
    let alt = if relative { home.alt + f64::from(s.alt) } else { f64::from(s.alt) };
    let g = Geodetic { lat: f64::from(s.lat_int) * 1e-7, lon: f64::from(s.lon_int) * 1e-7, alt };
    let ignores_position = s.type_mask.contains(
        PositionTargetTypemask::POSITION_TARGET_TYPEMASK_X_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_Z_IGNORE,
    );
    if !ignores_position {
        bounds::check_lat_lon(g.lat, g.lon).map_err(|why| format!("Set point: {why}"))?;
    }
    let ned = V3::from(plane.to_ned(&g));
    let vel = V3::new(f64::from(s.vx), f64::from(s.vy), f64::from(s.vz));
    position_setpoint(s.type_mask, ned, vel, s.yaw, s.yaw_rate, home_local)
}

/// SET_ATTITUDE_TARGET: an attitude and a thrust (normalized to the airframe's full thrust).
pub fn attitude(s: &SET_ATTITUDE_TARGET_DATA, pilot: &Pilot) -> Result<Setpoint, String> {
    if s.type_mask.contains(AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE) {
        return Err("SET_ATTITUDE_TARGET without an attitude is not supported".into());
    }
    let q = s.q.map(f64::from);
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(n.is_finite() && n > 0.5 && s.thrust.is_finite() && (0.0..=1.0).contains(&s.thrust)) {
        return Err("SET_ATTITUDE_TARGET: bad quaternion or thrust".into());
    }
    let (euler, _) = paper_attitude(&q);
    let thrust = f64::from(s.thrust) * 4.0 * pilot.params().get(Param::MIX_THR_MAX);
    Ok(Setpoint::Attitude { euler, thrust })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Measurement;
    use crate::flight::plan::Plan;
    use crate::params::ParamStore;

    fn pilot_at(position: V3, yaw: f64) -> Pilot {
        let mut p = Pilot::new(ParamStore::default(), Plan::default());
        p.step(0, &Measurement { position, euler: V3::new(0.0, 0.0, yaw), ..Default::default() });
        p
    }

    fn local_msg(frame: MavFrame, mask: u16, pos: [f32; 3], vel: [f32; 3]) -> SET_POSITION_TARGET_LOCAL_NED_DATA {
        SET_POSITION_TARGET_LOCAL_NED_DATA {
            x: pos[0],
            y: pos[1],
            z: pos[2],
            vx: vel[0],
            vy: vel[1],
            vz: vel[2],
            coordinate_frame: frame,
            type_mask: PositionTargetTypemask::from_bits_retain(mask),
            ..Default::default()
        }
    }

    /// MAVSDK's position + yaw mask (0x9F8 = 2552: velocities, accelerations, yaw rate ignored).
    const POSITION_YAW: u16 = 2552;
    /// Velocity + yaw (0x9C7 = 2503).
    const VELOCITY_YAW: u16 = 2503;

    #[test]
    fn a_local_ned_position_becomes_north_west_up() {
        let p = pilot_at(V3::zeros(), 0.0);
        let s = local(&local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [1.0, 2.0, -3.0], [0.0; 3]), &p).unwrap();
        assert_eq!(
            s,
            Setpoint::Position {
                position: Some(V3::new(1.0, -2.0, 3.0)),
                velocity: None,
                yaw: Some(-0.0),
                yaw_rate: None
            }
        );
    }

    #[test]
    fn body_velocities_rotate_with_the_heading_and_offsets_add_the_position() {
        // Facing east in NED (paper ψ = −π/2): body forward is east, i.e. paper −y.
        let p = pilot_at(V3::new(5.0, 0.0, 2.0), -std::f64::consts::FRAC_PI_2);
        let Setpoint::Position { velocity: Some(v), .. } =
            local(&local_msg(MavFrame::MAV_FRAME_BODY_NED, VELOCITY_YAW, [0.0; 3], [2.0, 0.0, 0.0]), &p).unwrap()
        else {
            panic!()
        };
        assert!((v - V3::new(0.0, -2.0, 0.0)).norm() < 1e-12, "{v}");
        let Setpoint::Position { position: Some(x), .. } =
            local(&local_msg(MavFrame::MAV_FRAME_LOCAL_OFFSET_NED, POSITION_YAW, [1.0, 0.0, 0.0], [0.0; 3]), &p)
                .unwrap()
        else {
            panic!()
        };
        assert!((x - V3::new(6.0, 0.0, 2.0)).norm() < 1e-12, "{x}");
    }

    #[test]
    fn empty_non_finite_and_unknown_frame_set_points_are_refused() {
        let p = pilot_at(V3::zeros(), 0.0);
        assert!(local(&local_msg(MavFrame::MAV_FRAME_LOCAL_NED, 0x0FFF, [0.0; 3], [0.0; 3]), &p).is_err());
        assert!(
            local(&local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [f32::NAN, 0.0, 0.0], [0.0; 3]), &p).is_err()
        );
        assert!(local(&local_msg(MavFrame::MAV_FRAME_GLOBAL, POSITION_YAW, [0.0; 3], [0.0; 3]), &p).is_err());
    }

    #[test]
    fn a_relative_global_target_is_above_home() {
        let home = Home::default();
        let plane = home.plane();
        let g = plane.to_geodetic(10.0, -5.0, 0.0);
        let s = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: g.lat_e7(),
            lon_int: g.lon_e7(),
            alt: 7.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::from_bits_retain(POSITION_YAW),
            ..Default::default()
        };
        let Setpoint::Position { position: Some(x), .. } = global(&s, &home, &plane, &V3::zeros()).unwrap() else {
            panic!()
        };
        assert!((x - V3::new(10.0, 5.0, 7.0)).norm() < 0.02, "{x}");
    }

    #[test]
    fn latitudes_off_the_earth_and_targets_far_from_home_are_refused() {
        let home = Home::default();
        let plane = home.plane();
        let mut s = SET_POSITION_TARGET_GLOBAL_INT_DATA {
            lat_int: 2_147_000_000, // 214.7°
            lon_int: (home.lon * 1e7) as i32,
            alt: 7.0,
            coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            type_mask: PositionTargetTypemask::from_bits_retain(POSITION_YAW),
            ..Default::default()
        };
        let why = global(&s, &home, &plane, &V3::zeros()).unwrap_err();
        assert!(why.contains("lat 214.7"), "{why}");
        // 0.5° north is 55 km: on the Earth, too far from home.
        s.lat_int = (home.lat * 1e7) as i32 + 5_000_000;
        assert!(global(&s, &home, &plane, &V3::zeros()).unwrap_err().contains("from home"));
        let p = pilot_at(V3::zeros(), 0.0);
        let far = local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [1e38, 0.0, -5.0], [0.0; 3]);
        assert!(local(&far, &p).unwrap_err().contains("from home"));
        let deep = local_msg(MavFrame::MAV_FRAME_LOCAL_NED, POSITION_YAW, [0.0, 0.0, -1e38], [0.0; 3]);
        assert!(local(&deep, &p).unwrap_err().contains("height"));
    }

    #[test]
    fn an_attitude_target_needs_an_attitude_and_a_thrust_in_range() {
        let p = pilot_at(V3::zeros(), 0.0);
        let mut s = SET_ATTITUDE_TARGET_DATA { q: [1.0, 0.0, 0.0, 0.0], thrust: 0.5, ..Default::default() };
        let Setpoint::Attitude { euler, thrust } = attitude(&s, &p).unwrap() else { panic!() };
        assert_eq!(euler, V3::zeros());
        assert!((thrust - 0.5 * 4.0 * 11.76f32 as f64).abs() < 1e-9);
        s.thrust = 1.5;
        assert!(attitude(&s, &p).is_err());
        s.thrust = 0.5;
        s.type_mask = AttitudeTargetTypemask::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE;
        assert!(attitude(&s, &p).is_err());
    }
}
