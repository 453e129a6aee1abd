//! Home and the local tangent plane around it, shared by the plant (GPS, barometer) and the
//! autopilot (global set points, telemetry).
//!
//! A SITL flight stays within a few kilometres of home, so an equirectangular projection on a
//! sphere of the WGS84 equatorial radius is enough (PX4's SIH and jMAVSim use the same
//! approximation): north = R·Δlat, east = R·cos(lat0)·Δlon, down = alt0 − alt. Within 5 km the
//! error against WGS84 is below a metre, and the two ends agree exactly because they run this
//! same code.

use serde::{Deserialize, Serialize};

/// WGS84 equatorial radius, m.
pub const EARTH_RADIUS: f64 = 6_378_137.0;

/// The home position: geodetic origin of the local frame (scenario section `[home]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Home {
    /// Latitude, degrees north.
    pub lat: f64,
    /// Longitude, degrees east.
    pub lon: f64,
    /// Altitude above mean sea level, m.
    pub alt: f64,
}

impl Default for Home {
    /// PX4's default SITL home (Zurich, `PX4_HOME_LAT/LON/ALT`).
    fn default() -> Self {
        Self { lat: 47.397742, lon: 8.545594, alt: 488.0 }
    }
}

impl Home {
    /// The local tangent plane around this home.
    pub fn plane(&self) -> LocalTangentPlane {
        LocalTangentPlane::new(*self)
    }
}

/// A geodetic position: degrees and metres AMSL.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geodetic {
    pub lat: f64,
    pub lon: f64,
    pub alt: f64,
}

impl Geodetic {
    /// Latitude in degE7, as MAVLink carries it.
    pub fn lat_e7(&self) -> i32 {
        (self.lat * 1e7).round() as i32
    }

    /// Longitude in degE7.
    pub fn lon_e7(&self) -> i32 {
        (self.lon * 1e7).round() as i32
    }

    /// Altitude in millimetres AMSL.
    pub fn alt_mm(&self) -> i32 {
        (self.alt * 1e3).round() as i32
    }
}

/// The equirectangular local tangent plane around `home` (north, east, down in metres).
#[derive(Clone, Copy, Debug)]
pub struct LocalTangentPlane {
    home: Home,
    /// Metres per radian of longitude at home: R·cos(lat0).
    east_radius: f64,
}

impl LocalTangentPlane {
    pub fn new(home: Home) -> Self {
        Self { home, east_radius: EARTH_RADIUS * home.lat.to_radians().cos() }
    }

    pub fn home(&self) -> &Home {
        &self.home
    }

    /// The geodetic position of a local NED point (m).
    pub fn to_geodetic(&self, north: f64, east: f64, down: f64) -> Geodetic {
        Geodetic {
            lat: self.home.lat + (north / EARTH_RADIUS).to_degrees(),
            lon: self.home.lon + (east / self.east_radius).to_degrees(),
            alt: self.home.alt - down,
        }
    }

    /// The local NED point (m) of a geodetic position; inverse of [`Self::to_geodetic`].
    pub fn to_ned(&self, g: &Geodetic) -> [f64; 3] {
        [
            (g.lat - self.home.lat).to_radians() * EARTH_RADIUS,
            (g.lon - self.home.lon).to_radians() * self.east_radius,
            self.home.alt - g.alt,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn home_maps_to_the_origin_and_back() {
        let ltp = LocalTangentPlane::new(Home::default());
        let g = ltp.to_geodetic(0.0, 0.0, 0.0);
        assert_eq!((g.lat, g.lon, g.alt), (47.397742, 8.545594, 488.0));
        assert_eq!(g.lat_e7(), 473_977_420);
        assert_eq!(g.lon_e7(), 85_455_940);
        assert_eq!(g.alt_mm(), 488_000);
    }

    #[test]
    fn round_trip_is_exact_to_a_micrometre() {
        for home in [
            Home::default(),
            Home { lat: -35.363261, lon: 149.165230, alt: 584.0 },
            Home { lat: 0.0, lon: -179.9, alt: 0.0 },
        ] {
            let ltp = LocalTangentPlane::new(home);
            for p in [[0.0, 0.0, 0.0], [1234.5, -987.6, -120.0], [-3000.0, 4000.0, 15.0]] {
                let back = ltp.to_ned(&ltp.to_geodetic(p[0], p[1], p[2]));
                for i in 0..3 {
                    assert_relative_eq!(back[i], p[i], epsilon = 1e-6);
                }
            }
        }
    }

    #[test]
    fn one_degree_of_latitude_is_about_111_km_and_longitude_shrinks_with_cos_lat() {
        let ltp = LocalTangentPlane::new(Home { lat: 60.0, lon: 0.0, alt: 0.0 });
        let n = ltp.to_ned(&Geodetic { lat: 61.0, lon: 0.0, alt: 0.0 });
        assert_relative_eq!(n[0], 111_319.49, epsilon = 0.01);
        let e = ltp.to_ned(&Geodetic { lat: 60.0, lon: 1.0, alt: 0.0 });
        assert_relative_eq!(e[1], 111_319.49 * 0.5, epsilon = 0.01);
        // Up is minus down: 10 m up is 10 m more altitude.
        assert_relative_eq!(ltp.to_geodetic(0.0, 0.0, -10.0).alt, 10.0);
    }
}
