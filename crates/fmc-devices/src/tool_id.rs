//! Identification of a tool's mass and centre of mass and of the sensor's offset from
//! static readings at several orientations (thesis section 3.1.2.2's tool-weight bias
//! made orientation-independent; the least-squares method of Kubus, Kröger and Wahl).

use fmc_math::dense::least_squares;
use fmc_math::nalgebra::{DMatrix, DVector, Rotation3, Vector3};
use fmc_math::{LinalgError, Wrench};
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
}
