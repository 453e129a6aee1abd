//! Home position and geodesy: a local tangent plane (equirectangular) around home, WGS84
//! equatorial radius. Accurate to centimetres within a few kilometres of home, which is the
//! scale of a SITL flight. The plant uses the same projection (sitl/src/geo.rs).

/// WGS84 equatorial radius, m.
pub const EARTH_RADIUS: f64 = 6_378_137.0;

/// The origin of the local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Home {
    /// Degrees.
    pub lat: f64,
    /// Degrees.
    pub lon: f64,
    /// Metres above mean sea level.
    pub alt: f64,
}

impl Default for Home {
    /// PX4's default SITL home (Zurich).
    fn default() -> Self {
        Self { lat: 47.397742, lon: 8.545594, alt: 488.0 }
    }
}

impl Home {
    /// (north, east, down) in metres of a global position.
    pub fn to_ned(&self, lat: f64, lon: f64, alt: f64) -> [f64; 3] {
        let n = (lat - self.lat).to_radians() * EARTH_RADIUS;
        let e = (lon - self.lon).to_radians() * EARTH_RADIUS * self.lat.to_radians().cos();
        [n, e, self.alt - alt]
    }

    /// (lat, lon, alt) of a local NED position.
    pub fn to_global(&self, ned: [f64; 3]) -> (f64, f64, f64) {
        let lat = self.lat + (ned[0] / EARTH_RADIUS).to_degrees();
        let lon = self.lon + (ned[1] / (EARTH_RADIUS * self.lat.to_radians().cos())).to_degrees();
        (lat, lon, self.alt - ned[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_and_global_round_trip() {
        let h = Home::default();
        for ned in [[0.0, 0.0, 0.0], [20.0, -35.5, -5.0], [-1234.5, 987.0, 12.0]] {
            let (lat, lon, alt) = h.to_global(ned);
            let back = h.to_ned(lat, lon, alt);
            for i in 0..3 {
                assert!((back[i] - ned[i]).abs() < 1e-6, "{back:?} vs {ned:?}");
            }
        }
    }

    #[test]
    fn one_degree_of_latitude_is_about_111_km() {
        let h = Home::default();
        let n = h.to_ned(h.lat + 1.0, h.lon, h.alt)[0];
        assert!((n - 111_319.5).abs() < 1.0, "{n}");
    }
}
