//! Where the tests put the pictures the README shows: under the target directory
//! (`CARGO_TARGET_TMPDIR/screenshots`), so a test run never changes the source tree.
//! `scripts/screenshots.sh` sets `MICROINJECT_SCREENSHOT_DIR` to `screenshots/` to refresh them.

use std::path::PathBuf;

/// The folder screenshots are written to, created if missing.
pub fn screenshot_dir() -> PathBuf {
    let dir = std::env::var_os("MICROINJECT_SCREENSHOT_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("screenshots"));
    std::fs::create_dir_all(&dir).expect("create the screenshot folder");
    dir
}
