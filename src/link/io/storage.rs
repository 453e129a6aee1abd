//! The file work of MAV_CMD_PREFLIGHT_STORAGE, done off the lockstep thread.

use crate::params::{file, ParamStore};
use std::path::Path;

/// Header line of a parameter file written on a ground station's request.
const SAVED_BY: &str = "Saved by MAV_CMD_PREFLIGHT_STORAGE";

/// Writes `params` to `path` atomically (a temporary file, fsync, rename).
pub fn save(params: &ParamStore, path: &Path) -> Result<(), String> {
    file::save(params, path, &[SAVED_BY]).map_err(|e| format!("{}: {e}", path.display()))
}

/// `params` with the values of the file at `path` applied (all lines checked first).
pub fn load(mut params: ParamStore, path: &Path) -> Result<ParamStore, String> {
    file::load(&mut params, path).map_err(|e| e.to_string())?;
    Ok(params)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Param;

    #[test]
    fn a_saved_file_loads_back_and_a_missing_one_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("storage-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.params");
        let mut p = ParamStore::default();
        p.set(Param::AC_K1_P, 31.0).unwrap();
        save(&p, &path).unwrap();
        assert_eq!(load(ParamStore::default(), &path).unwrap(), p);
        let e = load(ParamStore::default(), &dir.join("missing.params")).unwrap_err();
        assert!(e.contains("missing.params"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
