//! The geofence: inclusion and exclusion zones (polygons and circles, from the ground
//! station's fence items) and PX4's distance limits `GF_MAX_HOR_DIST` / `GF_MAX_VER_DIST`
//! from home. The vehicle is inside when it is inside at least one inclusion zone (if there is
//! any), outside every exclusion zone and within both distances (0 = no limit). A breach
//! triggers `GF_ACTION` once; the fence re-arms when the vehicle is back inside.

use crate::control::V3;

/// One zone, horizontal only (paper frame North-West, m).
#[derive(Clone, Debug, PartialEq)]
pub enum Zone {
    Polygon { vertices: Vec<[f64; 2]>, inclusion: bool },
    Circle { center: [f64; 2], radius: f64, inclusion: bool },
}

impl Zone {
    fn inclusion(&self) -> bool {
        match self {
            Zone::Polygon { inclusion, .. } | Zone::Circle { inclusion, .. } => *inclusion,
        }
    }

    /// True when `p` is inside the zone.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Zone::Circle { center, radius, .. } => (p[0] - center[0]).hypot(p[1] - center[1]) <= *radius,
            Zone::Polygon { vertices, .. } => point_in_polygon(p, vertices),
        }
    }
}

/// Even-odd ray casting.
fn point_in_polygon(p: [f64; 2], v: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let mut j = v.len().wrapping_sub(1);
    for i in 0..v.len() {
        let (a, b) = (v[i], v[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// What a breach does (GF_ACTION).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Action {
    None,
    Warning,
    #[default]
    Hold,
    Return,
    /// PX4's 4 (terminate) is flown as a landing: a SITL has no parachute.
    Land,
}

impl Action {
    pub fn from_param(v: i32) -> Self {
        match v {
            0 => Action::None,
            1 => Action::Warning,
            3 => Action::Return,
            4 | 5 => Action::Land,
            _ => Action::Hold,
        }
    }
}

/// The whole fence.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fence {
    pub zones: Vec<Zone>,
    /// GF_MAX_HOR_DIST, m (0 = no limit).
    pub max_horizontal: f64,
    /// GF_MAX_VER_DIST, m (0 = no limit).
    pub max_vertical: f64,
    pub action: Action,
}

impl Fence {
    /// True when anything is checked at all.
    pub fn enabled(&self) -> bool {
        !self.zones.is_empty() || self.max_horizontal > 0.0 || self.max_vertical > 0.0
    }

    /// Why `p` is outside the fence (home at `home`), or `None` when it is inside.
    pub fn breach(&self, p: V3, home: V3) -> Option<&'static str> {
        let xy = [p.x, p.y];
        if self.max_horizontal > 0.0 && (p.x - home.x).hypot(p.y - home.y) > self.max_horizontal {
            return Some("beyond GF_MAX_HOR_DIST");
        }
        if self.max_vertical > 0.0 && p.z - home.z > self.max_vertical {
            return Some("above GF_MAX_VER_DIST");
        }
        if self.zones.iter().any(|z| !z.inclusion() && z.contains(xy)) {
            return Some("inside an exclusion zone");
        }
        let mut inclusions = self.zones.iter().filter(|z| z.inclusion()).peekable();
        if inclusions.peek().is_some() && !inclusions.any(|z| z.contains(xy)) {
            return Some("outside the inclusion zones");
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(inclusion: bool) -> Zone {
        Zone::Polygon { vertices: vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]], inclusion }
    }

    #[test]
    fn polygons_and_circles_contain_what_they_should() {
        assert!(square(true).contains([5.0, 5.0]));
        assert!(!square(true).contains([11.0, 5.0]));
        assert!(!square(true).contains([5.0, -0.1]));
        let c = Zone::Circle { center: [0.0, 0.0], radius: 5.0, inclusion: false };
        assert!(c.contains([3.0, 4.0]) && !c.contains([3.1, 4.0]));
    }

    #[test]
    fn breaches_name_their_cause_and_no_fence_is_no_breach() {
        let home = V3::zeros();
        assert_eq!(Fence::default().breach(V3::new(1e4, 0.0, 1e3), home), None);
        assert!(!Fence::default().enabled());
        let f = Fence { max_horizontal: 15.0, max_vertical: 20.0, ..Default::default() };
        assert_eq!(f.breach(V3::new(14.0, 0.0, 5.0), home), None);
        assert_eq!(f.breach(V3::new(12.0, 9.1, 5.0), home), Some("beyond GF_MAX_HOR_DIST"));
        assert_eq!(f.breach(V3::new(0.0, 0.0, 20.5), home), Some("above GF_MAX_VER_DIST"));
        let f = Fence {
            zones: vec![square(true), Zone::Circle { center: [5.0, 5.0], radius: 1.0, inclusion: false }],
            ..Default::default()
        };
        assert_eq!(f.breach(V3::new(2.0, 2.0, 5.0), home), None);
        assert_eq!(f.breach(V3::new(5.0, 5.5, 5.0), home), Some("inside an exclusion zone"));
        assert_eq!(f.breach(V3::new(-1.0, 2.0, 5.0), home), Some("outside the inclusion zones"));
        assert_eq!(Action::from_param(4), Action::Land);
        assert_eq!(Action::from_param(2), Action::Hold);
    }
}
