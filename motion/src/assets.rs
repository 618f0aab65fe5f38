//! Where the bundled assets (the capture, its labels, the models) are found, in one documented order, so
//! the CLI, the Python package and its Ray or SB3 workers find them from any directory and on machines
//! without the checkout:
//!
//! 1. the folder named by the environment variable `RINGSIDE_ASSETS` (an explicit choice wins; an error if it
//!    does not hold the assets, so a typo is not silently replaced by another copy);
//! 2. the package data of the installed Python package (`ringside/assets`, registered by its `__init__` through
//!    [`set_package_dir`]);
//! 3. the checkout this binary was built from (`<checkout>/assets`), which is what a developer has.
//!
//! The working directory is not searched: an unrelated `assets/` folder there must not change a bout.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The environment variable that names the assets folder.
pub const ASSETS_ENV: &str = "RINGSIDE_ASSETS";

/// A file every complete assets folder holds; a folder without it is not one.
pub const MARKER: &str = "mocap/Boxing_Toes.bvh";

/// The bundled capture, relative to the assets folder.
pub const CAPTURE: &str = "mocap/Boxing_Toes.bvh";

static PACKAGE_DIR: OnceLock<PathBuf> = OnceLock::new();

/// Registers the package data folder of the Python package (step 2). The first call wins: one process has
/// one installed package.
pub fn set_package_dir(dir: &Path) -> Result<(), String> {
    if !dir.join(MARKER).is_file() {
        return Err(format!("{}: not an assets folder (no {MARKER} in it)", dir.display()));
    }
    let _ = PACKAGE_DIR.set(dir.to_path_buf());
    Ok(())
}

fn checkout_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join("assets")
}

/// The assets folder, by the order in the module docs; the error names every place looked at.
pub fn dir() -> Result<PathBuf, String> {
    if let Some(v) = std::env::var_os(ASSETS_ENV) {
        let d = PathBuf::from(&v);
        if v.is_empty() {
            return Err(format!("{ASSETS_ENV} is set but empty"));
        }
        if !d.join(MARKER).is_file() {
            return Err(format!("{ASSETS_ENV}={}: not an assets folder (no {MARKER} in it)", d.display()));
        }
        return Ok(d);
    }
    if let Some(d) = PACKAGE_DIR.get() {
        return Ok(d.clone());
    }
    let d = checkout_dir();
    if d.join(MARKER).is_file() {
        return Ok(d);
    }
    Err(format!(
        "bundled assets not found: set {ASSETS_ENV} to a folder holding {MARKER} and models/ (looked at the \
         Python package's data: none registered; the checkout this was built from: {})",
        d.display()
    ))
}

/// A bundled file or folder, `relative` to the assets folder (e.g. [`CAPTURE`] or `models/default`).
pub fn path(relative: &str) -> Result<PathBuf, String> {
    let p = dir()?.join(relative);
    if p.exists() {
        Ok(p)
    } else {
        Err(format!("bundled asset {}: no such file or folder", p.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checkout_holds_the_assets() {
        assert!(checkout_dir().join(MARKER).is_file());
        assert!(path(CAPTURE).unwrap().is_file());
        assert!(path("models/default").unwrap().is_dir());
        assert!(path("no/such/file").unwrap_err().contains("no/such/file"));
    }

    #[test]
    fn a_folder_without_the_capture_is_refused() {
        let e = set_package_dir(Path::new("/")).unwrap_err();
        assert!(e.contains("not an assets folder"), "{e}");
    }
}
