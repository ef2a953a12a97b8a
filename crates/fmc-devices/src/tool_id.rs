//! Identification of a tool's mass and centre of mass and of the sensor's offset from
//! static readings at several orientations (thesis section 3.1.2.2's tool-weight bias
//! made orientation-independent; the least-squares method of Kubus, Kröger and Wahl).

use std::fmt;
use std::path::{Path, PathBuf};

use fmc_math::dense::least_squares;
use fmc_math::nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use fmc_math::{LinalgError, Pose, Wrench};
use serde::ser::{Serialize, SerializeMap, Serializer};
use thiserror::Error;

use crate::error::{Error, ErrorKind};
use crate::processor::ToolLoad;

/// One static reading: the sensor's orientation in the base and the mean raw wrench it
/// read there (sensor frame, SI, unbiased).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolObservation {
    /// Orientation of the sensor frame in the base, `R_Sᴮ = R_Tᴮ R_Sᵀ`.
    pub sensor_orientation: Rotation3<f64>,
    /// The mean reading, sensor frame.
    pub wrench: Wrench,
}

/// The identified tool and sensor offset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolIdentification {
    /// The tool's mass and centre of mass (sensor frame).
    pub load: ToolLoad,
    /// The sensor's offset: what it reads with no load (set it as the pipeline's bias
    /// together with [`ToolIdentification::load`]).
    pub offset: Wrench,
    /// Root-mean-square residual per axis (N, N·m): the misfit of the model, which should
    /// be at the level of the averaged sensor noise.
    pub residual_rms: Wrench,
    /// Number of observations used.
    pub observations: usize,
    /// Number of distinct orientations among them.
    pub distinct_orientations: usize,
}

impl fmt::Display for ToolIdentification {
    /// The tool, the offset and the residual, one quantity a line (sensor frame).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (c, f0, t0) = (self.load.com, self.offset.force, self.offset.torque);
        let (rf, rt) = (self.residual_rms.force, self.residual_rms.torque);
        writeln!(f, "mass            {:.5} kg", self.load.mass)?;
        let com = format!("[{:.5} {:.5} {:.5}] m (sensor frame)", c.x, c.y, c.z);
        writeln!(f, "centre of mass  {com}")?;
        writeln!(f, "offset force    [{:.4} {:.4} {:.4}] N", f0.x, f0.y, f0.z)?;
        writeln!(
            f,
            "offset torque   [{:.5} {:.5} {:.5}] N·m",
            t0.x, t0.y, t0.z
        )?;
        writeln!(
            f,
            "residual rms    [{:.4} {:.4} {:.4}] N  [{:.5} {:.5} {:.5}] N·m",
            rf.x, rf.y, rf.z, rt.x, rt.y, rt.z
        )?;
        writeln!(
            f,
            "observations    {} ({} distinct orientations)",
            self.observations, self.distinct_orientations
        )
    }
}

impl Serialize for ToolIdentification {
    /// `mass_kg`, `com_m`, `offset_force_N`, `offset_torque_Nm`, `residual_rms_force_N`,
    /// `residual_rms_torque_Nm` (vectors as `[x, y, z]`), `observations`,
    /// `distinct_orientations`.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let xyz = |v: &Vector3<f64>| [v.x, v.y, v.z];
        let mut m = s.serialize_map(Some(8))?;
        m.serialize_entry("mass_kg", &self.load.mass)?;
        m.serialize_entry("com_m", &xyz(&self.load.com))?;
        m.serialize_entry("offset_force_N", &xyz(&self.offset.force))?;
        m.serialize_entry("offset_torque_Nm", &xyz(&self.offset.torque))?;
        m.serialize_entry("residual_rms_force_N", &xyz(&self.residual_rms.force))?;
        m.serialize_entry("residual_rms_torque_Nm", &xyz(&self.residual_rms.torque))?;
        m.serialize_entry("observations", &self.observations)?;
        m.serialize_entry("distinct_orientations", &self.distinct_orientations)?;
        m.end()
    }
}

/// The sensor's orientation in the base from its fixed X-Y-Z angles `[rx, ry, rz]`,
/// degrees (the angles of an observations file and of `--orientation`).
pub fn sensor_orientation_deg(rx_ry_rz_deg: [f64; 3]) -> Rotation3<f64> {
    let [rx, ry, rz] = rx_ry_rz_deg.map(f64::to_radians);
    Pose::from_fixed_angles(0.0, 0.0, 0.0, rx, ry, rz).rotation
}

/// The largest observations file [`read_tool_observations`] reads: 1 MiB (a calibration
/// has tens of lines).
pub const OBSERVATIONS_MAX_BYTES: u64 = 1024 * 1024;

