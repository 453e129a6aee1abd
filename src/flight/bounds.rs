//! Sanity bounds on targets that come from outside (ground stations, scripts): a finite but
//! absurd number (1e38 m, a latitude of 214°) is refused before it becomes a reference.
//!
//! The bounds are generous against any real flight of this airframe and tight against a
//! unit slip or a garbage field: 10 km from home horizontally, 1 km below home to 10 km above.
//! Speeds from outside are clamped, not refused ([`clamp_velocity`]): PX4 clamps offboard
//! velocity to MPC_XY_VEL_MAX / MPC_Z_VEL_MAX_UP / MPC_Z_VEL_MAX_DN the same way.

use crate::control::V3;

/// The farthest a target may be from home horizontally, m.
pub const MAX_TARGET_DISTANCE: f64 = 10_000.0;
/// The highest a target may be above home, m.
pub const MAX_TARGET_HEIGHT: f64 = 10_000.0;
/// The lowest a target may be below home, m (a negative height: home on a hill).
pub const MAX_TARGET_DEPTH: f64 = 1_000.0;

/// The largest speed a ground station may ask for (m/s): DO_CHANGE_SPEED and the speed of
/// DO_REPOSITION are refused above it (MPC_XY_CRUISE's own maximum).
pub const MAX_CRUISE_SPEED: f64 = 20.0;

/// Largest latitude, degrees.
pub const MAX_LATITUDE: f64 = 90.0;
/// Largest longitude, degrees.
pub const MAX_LONGITUDE: f64 = 180.0;

/// `x` for a STATUSTEXT (50 bytes): plain up to a million, in exponent notation beyond.
fn short(x: f64) -> String {
    if x.abs() < 1e6 {
        format!("{}", (x * 10.0).round() / 10.0)
    } else {
        format!("{x:.1e}")
    }
}

/// Ok when `target` (paper frame, m) is within the bounds around `home`; the reason otherwise.
pub fn check_target(target: &V3, home: &V3) -> Result<(), String> {
    if !target.iter().all(|x| x.is_finite()) {
        return Err("target is not finite".into());
    }
    let offset = target - home;
    let distance = offset.xy().norm();
    if distance > MAX_TARGET_DISTANCE {
        return Err(format!("target {} m from home (limit {MAX_TARGET_DISTANCE:.0} m)", short(distance)));
    }
    if offset.z > MAX_TARGET_HEIGHT || offset.z < -MAX_TARGET_DEPTH {
        return Err(format!("target height {} m out of range", short(offset.z)));
    }
    Ok(())
}

/// Ok when (`lat`, `lon`) in degrees are a place on Earth.
pub fn check_lat_lon(lat: f64, lon: f64) -> Result<(), String> {
    if lat.is_finite() && lon.is_finite() && lat.abs() <= MAX_LATITUDE && lon.abs() <= MAX_LONGITUDE {
        Ok(())
    } else {
        Err(format!("lat {} / lon {} out of range", short(lat), short(lon)))
    }
}

/// Ok when `speed` (m/s) is a speed a ground station may set.
pub fn check_speed(speed: f64) -> Result<(), String> {
    if speed.is_finite() && speed > 0.0 && speed <= MAX_CRUISE_SPEED {
        Ok(())
    } else {
        Err(format!("speed {} m/s out of range (0, {MAX_CRUISE_SPEED}]", short(speed)))
    }
}

/// Velocity limits of external set points (paper frame: z up), m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VelocityLimits {
    /// MPC_XY_VEL_MAX: the horizontal speed.
    pub horizontal: f64,
    /// MPC_Z_VEL_MAX_UP.
    pub up: f64,
    /// MPC_Z_VEL_MAX_DN.
    pub down: f64,
}

impl Default for VelocityLimits {
    /// PX4's defaults.
    fn default() -> Self {
        Self { horizontal: 12.0, up: 3.0, down: 1.5 }
    }
}

/// `v` with its horizontal speed and its climb / descent rate clamped to `limits` (the
/// horizontal direction is kept).
pub fn clamp_velocity(v: &V3, limits: &VelocityLimits) -> V3 {
    let horizontal = v.xy().norm();
    let scale = if horizontal > limits.horizontal { limits.horizontal / horizontal } else { 1.0 };
    V3::new(v.x * scale, v.y * scale, v.z.clamp(-limits.down, limits.up))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_far_away_or_out_of_height_are_refused_and_nearby_ones_pass() {
        let home = V3::new(100.0, -50.0, 0.0);
        assert!(check_target(&V3::new(150.0, 20.0, 30.0), &home).is_ok());
        assert!(check_target(&V3::new(1e38, 0.0, 5.0), &home).is_err());
        assert!(check_target(&V3::new(100.0 + 9_999.0, -50.0, 5.0), &home).is_ok());
        assert!(check_target(&V3::new(100.0 + 7_100.0, -50.0 + 7_100.0, 5.0), &home).is_err());
        assert!(check_target(&V3::new(0.0, 0.0, 10_001.0), &home).is_err());
        assert!(check_target(&V3::new(0.0, 0.0, -1_001.0), &home).is_err());
        assert!(check_target(&V3::new(f64::NAN, 0.0, 0.0), &home).is_err());
    }

    #[test]
    fn latitudes_longitudes_and_speeds_are_range_checked() {
        assert!(check_lat_lon(47.4, 8.5).is_ok());
        assert!(check_lat_lon(-90.0, 180.0).is_ok());
        assert!(check_lat_lon(214.7, 8.5).is_err());
        assert!(check_lat_lon(47.4, -180.5).is_err());
        assert!(check_lat_lon(1e38, 1e38).is_err());
        assert!(check_speed(20.0).is_ok());
        assert!(check_speed(1e38).is_err());
        assert!(check_speed(0.0).is_err());
        assert!(check_speed(f64::INFINITY).is_err());
    }

    #[test]
    fn velocities_keep_their_direction_and_respect_each_limit() {
        let l = VelocityLimits::default();
        let v = clamp_velocity(&V3::new(30.0, 40.0, 10.0), &l);
        assert!((v.xy().norm() - 12.0).abs() < 1e-12);
        assert!((v.x / v.y - 0.75).abs() < 1e-12);
        assert_eq!(v.z, 3.0);
        assert_eq!(clamp_velocity(&V3::new(1.0, -2.0, -9.0), &l), V3::new(1.0, -2.0, -1.5));
        assert_eq!(clamp_velocity(&V3::new(1.0, 2.0, 0.5), &l), V3::new(1.0, 2.0, 0.5));
        let huge = clamp_velocity(&V3::new(1e38, 1e38, -1e38), &l);
        assert!(huge.iter().all(|x| x.is_finite()) && (huge.xy().norm() - 12.0).abs() < 1e-9);
    }
}
