//! The file work of MAV_CMD_PREFLIGHT_STORAGE and of the mission plans, done off the
//! lockstep thread.

use crate::params::{file, ParamStore};
use std::path::Path;

/// Header line of a parameter file written on a ground station's request.
const SAVED_BY: &str = "Saved by MAV_CMD_PREFLIGHT_STORAGE";

/// Writes `params` to `path` atomically (a temporary file, fsync, rename).
pub fn save(params: &ParamStore, path: &Path) -> Result<(), String> {
    file::save(params, path, &[SAVED_BY]).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes a plan file atomically, creating its directory first.
pub fn save_plan(path: &Path, text: &str) -> Result<(), String> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    dir.map_or(Ok(()), std::fs::create_dir_all)
        .and_then(|()| crate::fsutil::write_bytes_atomically(path, text.as_bytes()))
        .map_err(|e| format!("{}: {e}", path.display()))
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
    fn a_plan_is_saved_into_a_directory_made_for_it() {
        let dir = std::env::temp_dir().join(format!("plan-storage-test-{}", std::process::id()));
        let path = dir.join("deeper").join("mission-0.waypoints");
        save_plan(&path, "QGC WPL 110\n").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "QGC WPL 110\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
