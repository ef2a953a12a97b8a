//! The repository's fixture files (`fixtures/robots/...`, `fixtures/environments/...`)
//! that some commands use by default, found from any directory.
//!
//! Search order: `--fixtures DIR` (global flag), then the `FMC_FIXTURES` environment
//! variable — either of them, when given, is the only place looked in — then a `fixtures`
//! directory beside the binary or in one of its parent directories (which covers
//! `target/debug/fmc` inside the repository), then `fixtures` in the current directory.
//!
//! The commands that read default fixtures (`fmc reproduce`, `fmc fma`) are the `sim`
//! feature's: a build without it keeps the `--fixtures` flag and uses none of the search.
#![cfg_attr(not(feature = "sim"), allow(dead_code))]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{Result, bail};

/// The environment variable naming the fixtures directory.
pub const ENV: &str = "FMC_FIXTURES";

static FLAG: OnceLock<Option<PathBuf>> = OnceLock::new();

/// Records the `--fixtures DIR` flag (called once, from `main`).
pub fn set_flag(dir: Option<PathBuf>) {
    let _ = FLAG.set(dir);
}

/// The places searched, in order, each with what it is.
fn candidates() -> Vec<(String, PathBuf, bool)> {
    if let Some(Some(dir)) = FLAG.get() {
        return vec![("--fixtures".into(), dir.clone(), true)];
    }
    if let Some(dir) = std::env::var_os(ENV).filter(|d| !d.is_empty()) {
        return vec![(ENV.into(), PathBuf::from(dir), true)];
    }
    let mut places = Vec::new();
    if let Ok(exe) = std::env::current_exe() {
        let exe = exe.canonicalize().unwrap_or(exe);
        for dir in exe.ancestors().skip(1) {
            places.push(("beside the binary".into(), dir.join("fixtures"), false));
        }
    }
    let here =
        std::env::current_dir().map_or_else(|_| PathBuf::from("fixtures"), |d| d.join("fixtures"));
    places.push(("the current directory".into(), here, false));
    places
}

/// The fixture file or directory `relative` (e.g. `robots/powercube.toml`), from the first
/// place that has it.
///
/// # Errors
/// When no place has it: the error names every place searched.
pub fn find(relative: &str) -> Result<PathBuf> {
    let places = candidates();
    for (_, dir, _) in &places {
        let p = dir.join(relative);
        if p.exists() {
            return Ok(p);
        }
    }
    let mut searched: Vec<String> = Vec::new();
    for (what, dir, _) in &places {
        if what == "beside the binary" {
            if searched.iter().any(|s| s.contains("parent directories")) {
                continue;
            }
            let start = dir.parent().unwrap_or(dir);
            searched.push(format!(
                "`fixtures` in {} and its parent directories (beside the binary)",
                start.display()
            ));
        } else {
            searched.push(format!("{} ({what})", dir.display()));
        }
    }
    let explicit = places.first().is_some_and(|(_, _, e)| *e);
    bail!(
        "fixture `{relative}` not found; searched {}{}",
        searched.join(", "),
        if explicit {
            String::new()
        } else {
            format!("; give --fixtures DIR or set {ENV}")
        }
    )
}

/// `path` when given, else the fixture `relative`.
///
/// # Errors
/// As [`find`], when no path is given.
pub fn or_default(path: Option<&Path>, relative: &str) -> Result<PathBuf> {
    match path {
        Some(p) => Ok(p.to_path_buf()),
        None => find(relative),
    }
}
