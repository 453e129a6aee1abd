//! The file work of MAV_CMD_PREFLIGHT_STORAGE, of the mission plans and of the MAVLink 2
//! signing key, done off the lockstep thread.

use crate::link::ground::signing::{self, SecretKey};
use crate::params::{file, ParamStore};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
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

/// Writes the signing key file atomically, readable by its owner only (a temporary file made
/// with mode 0600, fsync, rename, fsync of the directory); `None` removes it (signing off).
pub fn save_signing_key(path: &Path, key: Option<&SecretKey>, timestamp: u64) -> Result<(), String> {
    let at = |e: std::io::Error| format!("{}: {e}", path.display());
    let Some(key) = key else {
        return match std::fs::remove_file(path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(at(e)),
            _ => Ok(()),
        };
    };
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("signing.key");
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    // A temporary file left by a killed run may have other permissions: start afresh.
    #[allow(clippy::let_underscore_must_use)]
    let _ = std::fs::remove_file(&tmp);
    let result = (|| {
        let mut f = std::fs::OpenOptions::new().write(true).create_new(true).mode(0o600).open(&tmp)?;
        f.write_all(signing::key_file_text(key, timestamp).as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)?;
        std::fs::File::open(dir)?.sync_all()
    })();
    if result.is_err() {
        // Best effort: the error that matters is the one returned.
        #[allow(clippy::let_underscore_must_use)]
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(at)
}

/// The signing key file's key and timestamp; `None` when there is no file (signing off).
pub fn load_signing_key(path: &Path) -> Result<Option<(SecretKey, u64)>, String> {
    match std::fs::read_to_string(path) {
        Ok(text) => signing::parse_key_file(&text).map_err(|e| format!("{}: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: {e}", path.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Param;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_signing_key_is_saved_private_loads_back_and_none_removes_it() {
        let dir = std::env::temp_dir().join(format!("signing-storage-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("signing-0.key");
        assert_eq!(load_signing_key(&path), Ok(None));
        let key = SecretKey::new([0x5A; signing::KEY_LEN]).unwrap();
        save_signing_key(&path, Some(&key), 42).unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
        assert_eq!(load_signing_key(&path), Ok(Some((key, 42))));
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "no temporary file is left");
        save_signing_key(&path, None, 0).unwrap();
        assert!(!path.exists());
        save_signing_key(&path, None, 0).unwrap();
        std::fs::write(&path, "key 12\n").unwrap();
        assert!(load_signing_key(&path).unwrap_err().contains("signing-0.key"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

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
