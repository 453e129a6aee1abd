//! The typed parameter registry: every tunable of the autopilot with its type, default, range,
//! unit and description, in a stable order (the MAVLink `param_index`).
//!
//! Code addresses a parameter by its typed id [`Param`] (`Param::MIS_TAKEOFF_ALT`); only the
//! links from outside (ground stations, `.params` files) look names up, with
//! [`Param::from_name`], and get a refusal for an unknown one.
//!
//! REAL32 values are held exactly as they travel on the wire (rounded to f32), so the value a
//! ground station reads back is the value the controller flies.

pub mod file;
mod table;

pub use table::{Param, DEFINITIONS};

/// MAVLink parameter types used here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamType {
    /// MAV_PARAM_TYPE_REAL32 (9).
    Real32,
    /// MAV_PARAM_TYPE_INT32 (6).
    Int32,
}

impl ParamType {
    /// The MAV_PARAM_TYPE code.
    pub fn code(self) -> u8 {
        match self {
            ParamType::Real32 => 9,
            ParamType::Int32 => 6,
        }
    }

    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            9 => Some(ParamType::Real32),
            6 => Some(ParamType::Int32),
            _ => None,
        }
    }
}

/// The static description of one parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDef {
    /// At most 16 characters (MAVLink `param_id`).
    pub name: &'static str,
    pub kind: ParamType,
    pub default: f64,
    pub min: f64,
    pub max: f64,
    pub unit: &'static str,
    pub description: &'static str,
}

impl Param {
    /// The definition: name, type, default, range, unit, description.
    pub fn def(self) -> &'static ParamDef {
        &DEFINITIONS[self as usize]
    }

    /// The MAVLink `param_id` (at most 16 characters).
    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// The MAVLink `param_index`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The parameter at `param_index`, if there is one.
    pub fn from_index(index: usize) -> Option<Self> {
        Self::ALL.get(index).copied()
    }

    /// The parameter called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| p.name() == name)
    }
}

/// Why a value was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter {0}")]
    Unknown(String),
    #[error("{name}: value {value} is not a finite number")]
    NotFinite { name: String, value: f64 },
    #[error("{name}: {value} is outside [{min}, {max}]")]
    OutOfRange { name: String, value: f64, min: f64, max: f64 },
    #[error("{name}: {value} is not an integer")]
    NotInteger { name: String, value: f64 },
    #[error("{name}: has type {expected:?}, got {got:?}")]
    WrongType { name: String, expected: ParamType, got: ParamType },
}

/// Current values of every parameter, indexed like [`DEFINITIONS`].
#[derive(Clone, Debug, PartialEq)]
pub struct ParamStore {
    values: Vec<f64>,
}

impl Default for ParamStore {
    fn default() -> Self {
        Self { values: DEFINITIONS.iter().map(|d| quantize(d.kind, d.default)).collect() }
    }
}

/// The value as the wire holds it.
pub fn quantize(kind: ParamType, v: f64) -> f64 {
    match kind {
        ParamType::Real32 => v as f32 as f64,
        ParamType::Int32 => v,
    }
}

impl ParamStore {
    /// The number of parameters (MAVLink `param_count`).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The value of `param`.
    #[inline]
    pub fn get(&self, param: Param) -> f64 {
        self.values[param.index()]
    }

    /// Checks a value for `param` without storing it (`kind`: the type the value arrived
    /// with, if known); returns the quantized value.
    pub fn check(param: Param, value: f64, kind: Option<ParamType>) -> Result<f64, ParamError> {
        let d = param.def();
        let name = || d.name.to_string();
        if let Some(k) = kind {
            if k != d.kind {
                return Err(ParamError::WrongType { name: name(), expected: d.kind, got: k });
            }
        }
        if !value.is_finite() {
            return Err(ParamError::NotFinite { name: name(), value });
        }
        if d.kind == ParamType::Int32 && value.fract() != 0.0 {
            return Err(ParamError::NotInteger { name: name(), value });
        }
        let q = quantize(d.kind, value);
        if q < quantize(d.kind, d.min) || q > quantize(d.kind, d.max) {
            return Err(ParamError::OutOfRange { name: name(), value, min: d.min, max: d.max });
        }
        Ok(q)
    }

    /// Sets `param` after [`Self::check`]; returns the stored value.
    pub fn set(&mut self, param: Param, value: f64) -> Result<f64, ParamError> {
        let q = Self::check(param, value, None)?;
        self.values[param.index()] = q;
        Ok(q)
    }

    /// (parameter, value) pairs in index order.
    pub fn iter(&self) -> impl Iterator<Item = (Param, f64)> + '_ {
        Param::ALL.iter().copied().zip(self.values.iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_short_and_defaults_in_range() {
        let mut seen = std::collections::HashSet::new();
        assert_eq!(Param::ALL.len(), DEFINITIONS.len());
        for (i, p) in Param::ALL.iter().enumerate() {
            assert_eq!((p.index(), Param::from_index(i), Param::from_name(p.name())), (i, Some(*p), Some(*p)));
        }
        assert_eq!(Param::from_name("NO_SUCH"), None);
        assert_eq!(Param::from_index(DEFINITIONS.len()), None);
        for d in DEFINITIONS {
            assert!(d.name.len() <= 16, "{} longer than 16", d.name);
            assert!(seen.insert(d.name), "{} twice", d.name);
            assert!(d.min <= d.default && d.default <= d.max, "{} default out of range", d.name);
            assert!(!d.description.is_empty());
        }
    }

    #[test]
    fn bad_values_are_refused_and_leave_the_old_value() {
        let mut s = ParamStore::default();
        let old = s.get(Param::AC_K1_P);
        assert!(matches!(s.set(Param::AC_K1_P, f64::NAN), Err(ParamError::NotFinite { .. })));
        assert!(matches!(s.set(Param::AC_K1_P, -1.0), Err(ParamError::OutOfRange { .. })));
        assert!(matches!(s.set(Param::RATE_CTRL, 1.5), Err(ParamError::NotInteger { .. })));
        assert!(matches!(
            ParamStore::check(Param::RATE_CTRL, 1.0, Some(ParamType::Real32)),
            Err(ParamError::WrongType { .. })
        ));
        assert_eq!(s.get(Param::AC_K1_P), old);
        assert_eq!(s.set(Param::AC_K1_P, 0.1).unwrap(), 0.1f32 as f64);
    }
}
