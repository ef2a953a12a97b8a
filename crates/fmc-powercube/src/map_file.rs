//! A module's current–torque map file: what `fmc ident current-torque --out` writes and
//! what the effort path of the drivers loads ([`CurrentTorqueMap`], thesis section
//! 3.1.1.1). TOML, SI, the unit in each key:
//!
//! ```toml
//! # Current-torque map (SI: A, N*m/A), fitted by the procedure of thesis section 3.1.1.1.
//! # tau = slope_Nm_per_A * sgn(i) * max(|i| - dead_band_A, 0)
//! module_id = 3            # optional: the address it was measured at
//! serial = 1003            # optional: the module's serial number (checked on load)
//! firmware = "3518"        # optional: the module's firmware version (hex)
//! gear_ratio = 160.0       # optional: the module's gear ratio
//! dead_band_A = 0.55
//! slope_Nm_per_A = 4.0     # output side
//! r2 = 0.995               # optional: of the fit
//! source = "fmc ident current-torque (thesis section 3.1.1.1)"
//! ```
//!
//! Files written by earlier versions (`dead_band`, `torque_per_amp` and a free-text
//! `module` name) still load: the two numbers are the same, the name joins `source`.
//!
//! A map that records a serial number is refused for a module that reports another one
//! ([`CurrentTorqueMapFile::check_module`]): a map belongs to a module, not to an address.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::codec::{CodecError, ModuleId};
use crate::module::{CurrentTorqueMap, ModuleInfo};

/// A map file that cannot be used: the file, the line (when known), the key, why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapFileError {
    /// The map file.
    pub path: PathBuf,
    /// 1-based line of the offending value, if known.
    pub line: Option<usize>,
    /// The key (`""` for the file as a whole).
    pub key: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for MapFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": {}", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for MapFileError {}

/// A module's current–torque map with its provenance (see the module docs for the
/// format).
#[derive(Debug, Clone, PartialEq)]
pub struct CurrentTorqueMapFile {
    /// The address the map was measured at, if recorded.
    pub module_id: Option<u8>,
    /// The module's serial number, if recorded.
    pub serial: Option<u32>,
    /// The module's firmware version (hex-coded, as the module reports it), if recorded.
    pub firmware: Option<u16>,
    /// The module's gear ratio, if recorded.
    pub gear_ratio: Option<f64>,
    /// Dead band `i₀`, A.
    pub dead_band_a: f64,
    /// Slope `k`, N·m/A (output side).
    pub slope_nm_per_a: f64,
    /// r² of the fit, if recorded.
    pub r2: Option<f64>,
    /// Where the numbers come from.
    pub source: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)] // the keys carry their units (A, Nm)
struct RawMap {
    module_id: Option<Spanned<i64>>,
    serial: Option<Spanned<i64>>,
    firmware: Option<Spanned<String>>,
    gear_ratio: Option<Spanned<f64>>,
    dead_band_A: Option<Spanned<f64>>,
    slope_Nm_per_A: Option<Spanned<f64>>,
    /// `dead_band_A` in the files of earlier versions.
    dead_band: Option<Spanned<f64>>,
    /// `slope_Nm_per_A` in the files of earlier versions.
    torque_per_amp: Option<Spanned<f64>>,
    r2: Option<Spanned<f64>>,
    source: Option<String>,
    /// Earlier versions' free-text name of the module ("PR 090"): read, kept in `source`.
    module: Option<String>,
}

use fmc_math::files::line_of;

impl CurrentTorqueMapFile {
    /// The map of a fit (dead band A, slope N·m/A) for the module `info` describes: its
    /// address, serial number, firmware and gear ratio are recorded.
    pub fn new(
        map: CurrentTorqueMap,
        info: Option<&ModuleInfo>,
        r2: Option<f64>,
        source: &str,
    ) -> Self {
        Self {
            module_id: info.map(|i| i.id.get()),
            serial: info.map(|i| i.serial),
            firmware: info.map(|i| i.version),
            gear_ratio: info.map(|i| i.gear_ratio),
            dead_band_a: map.dead_band,
            slope_nm_per_a: map.torque_per_amp,
            r2,
            source: Some(source.to_string()),
        }
    }