/// Why an observations file could not be read; a line's error names the file and the
/// line (from 1) as `FILE:LINE:`.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ObservationsError {
    /// The file could not be read (or is larger than [`OBSERVATIONS_MAX_BYTES`], or not
    /// UTF-8).
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What failed.
        #[source]
        source: std::io::Error,
    },
    /// An entry of a line is not a number, or not finite.
    #[error("{}:{line}: entry {entry} (`{text}`) is {}", path.display(), if *.not_a_number { "not a number" } else { "not finite" })]
    Entry {
        /// The file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// The entry, from 1.
        entry: usize,
        /// Its text.
        text: String,
        /// `true`: not a number; `false`: a number, but not finite.
        not_a_number: bool,
    },
    /// A line without its nine values.
    #[error("{}:{line}: expected 9 values (rx,ry,rz,fx,fy,fz,tx,ty,tz), got {got}", path.display())]
    Count {
        /// The file.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// Values found.
        got: usize,
    },
}

/// Reads the observations of a tool identification from a file: per line
/// `rx,ry,rz,fx,fy,fz,tx,ty,tz`, the sensor's fixed X-Y-Z angles in the base (degrees,
/// [`sensor_orientation_deg`]) and the mean reading (N, N·m); `#` starts a comment and
/// blank lines are skipped.
///
/// # Errors
/// [`ObservationsError`] naming the file, and for a bad line the line and the entry.
pub fn read_tool_observations(path: &Path) -> Result<Vec<ToolObservation>, ObservationsError> {
    let text = fmc_math::files::read_to_string_bounded(path, OBSERVATIONS_MAX_BYTES).map_err(
        |source| ObservationsError::Read {
            path: path.to_path_buf(),
            source,
        },
    )?;
    let mut obs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut v = Vec::with_capacity(9);
        for (k, part) in line.split(',').map(str::trim).enumerate() {
            match part.parse::<f64>() {
                Ok(x) if x.is_finite() => v.push(x),
                parsed => {
                    return Err(ObservationsError::Entry {
                        path: path.to_path_buf(),
                        line: i + 1,
                        entry: k + 1,
                        text: part.to_string(),
                        not_a_number: parsed.is_err(),
                    });
                }
            }
        }
        let [rx, ry, rz, fx, fy, fz, tx, ty, tz] = v[..] else {
            return Err(ObservationsError::Count {
                path: path.to_path_buf(),
                line: i + 1,
                got: v.len(),
            });
        };
        obs.push(ToolObservation {
            sensor_orientation: sensor_orientation_deg([rx, ry, rz]),
            wrench: Wrench::new(Vector3::new(fx, fy, fz), Vector3::new(tx, ty, tz)),
        });
    }
    Ok(obs)
}

/// Why identification failed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum IdentificationError {
    /// Fewer than three distinct orientations (gravity directions in the sensor frame more
    /// than [`MIN_ORIENTATION_ANGLE_DEG`] apart).
    #[error("{distinct} distinct orientation(s); at least 3 are needed")]
    TooFewOrientations {
        /// Distinct orientations found.
        distinct: usize,
    },
    /// An observation holds NaN or an infinity.
    #[error("observation {} is not finite (counted from 1)", .index + 1)]
    NotFinite {
        /// Index of the observation.
        index: usize,
    },
    /// The gravity vector is zero or not finite.
    #[error("gravity must be finite and non-zero")]
    Gravity,
    /// The least-squares problem is singular (e.g. all orientations about one axis).
    #[error("least squares: {0}")]
    Solve(#[from] LinalgError),
    /// The identified mass is not positive, so no centre of mass exists.
    #[error("identified mass {mass} kg is not positive: no tool, or inconsistent data")]
    NoMass {
        /// The mass found.
        mass: f64,
    },
}

impl Error for IdentificationError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::InvalidCommand
    }
}

/// Two orientations count as distinct when the gravity directions they give in the sensor
/// frame are at least this far apart, degrees.
pub const MIN_ORIENTATION_ANGLE_DEG: f64 = 10.0;

