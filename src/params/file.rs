//! QGroundControl's `.params` format: tab-separated
//! `vehicle-id  component-id  name  value  type`, `#` comments.

use super::{Param, ParamError, ParamStore, ParamType};
use std::fmt::Write as _;
use std::path::Path;

/// A `.params` file that could not be applied, naming the line.
#[derive(Debug, thiserror::Error)]
pub enum ParamsFileError {
    #[error("cannot read {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{path}:{line}: {message}")]
    Syntax { path: String, line: usize, message: String },
    #[error("{path}:{line}: {source}")]
    Value { path: String, line: usize, source: ParamError },
}

/// Applies `text` (QGC format) to `store`. All lines are checked before anything changes.
pub fn apply_str(store: &mut ParamStore, text: &str, origin: &str) -> Result<usize, ParamsFileError> {
    let mut updates = Vec::new();
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let syntax = |message: String| ParamsFileError::Syntax { path: origin.into(), line: n + 1, message };
        let cols: Vec<&str> = line.split(['\t', ' ']).filter(|c| !c.is_empty()).collect();
        if cols.len() != 5 {
            return Err(syntax(format!(
                "expected 5 columns (vehicle, component, name, value, type), got {}",
                cols.len()
            )));
        }
        let value: f64 = cols[3].parse().map_err(|_| syntax(format!("value `{}` is not a number", cols[3])))?;
        let kind = cols[4]
            .parse::<u8>()
            .ok()
            .and_then(ParamType::from_code)
            .ok_or_else(|| syntax(format!("type `{}` is not 9 (REAL32) or 6 (INT32)", cols[4])))?;
        let value_error = |source| ParamsFileError::Value { path: origin.into(), line: n + 1, source };
        let param = Param::from_name(cols[2]).ok_or_else(|| value_error(ParamError::Unknown(cols[2].to_string())))?;
        let q = ParamStore::check(param, value, Some(kind)).map_err(value_error)?;
        updates.push((param, q));
    }
    for &(param, q) in &updates {
        store.values[param.index()] = q;
    }
    Ok(updates.len())
}

/// Reads and applies a `.params` file.
pub fn load(store: &mut ParamStore, path: &Path) -> Result<usize, ParamsFileError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| ParamsFileError::Io { path: path.display().to_string(), source })?;
    apply_str(store, &text, &path.display().to_string())
}

/// The whole store in QGC format, preceded by `header` lines (each written as a `#` comment).
#[allow(clippy::let_underscore_must_use)] // `writeln!` to a String cannot fail
pub fn to_string(store: &ParamStore, header: &[&str], sysid: u8, compid: u8) -> String {
    let mut s = String::new();
    for h in header {
        let _ = writeln!(s, "# {h}");
    }
    s.push_str("#\n# Vehicle-Id\tComponent-Id\tName\tValue\tType\n");
    for (p, v) in store.iter() {
        let d = p.def();
        let value = match d.kind {
            ParamType::Real32 => format!("{}", v as f32),
            ParamType::Int32 => format!("{}", v as i64),
        };
        let _ = writeln!(s, "{sysid}\t{compid}\t{}\t{value}\t{}", d.name, d.kind.code());
    }
    s
}

/// Writes the store atomically, under the vehicle's system id (`MAV_SYS_ID`).
pub fn save(store: &ParamStore, path: &Path, header: &[&str]) -> std::io::Result<()> {
    let sysid = store.get(super::Param::MAV_SYS_ID) as u8;
    crate::fsutil::write_bytes_atomically(path, to_string(store, header, sysid, 1).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::super::DEFINITIONS;
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let mut a = ParamStore::default();
        a.set(Param::AC_K2_P, 1.2345678e-4).unwrap();
        a.set(Param::RATE_CTRL, 2.0).unwrap();
        let text = to_string(&a, &["test"], 1, 1);
        let mut b = ParamStore::default();
        b.set(Param::AC_K2_P, 7.0).unwrap();
        assert_eq!(apply_str(&mut b, &text, "t").unwrap(), DEFINITIONS.len());
        assert_eq!(a, b);
    }

    #[test]
    fn a_bad_line_changes_nothing_and_names_the_line() {
        let mut s = ParamStore::default();
        let before = s.clone();
        let text = "1\t1\tAC_K1_P\t5\t9\n1\t1\tAC_K1_Q\tnan\t9\n";
        let e = apply_str(&mut s, text, "f.params").unwrap_err().to_string();
        assert!(e.contains("f.params:2") && e.contains("AC_K1_Q"), "{e}");
        assert_eq!(s, before);
        let e = apply_str(&mut s, "1 1 AC_K1_P 5\n", "f").unwrap_err().to_string();
        assert!(e.contains("5 columns"), "{e}");
        let e = apply_str(&mut s, "1 1 RATE_CTRL 1 9\n", "f").unwrap_err().to_string();
        assert!(e.contains("type"), "{e}");
        let e = apply_str(&mut s, "1 1 NO_SUCH 1 9\n", "f").unwrap_err().to_string();
        assert!(e.contains("f:1") && e.contains("unknown parameter NO_SUCH"), "{e}");
    }
}
