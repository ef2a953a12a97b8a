//! The preallocated workspace of the dynamics algorithms.

use fmc_kinematics::{Chain, ChainData, Hessian};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6xX, Vector3};

use crate::rnea::LinkMotion;

/// Workspace of the dynamics algorithms for one [`Chain`]: the kinematic workspace plus
/// every buffer RNEA, CRBA, forward dynamics and the influence-coefficient form need. Sized
/// once by [`DynamicsData::new`]; no algorithm allocates after that.
///
/// Memory: [`DynamicsData::new`] grows as N² (the mass matrix, the g-functions of every
/// link: about 0.5 MB at [`fmc_model::MAX_JOINTS`] = 64 joints) and serves RNEA, CRBA,
/// forward dynamics, energies and the effective inertia `I*`. The h-functions of every
/// link and the inertia power array `P*` grow as N³ (6N³ + N³ numbers: 13 MB at 64
/// joints, 380 MB at 200) and are built only when asked for, by
/// [`DynamicsData::with_influence_coefficients`]; [`crate::inertia_power`],
/// [`crate::coriolis_matrix`] and [`crate::gkic_torque`] need them.
///
/// Vectors and matrices are in the base frame and SI units; per-body arrays are indexed
/// by body `1..=N` at `[body − 1]`.
#[derive(Debug, Clone)]
pub struct DynamicsData {
    pub(crate) n: usize,
    /// Kinematic workspace (frames, axes, Jacobians).
    pub kinematics: ChainData,
    // RNEA, per body (index body − 1), base frame.
    pub(crate) motion: Vec<LinkMotion>,
    pub(crate) force: Vec<Vector3<f64>>,
    pub(crate) moment: Vec<Vector3<f64>>,
    pub(crate) com_world: Vec<Vector3<f64>>,
    pub(crate) inertia_world: Vec<Matrix3<f64>>,
    /// Joint torques (forces) of the last inverse dynamics, N·m or N.
    pub(crate) tau: DVector<f64>,
    /// Gravity torques of the last [`crate::gravity_torques`].
    pub(crate) gravity: DVector<f64>,
    /// Velocity-product torques `C(q, q̇) q̇` of the last [`crate::coriolis_centrifugal`].
    pub(crate) coriolis: DVector<f64>,
    /// Joint-space mass matrix of the last [`crate::mass_matrix`].
    pub(crate) mass: DMatrix<f64>,
    /// Cholesky factor workspace of forward dynamics.
    pub(crate) chol: DMatrix<f64>,
    /// Joint accelerations of the last forward dynamics.
    pub(crate) qdd: DVector<f64>,
    pub(crate) zeros: DVector<f64>,
    // CRBA composite bodies (mass, first moment, rotational inertia about the base origin).
    pub(crate) comp_mass: Vec<f64>,
    pub(crate) comp_h: Vec<Vector3<f64>>,
    pub(crate) comp_inertia: Vec<Matrix3<f64>>,
    // Influence-coefficient form.
    pub(crate) g_com: Vec<Matrix6xX<f64>>,
    pub(crate) h_com: Vec<Hessian>,
    pub(crate) g_scratch: Matrix6xX<f64>,
    pub(crate) effective_inertia: DMatrix<f64>,
    pub(crate) power: Vec<f64>,
    pub(crate) coriolis_matrix: DMatrix<f64>,
    pub(crate) gdot: Matrix6xX<f64>,
}

impl DynamicsData {
    /// A workspace sized for `chain`, without the N³ influence-coefficient arrays (see
    /// [`DynamicsData::with_influence_coefficients`]).
    pub fn new(chain: &Chain) -> DynamicsData {
        Self::sized(chain, false)
    }