/// Identifies the tool's mass `m`, centre of mass `c` (sensor frame) and the sensor's
/// offset `[f₀; τ₀]` from static readings at three or more distinct orientations.
///
/// With `g_i = R_iᵀ g` the gravity vector in the sensor frame at observation `i`, a
/// static tool reads `f_i = f₀ + m g_i` and `τ_i = τ₀ + c × (m g_i) = τ₀ − [g_i]× (m c)`.
/// Both are linear in the ten unknowns `[f₀, m, τ₀, m c]`; stacking six rows per
/// observation gives an overdetermined system solved by least squares
/// ([`fmc_math::dense::least_squares`]), and `c = (m c)/m`.
///
/// ```
/// use fmc_devices::{identify_tool, ToolLoad, ToolObservation};
/// use fmc_math::{Pose, Wrench};
/// use fmc_math::nalgebra::Vector3;
///
/// let g = Vector3::new(0.0, 0.0, -9.81);
/// let tool = ToolLoad::new(1.5, Vector3::new(0.01, -0.02, 0.08))?;
/// let offset = Wrench::new(Vector3::new(0.3, -0.1, 2.0), Vector3::new(0.01, 0.02, 0.0));
/// let obs: Vec<ToolObservation> = [(0.0, 0.0), (1.2, 0.0), (0.0, 1.5), (2.5, 0.7)]
///     .iter()
///     .map(|&(rx, ry)| {
///         let r = Pose::from_fixed_angles(0.0, 0.0, 0.0, rx, ry, 0.0).rotation;
///         ToolObservation { sensor_orientation: r, wrench: offset + tool.gravity_wrench(&r, &g) }
///     })
///     .collect();
/// let id = identify_tool(&obs, &g)?;
/// assert!((id.load.mass - 1.5).abs() < 1e-9);
/// assert!((id.load.com - tool.com).norm() < 1e-9);
/// assert!((id.offset.force - offset.force).norm() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`IdentificationError`]: too few distinct orientations, non-finite data, a singular
/// system, or a non-positive mass.
pub fn identify_tool(
    observations: &[ToolObservation],
    gravity: &Vector3<f64>,
) -> Result<ToolIdentification, IdentificationError> {
    if !gravity.iter().all(|x| x.is_finite()) || gravity.norm() == 0.0 {
        return Err(IdentificationError::Gravity);
    }
    for (index, o) in observations.iter().enumerate() {
        let finite_r = o.sensor_orientation.matrix().iter().all(|x| x.is_finite());
        if !finite_r || !o.wrench.is_finite() {
            return Err(IdentificationError::NotFinite { index });
        }
    }
    let dirs: Vec<Vector3<f64>> = observations
        .iter()
        .map(|o| {
            o.sensor_orientation
                .inverse_transform_vector(gravity)
                .normalize()
        })
        .collect();
    let distinct = count_distinct(&dirs);
    if distinct < 3 {
        return Err(IdentificationError::TooFewOrientations { distinct });
    }
    let n = observations.len();
    let mut a = DMatrix::<f64>::zeros(6 * n, 10);
    let mut b = DVector::<f64>::zeros(6 * n);
    for (i, o) in observations.iter().enumerate() {
        let g = o.sensor_orientation.inverse_transform_vector(gravity);
        let r = 6 * i;
        for k in 0..3 {
            // f = f0 + m g
            a[(r + k, k)] = 1.0;
            a[(r + k, 3)] = g[k];
            // τ = τ0 − [g]× (m c)
            a[(r + 3 + k, 4 + k)] = 1.0;
        }
        let s = fmc_math::skew(&g);
        for k in 0..3 {
            for j in 0..3 {
                a[(r + 3 + k, 7 + j)] = -s[(k, j)];
            }
        }
        let w = o.wrench.to_vector();
        for k in 0..6 {
            b[r + k] = w[k];
        }
    }
    let x = least_squares(&a, &b)?;
    let mass = x[3];
    if mass.is_nan() || mass <= 0.0 {
        return Err(IdentificationError::NoMass { mass });
    }
    let mc = Vector3::new(x[7], x[8], x[9]);
    let offset = Wrench::new(
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[4], x[5], x[6]),
    );
    let residual = &a * &x - &b;
    let mut rms = [0.0f64; 6];
    for (i, r) in residual.iter().enumerate() {
        rms[i % 6] += r * r;
    }
    let rms = rms.map(|s| (s / n as f64).sqrt());
    Ok(ToolIdentification {
        load: ToolLoad {
            mass,
            com: mc / mass,
        },
        offset,
        residual_rms: Wrench::new(
            Vector3::new(rms[0], rms[1], rms[2]),
            Vector3::new(rms[3], rms[4], rms[5]),
        ),
        observations: n,
        distinct_orientations: distinct,
    })
}