    /// The map the driver uses.
    pub fn map(&self) -> CurrentTorqueMap {
        CurrentTorqueMap {
            dead_band: self.dead_band_a,
            torque_per_amp: self.slope_nm_per_a,
        }
    }

    /// Parses a map file's text; `path` names it in errors.
    ///
    /// # Errors
    /// [`MapFileError`] naming the line and key: bad TOML, an unknown or missing key, a
    /// negative or non-finite dead band, a non-positive slope, a module id outside 1..31,
    /// an r² outside [0, 1].
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, MapFileError> {
        let err = |span: Option<std::ops::Range<usize>>, key: &str, message: String| MapFileError {
            path: path.to_path_buf(),
            line: span.map(|s| line_of(text, s.start)),
            key: key.to_string(),
            message,
        };
        let raw: RawMap = toml::from_str(text).map_err(|e| {
            let msg = e.message().trim().to_string();
            let key = ["dead_band_A", "slope_Nm_per_A"]
                .into_iter()
                .find(|k| msg.contains(k))
                .unwrap_or("");
            err(e.span(), key, msg)
        })?;
        // Today's key, or the earlier version's spelling of it; not both.
        let either = |now: Option<Spanned<f64>>,
                      before: Option<Spanned<f64>>,
                      key: &str,
                      old: &str| match (now, before) {
            (Some(v), None) | (None, Some(v)) => Ok(v),
            (Some(_), Some(b)) => Err(err(
                Some(b.span()),
                old,
                format!("give `{key}` or the earlier `{old}`, not both"),
            )),
            (None, None) => Err(err(None, key, format!("missing field `{key}`"))),
        };
        let db_v = either(raw.dead_band_A, raw.dead_band, "dead_band_A", "dead_band")?;
        let k_v = either(
            raw.slope_Nm_per_A,
            raw.torque_per_amp,
            "slope_Nm_per_A",
            "torque_per_amp",
        )?;
        let db = *db_v.get_ref();
        if !(db.is_finite() && db >= 0.0) {
            return Err(err(
                Some(db_v.span()),
                "dead_band_A",
                format!("{db}: expected a finite current >= 0 A"),
            ));
        }
        let k = *k_v.get_ref();
        if !(k.is_finite() && k > 0.0) {
            return Err(err(
                Some(k_v.span()),
                "slope_Nm_per_A",
                format!("{k}: expected a finite slope > 0 N*m/A"),
            ));
        }
        let module_id = match raw.module_id {
            Some(v) => match u8::try_from(*v.get_ref()) {
                Ok(id) if ModuleId::new(id).is_ok() => Some(id),
                _ => {
                    return Err(err(
                        Some(v.span()),
                        "module_id",
                        format!("{}: expected an address 1..31", v.get_ref()),
                    ));
                }
            },
            None => None,
        };
        let serial = match raw.serial {
            Some(v) => Some(u32::try_from(*v.get_ref()).map_err(|_| {
                err(
                    Some(v.span()),
                    "serial",
                    format!("{}: expected 0..=4294967295", v.get_ref()),
                )
            })?),
            None => None,
        };
        let firmware = match raw.firmware {
            Some(v) => Some(u16::from_str_radix(v.get_ref(), 16).map_err(|_| {
                err(
                    Some(v.span()),
                    "firmware",
                    format!("`{}`: expected 1 to 4 hex digits", v.get_ref()),
                )
            })?),
            None => None,
        };
        let gear_ratio = match raw.gear_ratio {
            Some(v) if !(v.get_ref().is_finite() && *v.get_ref() > 0.0) => {
                return Err(err(
                    Some(v.span()),
                    "gear_ratio",
                    format!("{}: expected > 0", v.get_ref()),
                ));
            }
            Some(v) => Some(v.into_inner()),
            None => None,
        };
        let r2 = match raw.r2 {
            Some(v) if !(0.0..=1.0).contains(v.get_ref()) => {
                return Err(err(
                    Some(v.span()),
                    "r2",
                    format!("{}: expected 0 <= r2 <= 1", v.get_ref()),
                ));
            }
            Some(v) => Some(v.into_inner()),
            None => None,
        };
        Ok(Self {
            module_id,
            serial,
            firmware,
            gear_ratio,
            dead_band_a: db,
            slope_nm_per_a: k,
            r2,
            source: match (raw.source, raw.module) {
                (Some(s), Some(m)) => Some(format!("{s} (module {m})")),
                (s, None) => s,
                (None, Some(m)) => Some(format!("module {m}")),
            },
        })
    }