    /// A workspace sized for `chain` with the N³ arrays of the influence-coefficient
    /// form too: the h-functions of every link's centre of mass and the inertia power
    /// array `P*`, which [`crate::inertia_power`], [`crate::coriolis_matrix`] and
    /// [`crate::gkic_torque`] fill.
    ///
    /// ```
    /// use fmc_dynamics::{DynamicsData, inertia_power};
    /// let model = fmc_model::load(std::path::Path::new("../../fixtures/robots/powercube.toml"))?;
    /// let chain = fmc_kinematics::Chain::from_model(&model);
    /// assert!(!DynamicsData::new(&chain).has_influence_coefficients());
    /// let mut data = DynamicsData::with_influence_coefficients(&chain);
    /// inertia_power(&chain, &mut data, &[0.1; 6]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_influence_coefficients(chain: &Chain) -> DynamicsData {
        Self::sized(chain, true)
    }

    /// The heap memory of this workspace's own buffers, bytes (the kinematic workspace,
    /// which grows as N², is not counted): about 6N² · 8 bytes plus, with
    /// [`DynamicsData::with_influence_coefficients`], 7N³ · 8 bytes.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let v3 = size_of::<Vector3<f64>>();
        let m3 = size_of::<Matrix3<f64>>();
        let f = size_of::<f64>();
        let per_body = [&self.force, &self.moment, &self.com_world, &self.comp_h]
            .iter()
            .map(|v| v.capacity() * v3)
            .sum::<usize>()
            + self.motion.capacity() * size_of::<LinkMotion>()
            + (self.inertia_world.capacity() + self.comp_inertia.capacity()) * m3
            + self.comp_mass.capacity() * f;
        let vectors = [
            &self.tau,
            &self.gravity,
            &self.coriolis,
            &self.qdd,
            &self.zeros,
        ]
        .iter()
        .map(|v| v.len() * f)
        .sum::<usize>();
        let matrices = [
            &self.mass,
            &self.chol,
            &self.effective_inertia,
            &self.coriolis_matrix,
        ]
        .iter()
        .map(|m| m.len() * f)
        .sum::<usize>()
            + (self.g_com.iter().map(Matrix6xX::len).sum::<usize>()
                + self.g_scratch.len()
                + self.gdot.len())
                * f;
        let cubed = self
            .h_com
            .iter()
            .map(|h| h.dof() * h.dof() * size_of::<nalgebra::Vector6<f64>>())
            .sum::<usize>()
            + self.power.capacity() * f;
        per_body + vectors + matrices + cubed
    }

    /// Whether the N³ arrays of [`DynamicsData::with_influence_coefficients`] are there.
    pub fn has_influence_coefficients(&self) -> bool {
        self.power.len() == self.n * self.n * self.n
    }

    fn sized(chain: &Chain, influence: bool) -> DynamicsData {
        let n = chain.dof();
        let cubed = if influence { n } else { 0 };
        DynamicsData {
            n,
            kinematics: ChainData::new(chain),
            motion: vec![LinkMotion::default(); n],
            force: vec![Vector3::zeros(); n],
            moment: vec![Vector3::zeros(); n],
            com_world: vec![Vector3::zeros(); n],
            inertia_world: vec![Matrix3::zeros(); n],
            tau: DVector::zeros(n),
            gravity: DVector::zeros(n),
            coriolis: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            qdd: DVector::zeros(n),
            zeros: DVector::zeros(n),
            comp_mass: vec![0.0; n],
            comp_h: vec![Vector3::zeros(); n],
            comp_inertia: vec![Matrix3::zeros(); n],
            g_com: vec![Matrix6xX::zeros(n); n],
            h_com: (0..cubed).map(|_| Hessian::zeros(n)).collect(),
            g_scratch: Matrix6xX::zeros(n),
            effective_inertia: DMatrix::zeros(n, n),
            power: vec![0.0; cubed * n * n],
            coriolis_matrix: DMatrix::zeros(n, n),
            gdot: Matrix6xX::zeros(n),
        }
    }

    /// Number of joints this workspace is sized for.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Joint torques of the last inverse dynamics ([`crate::rnea`]).
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }

    /// The motion of every body (index body − 1) from the outward pass of the last
    /// inverse dynamics ([`crate::rnea`] and its variants; [`crate::outward_pass`]).
    pub fn link_motion(&self) -> &[LinkMotion] {
        &self.motion
    }

    /// The mass matrix of the last [`crate::mass_matrix`] (full, symmetric).
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass
    }

    /// Joint accelerations of the last [`crate::forward_dynamics`].
    pub fn qdd(&self) -> &DVector<f64> {
        &self.qdd
    }

    /// The effective inertia `I*` of the last [`crate::effective_inertia`] (eq. 2-13).
    pub fn effective_inertia(&self) -> &DMatrix<f64> {
        &self.effective_inertia
    }

    /// The inertia power array `P*` of the last [`crate::inertia_power`] (eq. 2-14):
    /// `P*[i][j][k]`, with `c_i = Σ_jk P*_ijk q̇_j q̇_k`.
    ///
    /// # Panics
    /// If an index is out of range, or the workspace was made without
    /// [`DynamicsData::with_influence_coefficients`].
    pub fn inertia_power(&self, i: usize, j: usize, k: usize) -> f64 {
        self.check_influence();
        let n = self.n;
        assert!(i < n && j < n && k < n, "P* index out of range");
        self.power[(i * n + j) * n + k]
    }

    /// The Coriolis matrix of the last [`crate::coriolis_matrix`].
    pub fn coriolis_matrix(&self) -> &DMatrix<f64> {
        &self.coriolis_matrix
    }

    #[track_caller]
    pub(crate) fn check_influence(&self) {
        assert!(
            self.has_influence_coefficients(),
            "the h-functions and P* need a workspace made by \
             DynamicsData::with_influence_coefficients (DynamicsData::new leaves out their \
             N^3 arrays)"
        );
    }

    #[track_caller]
    pub(crate) fn check(&self, chain: &Chain) {
        assert_eq!(
            self.n,
            chain.dof(),
            "DynamicsData was made for a chain with a different number of joints"
        );
    }
}