/// Number of directions at least [`MIN_ORIENTATION_ANGLE_DEG`] from every earlier
/// distinct one.
fn count_distinct(dirs: &[Vector3<f64>]) -> usize {
    let cos_min = MIN_ORIENTATION_ANGLE_DEG.to_radians().cos();
    let mut reps: Vec<Vector3<f64>> = Vec::new();
    for d in dirs {
        if reps.iter().all(|r| r.dot(d) < cos_min) {
            reps.push(*d);
        }
    }
    reps.len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmc_math::Pose;

    fn obs(rx: f64, ry: f64, tool: &ToolLoad, g: &Vector3<f64>) -> ToolObservation {
        let r = Pose::from_fixed_angles(0.0, 0.0, 0.0, rx, ry, 0.3).rotation;
        ToolObservation {
            sensor_orientation: r,
            wrench: tool.gravity_wrench(&r, g),
        }
    }

    #[test]
    fn needs_three_distinct_orientations() {
        let g = Vector3::new(0.0, 0.0, -9.81);
        let tool = ToolLoad::new(1.0, Vector3::new(0.0, 0.0, 0.05)).unwrap();
        let two = [
            obs(0.0, 0.0, &tool, &g),
            obs(1.0, 0.0, &tool, &g),
            obs(0.01, 0.0, &tool, &g),
        ];
        assert_eq!(
            identify_tool(&two, &g),
            Err(IdentificationError::TooFewOrientations { distinct: 2 })
        );
        let three = [
            obs(0.0, 0.0, &tool, &g),
            obs(1.0, 0.0, &tool, &g),
            obs(0.0, 1.0, &tool, &g),
        ];
        let id = identify_tool(&three, &g).unwrap();
        assert!((id.load.mass - 1.0).abs() < 1e-9);
        assert!(id.residual_rms.to_vector().norm() < 1e-9);
        assert_eq!(id.distinct_orientations, 3);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let g = Vector3::new(0.0, 0.0, -9.81);
        let tool = ToolLoad::new(1.0, Vector3::zeros()).unwrap();
        let mut o = [
            obs(0.0, 0.0, &tool, &g),
            obs(1.0, 0.0, &tool, &g),
            obs(0.0, 1.0, &tool, &g),
        ];
        assert_eq!(
            identify_tool(&o, &Vector3::zeros()),
            Err(IdentificationError::Gravity)
        );
        o[1].wrench.force.x = f64::NAN;
        assert_eq!(
            identify_tool(&o, &g),
            Err(IdentificationError::NotFinite { index: 1 })
        );
        // No tool at all: mass 0 is not a tool.
        let none = ToolLoad::new(0.0, Vector3::zeros()).unwrap();
        let o = [
            obs(0.0, 0.0, &none, &g),
            obs(1.0, 0.0, &none, &g),
            obs(0.0, 1.0, &none, &g),
        ];
        assert!(matches!(
            identify_tool(&o, &g),
            Err(IdentificationError::NoMass { .. })
        ));
    }

    fn write(tag: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!("fmc-tool-obs-{tag}-{}.csv", std::process::id()));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn an_observations_file_reads_and_its_errors_name_the_line() {
        let g = Vector3::new(0.0, 0.0, -9.80665);
        let tool = ToolLoad::new(0.75, Vector3::new(0.01, 0.0, 0.05)).unwrap();
        let mut text = String::from("# rx,ry,rz, fx,fy,fz, tx,ty,tz\n\n");
        for (rx, ry) in [(0.0, 0.0), (90.0, 0.0), (0.0, 90.0), (45.0, 45.0)] {
            let r = sensor_orientation_deg([rx, ry, 0.0]);
            let w = tool.gravity_wrench(&r, &g);
            let (f, t) = (w.force, w.torque);
            text.push_str(&format!(
                "{rx},{ry},0, {},{},{}, {},{},{} # pose\n",
                f.x, f.y, f.z, t.x, t.y, t.z
            ));
        }
        let p = write("good", &text);
        let obs = read_tool_observations(&p).unwrap();
        assert_eq!(obs.len(), 4);
        let id = identify_tool(&obs, &g).unwrap();
        assert!((id.load.mass - 0.75).abs() < 1e-9);
        let shown = id.to_string();
        assert!(shown.starts_with("mass            0.75000 kg\n"), "{shown}");
        assert!(
            shown.ends_with("observations    4 (4 distinct orientations)\n"),
            "{shown}"
        );
        let v = serde_json::to_value(id).unwrap();
        assert_eq!(v["com_m"].as_array().map(Vec::len), Some(3));
        assert_eq!(v["distinct_orientations"], 4);

        let bad = write("nan", "0,0,0,1,2,3,4,5,6\n0,0,0,1,x,3,4,5,6\n");
        let e = read_tool_observations(&bad).unwrap_err().to_string();
        assert_eq!(
            e,
            format!("{}:2: entry 5 (`x`) is not a number", bad.display())
        );
        let inf = write("inf", "0,0,0,1,inf,3,4,5,6\n");
        let e = read_tool_observations(&inf).unwrap_err().to_string();
        assert!(e.ends_with(":1: entry 5 (`inf`) is not finite"), "{e}");
        let short = write("short", "# c\n0,0,0,1,2,3\n");
        let e = read_tool_observations(&short).unwrap_err().to_string();
        assert!(
            e.ends_with(":2: expected 9 values (rx,ry,rz,fx,fy,fz,tx,ty,tz), got 6"),
            "{e}"
        );
        let missing = std::path::Path::new("/nonexistent/obs.csv");
        assert!(matches!(
            read_tool_observations(missing),
            Err(ObservationsError::Read { .. })
        ));
        for p in [p, bad, inf, short] {
            std::fs::remove_file(p).ok();
        }
    }
}