    /// Reads a map file.
    ///
    /// # Errors
    /// [`MapFileError`]: unreadable, or as [`CurrentTorqueMapFile::from_toml`].
    pub fn load(path: &Path) -> Result<Self, MapFileError> {
        // A map file is a few lines; the project's bounded reader refuses anything huge.
        let text =
            fmc_math::files::read_to_string_bounded(path, 64 * 1024).map_err(|e| MapFileError {
                path: path.to_path_buf(),
                line: None,
                key: String::new(),
                message: e.to_string(),
            })?;
        Self::from_toml(&text, path)
    }

    /// The file's text (what [`CurrentTorqueMapFile::write_atomic`] writes).
    pub fn to_toml(&self) -> String {
        let mut s = String::from(
            "# Current-torque map (SI: A, N*m/A), fitted by the procedure of thesis section \
             3.1.1.1.\n# tau = slope_Nm_per_A * sgn(i) * max(|i| - dead_band_A, 0)\n",
        );
        if let Some(id) = self.module_id {
            s.push_str(&format!("module_id = {id}\n"));
        }
        if let Some(n) = self.serial {
            s.push_str(&format!("serial = {n}\n"));
        }
        if let Some(v) = self.firmware {
            s.push_str(&format!("firmware = \"{v:04x}\"\n"));
        }
        if let Some(g) = self.gear_ratio {
            s.push_str(&format!("gear_ratio = {g:?}\n"));
        }
        s.push_str(&format!("dead_band_A = {:?}\n", self.dead_band_a));
        s.push_str(&format!("slope_Nm_per_A = {:?}\n", self.slope_nm_per_a));
        if let Some(r2) = self.r2 {
            s.push_str(&format!("r2 = {r2:?}\n"));
        }
        if let Some(src) = &self.source {
            s.push_str(&format!("source = {}\n", toml::Value::String(src.clone())));
        }
        s
    }

    /// Writes the file atomically: a temporary file next to it, then a rename.
    ///
    /// # Errors
    /// [`MapFileError`] for a file that cannot be written.
    pub fn write_atomic(&self, path: &Path) -> Result<(), MapFileError> {
        let io = |p: &Path, e: std::io::Error| MapFileError {
            path: p.to_path_buf(),
            line: None,
            key: String::new(),
            message: e.to_string(),
        };
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        std::fs::write(&tmp, self.to_toml()).map_err(|e| io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| io(path, e))
    }

    /// Whether the map may be used for the module `info` describes: refused if the file
    /// records another serial number (the map was measured on another module).
    ///
    /// # Errors
    /// A message naming both serial numbers.
    pub fn check_module(&self, info: &ModuleInfo) -> Result<(), String> {
        match self.serial {
            Some(s) if s != info.serial => Err(format!(
                "the map was measured on the module with serial {s}, but {} reports serial {}",
                info.id, info.serial
            )),
            _ => Ok(()),
        }
    }
}

/// A map file for the module at one address (a cell file's `[arm] torque_maps`, a CLI's
/// `--torque-map ID=FILE`).
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleTorqueMap {
    /// The module's address.
    pub id: ModuleId,
    /// The map.
    pub file: CurrentTorqueMapFile,
    /// Where it was read from (for messages).
    pub path: PathBuf,
}

/// Why a `[ID=]FILE` map spec ([`ModuleTorqueMap::from_specs`]) cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MapSpecError {
    /// Digits before `=` that are no module address.
    #[error("{0}: expected ID 1..31 before `=`")]
    BadId(String),
    /// No address: neither `ID=`, nor the file's `module_id`, nor a default.
    #[error("{0}: the file records no module id")]
    NoModuleId(String),
    /// The address is outside 1..=31.
    #[error("{spec}: {source}")]
    BadModule {
        /// The spec.
        spec: String,
        /// Why.
        #[source]
        source: CodecError,
    },
    /// Two maps for one module.
    #[error("two maps for module {0}")]
    Duplicate(u8),
    /// The file cannot be read or used for the module.
    #[error(transparent)]
    File(#[from] MapFileError),
}

