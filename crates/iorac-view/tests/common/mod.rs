//! Helpers of the integration tests: the workspace root, scratch directories, scenarios.

use std::path::{Path, PathBuf};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// An empty directory `<target tmp>/<group>/<name>`.
pub fn scratch(group: &str, name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(group)
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `scenarios/fig4.toml` (both bodies uncertain, a disturbance, SMC, PD and IO-RAC) cut to
/// `duration` s, with every 2nd sample written and no case-study analysis, as
/// `dir/short.toml`.
#[allow(dead_code)]
pub fn short_fig4(dir: &Path, duration: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/fig4.toml")).unwrap();
    let models = root().join("models");
    // Its settings up to the figures of merit, which are set for 240 s.
    let settings = &text[..text.find("[metrics]").unwrap()];
    let text = format!(
        "{}[output]\ncsv_stride = 2\n\n[metrics]\nwindows = [[0.0, {duration:?}]]\nsample_times_s = [{duration:?}]\n",
        settings
            .replace("\"../models/", &format!("\"{}/", models.display()))
            .replace("duration_s = 240.0", &format!("duration_s = {duration:?}"))
    );
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    path
}
