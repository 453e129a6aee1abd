//! The typed parameter registry: every tunable of the autopilot with its type, default, range,
//! unit and description, in a stable order (the MAVLink `param_index`).
//!
//! REAL32 values are held exactly as they travel on the wire (rounded to f32), so the value a
//! ground station reads back is the value the controller flies.

pub mod file;
mod table;

pub use table::DEFINITIONS;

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
    pub fn len(&self) -> usize {
        self.values.len()
    }

    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The index of `name`.
    pub fn index_of(name: &str) -> Option<usize> {
        DEFINITIONS.iter().position(|d| d.name == name)
    }

    pub fn def(index: usize) -> Option<&'static ParamDef> {
        DEFINITIONS.get(index)
    }

    /// Value by name; panics on a name that is not in the table (a programming error).
    pub fn get(&self, name: &str) -> f64 {
        self.values[Self::index_of(name).unwrap_or_else(|| panic!("no parameter {name}"))]
    }

    pub fn get_index(&self, index: usize) -> Option<f64> {
        self.values.get(index).copied()
    }

    /// Checks a value for `name` without storing it; returns the quantized value.
    pub fn check(name: &str, value: f64, kind: Option<ParamType>) -> Result<(usize, f64), ParamError> {
        let index = Self::index_of(name).ok_or_else(|| ParamError::Unknown(name.to_string()))?;
        let d = &DEFINITIONS[index];
        if let Some(k) = kind {
            if k != d.kind {
                return Err(ParamError::WrongType { name: name.into(), expected: d.kind, got: k });
            }
        }
        if !value.is_finite() {
            return Err(ParamError::NotFinite { name: name.into(), value });
        }
        if d.kind == ParamType::Int32 && value.fract() != 0.0 {
            return Err(ParamError::NotInteger { name: name.into(), value });
        }
        let q = quantize(d.kind, value);
        if q < quantize(d.kind, d.min) || q > quantize(d.kind, d.max) {
            return Err(ParamError::OutOfRange { name: name.into(), value, min: d.min, max: d.max });
        }
        Ok((index, q))
    }

    /// Sets `name` after [`Self::check`]; returns the stored value.
    pub fn set(&mut self, name: &str, value: f64) -> Result<f64, ParamError> {
        let (i, q) = Self::check(name, value, None)?;
        self.values[i] = q;
        Ok(q)
    }

    /// (definition, value) pairs in index order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static ParamDef, f64)> + '_ {
        DEFINITIONS.iter().zip(self.values.iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_short_and_defaults_in_range() {
        let mut seen = std::collections::HashSet::new();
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
        let old = s.get("AC_K1_P");
        assert!(matches!(s.set("AC_K1_P", f64::NAN), Err(ParamError::NotFinite { .. })));
        assert!(matches!(s.set("AC_K1_P", -1.0), Err(ParamError::OutOfRange { .. })));
        assert!(matches!(s.set("NO_SUCH", 1.0), Err(ParamError::Unknown(_))));
        assert!(matches!(s.set("RATE_CTRL", 1.5), Err(ParamError::NotInteger { .. })));
        assert!(matches!(
            ParamStore::check("RATE_CTRL", 1.0, Some(ParamType::Real32)),
            Err(ParamError::WrongType { .. })
        ));
        assert_eq!(s.get("AC_K1_P"), old);
        assert_eq!(s.set("AC_K1_P", 0.1).unwrap(), 0.1f32 as f64);
    }
}