impl ModuleTorqueMap {
    /// Reads the maps `specs` name, each `ID=FILE` for module ID or `FILE` for the
    /// module the file records (its `module_id`), else `default_id`; at most one map per
    /// module.
    ///
    /// # Errors
    /// [`MapSpecError`]: a bad or missing address, a file that cannot be read (or
    /// measured on another address), two maps for one module.
    pub fn from_specs(specs: &[String], default_id: Option<u8>) -> Result<Vec<Self>, MapSpecError> {
        let mut maps: Vec<ModuleTorqueMap> = Vec::new();
        for v in specs {
            let (given, path) = match v.split_once('=') {
                Some((n, f)) if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) => {
                    let n: u8 = n.parse().map_err(|_| MapSpecError::BadId(v.clone()))?;
                    (Some(n), PathBuf::from(f))
                }
                _ => (None, PathBuf::from(v)),
            };
            let file = CurrentTorqueMapFile::load(&path)?;
            let n = given
                .or(file.module_id)
                .or(default_id)
                .ok_or_else(|| MapSpecError::NoModuleId(v.clone()))?;
            let module = ModuleId::new(n).map_err(|source| MapSpecError::BadModule {
                spec: v.clone(),
                source,
            })?;
            let m = ModuleTorqueMap::load(module, &path)?;
            if maps.iter().any(|o| o.id == m.id) {
                return Err(MapSpecError::Duplicate(n));
            }
            maps.push(m);
        }
        Ok(maps)
    }

    /// Reads the map file at `path` for the module at `id`.
    ///
    /// # Errors
    /// [`MapFileError`] as [`CurrentTorqueMapFile::load`], or naming `module_id` if the
    /// file records another address.
    pub fn load(id: ModuleId, path: &Path) -> Result<Self, MapFileError> {
        let file = CurrentTorqueMapFile::load(path)?;
        if let Some(m) = file.module_id
            && m != id.get()
        {
            return Err(MapFileError {
                path: path.to_path_buf(),
                line: None,
                key: "module_id".into(),
                message: format!(
                    "the map was measured on module {m}, but it is given for module {}",
                    id.get()
                ),
            });
        }
        Ok(Self {
            id,
            file,
            path: path.to_path_buf(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, module_id: Option<u8>) -> String {
        let id = module_id.map_or(String::new(), |n| format!("module_id = {n}\n"));
        let p = dir.join(name);
        let text = format!("{id}dead_band_A = 0.5\nslope_Nm_per_A = 4.0\n");
        std::fs::write(&p, text).unwrap_or_else(|e| unreachable!("{e}"));
        p.to_string_lossy().into_owned()
    }

    #[test]
    fn map_specs_take_the_address_given_recorded_or_defaulted_once_each() {
        let dir = std::env::temp_dir().join(format!("fmc-map-specs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let (with3, bare) = (write(&dir, "a.toml", Some(3)), write(&dir, "b.toml", None));
        let maps = ModuleTorqueMap::from_specs(&[with3.clone(), format!("4={bare}")], None)
            .unwrap_or_else(|e| panic!("{e}"));
        let ids: Vec<u8> = maps.iter().map(|m| m.id.get()).collect();
        assert_eq!(ids, [3, 4]);
        let defaulted = ModuleTorqueMap::from_specs(std::slice::from_ref(&bare), Some(5));
        assert_eq!(defaulted.map(|m| m[0].id.get()), Ok(5));
        let err = |specs: &[String]| ModuleTorqueMap::from_specs(specs, None).err();
        assert_eq!(
            err(std::slice::from_ref(&bare)),
            Some(MapSpecError::NoModuleId(bare.clone()))
        );
        assert_eq!(
            err(&[format!("999={bare}")]),
            Some(MapSpecError::BadId(format!("999={bare}")))
        );
        assert!(matches!(
            err(&[format!("40={bare}")]),
            Some(MapSpecError::BadModule { .. })
        ));
        assert_eq!(
            err(&[with3.clone(), format!("3={bare}")]),
            Some(MapSpecError::Duplicate(3))
        );
        assert!(matches!(
            err(&[format!("4={with3}")]),
            Some(MapSpecError::File(_))
        ));
        std::fs::remove_dir_all(&dir).ok();
    }
}
