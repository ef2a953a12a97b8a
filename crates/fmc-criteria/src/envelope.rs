//! Performance envelopes (section 5.5, eq. 5-32): the range of attainable outputs of a
//! system as point clouds and as region maps.
//!
//! Eq. 5-32 defines the envelope of criteria `f₁..fₙ` as their joint range over states,
//! controlled and uncontrolled inputs and parameters under constraints. Here:
//!
//! * [`PointCloud`] — a set of attainable (or demanded) operating points, each a
//!   `D`-vector of criterion values, with its per-criterion range (eq. 5-32 read
//!   literally), its 2-D convex hull and area;
//! * [`Region`] and [`Membership`] — the three nested regions of figure 5-12:
//!   conservative `C` (nominal operation), enhanced `E` (with the redundant resources and
//!   criteria-based decision making), reserve `R` (a worst-case surge), `C ⊂ E ⊂ R`;
//! * [`EnvelopeGrid`] — a torque–speed map of which region each operating point falls in,
//!   with region areas, boundaries and the share of a demanded trajectory that each region
//!   covers (figure 5-13 over figure 5-12).

use crate::error::{CriteriaError, all_finite};

/// A torque–speed operating point at an actuator output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OperatingPoint {
    /// Output speed, rad/s.
    pub speed: f64,
    /// Output torque, N·m.
    pub torque: f64,
}

/// The innermost region of figure 5-12 an operating point belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Region {
    /// `C`: attainable in nominal operation.
    Conservative,
    /// `E \ C`: attainable only with the redundant resources and decision making.
    Enhanced,
    /// `R \ E`: attainable only as a surge into the reserve.
    Reserve,
    /// Outside `R`.
    Unattainable,
}

impl Region {
    /// All attainable regions, innermost first.
    pub const ATTAINABLE: [Region; 3] = [Region::Conservative, Region::Enhanced, Region::Reserve];

    /// One-letter label: `C`, `E`, `R`, `-`.
    pub fn letter(self) -> char {
        match self {
            Region::Conservative => 'C',
            Region::Enhanced => 'E',
            Region::Reserve => 'R',
            Region::Unattainable => '-',
        }
    }
}

/// Membership of one operating point in each of the three regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Membership {
    /// In the conservative region `C`.
    pub conservative: bool,
    /// In the enhanced region `E`.
    pub enhanced: bool,
    /// In the reserve region `R`.
    pub reserve: bool,
}

impl Membership {
    /// The innermost region, after checking the nesting `C ⊂ E ⊂ R` at this point: a
    /// point in `C` but not in `E` (or in `E` but not in `R`) is an error that names the
    /// violated inclusion — it means the region definitions are inconsistent.
    pub fn region(self) -> Result<Region, CriteriaError> {
        if self.conservative && !self.enhanced {
            return Err(CriteriaError::InvalidParameter {
                name: "membership",
                reason: "a point in C is not in E: C ⊄ E",
            });
        }
        if self.enhanced && !self.reserve {
            return Err(CriteriaError::InvalidParameter {
                name: "membership",
                reason: "a point in E is not in R: E ⊄ R",
            });
        }
        Ok(if self.conservative {
            Region::Conservative
        } else if self.enhanced {
            Region::Enhanced
        } else if self.reserve {
            Region::Reserve
        } else {
            Region::Unattainable
        })
    }
}

/// A cloud of operating points, each the values of `D` criteria (eq. 5-32).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud<const D: usize> {
    points: Vec<[f64; D]>,
}

impl<const D: usize> PointCloud<D> {
    /// An empty cloud with room for `capacity` points.
    pub fn with_capacity(capacity: usize) -> Self {
        PointCloud {
            points: Vec::with_capacity(capacity),
        }
    }

    /// Adds a point; non-finite points are refused.
    pub fn push(&mut self, p: [f64; D]) -> Result<(), CriteriaError> {
        all_finite("operating point", p.iter())?;
        self.points.push(p);
        Ok(())
    }

    /// The points.
    pub fn points(&self) -> &[[f64; D]] {
        &self.points
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud is empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Eq. 5-32 read literally: the range `[min, max]` of each criterion over the cloud.
    pub fn range(&self) -> Result<[(f64, f64); D], CriteriaError> {
        if self.points.is_empty() {
            return Err(CriteriaError::Empty {
                what: "point cloud",
            });
        }
        let mut r = [(f64::INFINITY, f64::NEG_INFINITY); D];
        for p in &self.points {
            for k in 0..D {
                r[k].0 = r[k].0.min(p[k]);
                r[k].1 = r[k].1.max(p[k]);
            }
        }
        Ok(r)
    }
}

impl PointCloud<2> {
    /// The convex hull of a 2-D cloud (Andrew's monotone chain), counter-clockwise, without
    /// repeated points. Fewer than three distinct points give those points.
    pub fn convex_hull(&self) -> Vec<[f64; 2]> {
        let mut p = self.points.clone();
        p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        p.dedup();
        if p.len() < 3 {
            return p;
        }
        let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        };
        let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
        for &pt in &p {
            while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], pt) <= 0.0 {
                hull.pop();
            }
            hull.push(pt);
        }
        let lower = hull.len() + 1;
        for &pt in p.iter().rev().skip(1) {
            while hull.len() >= lower
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], pt) <= 0.0
            {
                hull.pop();
            }
            hull.push(pt);
        }
        hull.pop();
        hull
    }

    /// The area of the convex hull (shoelace formula).
    pub fn hull_area(&self) -> f64 {
        let h = self.convex_hull();
        if h.len() < 3 {
            return 0.0;
        }
        let mut a = 0.0;
        for i in 0..h.len() {
            let (p, q) = (h[i], h[(i + 1) % h.len()]);
            a += p[0] * q[1] - q[0] * p[1];
        }
        0.5 * a.abs()
    }
}

/// A regular torque–speed grid with the innermost region of every node.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeGrid {
    speed: (f64, f64),
    torque: (f64, f64),
    n_speed: usize,
    n_torque: usize,
    regions: Vec<Region>,
}

impl EnvelopeGrid {
    /// A grid over `speed.0..=speed.1` × `torque.0..=torque.1` with `n_speed × n_torque`
    /// nodes (each ≥ 2) and their regions in speed-major order (`regions[i * n_torque + j]`
    /// for speed node `i`, torque node `j`).
    pub fn new(
        speed: (f64, f64),
        torque: (f64, f64),
        n_speed: usize,
        n_torque: usize,
        regions: Vec<Region>,
    ) -> Result<EnvelopeGrid, CriteriaError> {
        all_finite("grid bounds", [speed.0, speed.1, torque.0, torque.1].iter())?;
        if n_speed < 2 || n_torque < 2 || speed.0 >= speed.1 || torque.0 >= torque.1 {
            return Err(CriteriaError::InvalidParameter {
                name: "grid",
                reason: "needs increasing bounds and at least two nodes per axis",
            });
        }
        if regions.len() != n_speed * n_torque {
            return Err(CriteriaError::DimensionMismatch {
                what: "one region per grid node is needed",
            });
        }
        Ok(EnvelopeGrid {
            speed,
            torque,
            n_speed,
            n_torque,
            regions,
        })
    }

    /// The operating point of node `k` in speed-major order (`k = i * n_torque + j`).
    pub fn node(
        speed: (f64, f64),
        torque: (f64, f64),
        n_speed: usize,
        n_torque: usize,
        k: usize,
    ) -> OperatingPoint {
        let (i, j) = (k / n_torque, k % n_torque);
        OperatingPoint {
            speed: speed.0 + (speed.1 - speed.0) * i as f64 / (n_speed - 1) as f64,
            torque: torque.0 + (torque.1 - torque.0) * j as f64 / (n_torque - 1) as f64,
        }
    }

    /// Speed bounds.
    pub fn speed_bounds(&self) -> (f64, f64) {
        self.speed
    }

    /// Torque bounds.
    pub fn torque_bounds(&self) -> (f64, f64) {
        self.torque
    }

    /// Nodes along (speed, torque).
    pub fn shape(&self) -> (usize, usize) {
        (self.n_speed, self.n_torque)
    }

    /// The region of every node, speed-major.
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    fn cell_area(&self) -> f64 {
        (self.speed.1 - self.speed.0) / (self.n_speed - 1) as f64 * (self.torque.1 - self.torque.0)
            / (self.n_torque - 1) as f64
    }

    /// The region of the node nearest to an operating point, `None` outside the grid.
    pub fn region_at(&self, p: OperatingPoint) -> Option<Region> {
        let fs = (p.speed - self.speed.0) / (self.speed.1 - self.speed.0);
        let ft = (p.torque - self.torque.0) / (self.torque.1 - self.torque.0);
        if !(0.0..=1.0).contains(&fs) || !(0.0..=1.0).contains(&ft) {
            return None;
        }
        let i = (fs * (self.n_speed - 1) as f64).round() as usize;
        let j = (ft * (self.n_torque - 1) as f64).round() as usize;
        self.regions.get(i * self.n_torque + j).copied()
    }

    /// The area (rad/s × N·m) of the cumulative region up to `region`: `|C|`, `|E|` (which
    /// contains C) or `|R|`, counted as grid cells.
    pub fn area(&self, region: Region) -> f64 {
        self.regions.iter().filter(|r| **r <= region).count() as f64 * self.cell_area()
    }

    /// For every speed node, the largest torque whose node lies in the cumulative region up
    /// to `region` (`None` where no node of that column does): the upper boundary of the
    /// torque–speed envelope.
    pub fn upper_boundary(&self, region: Region) -> Vec<(f64, Option<f64>)> {
        (0..self.n_speed)
            .map(|i| {
                let p0 = Self::node(
                    self.speed,
                    self.torque,
                    self.n_speed,
                    self.n_torque,
                    i * self.n_torque,
                );
                let top = (0..self.n_torque)
                    .rev()
                    .find(|j| self.regions[i * self.n_torque + j] <= region)
                    .map(|j| {
                        Self::node(
                            self.speed,
                            self.torque,
                            self.n_speed,
                            self.n_torque,
                            i * self.n_torque + j,
                        )
                        .torque
                    });
                (p0.speed, top)
            })
            .collect()
    }

    /// For every speed node, the smallest torque whose node lies in the cumulative region up
    /// to `region`: the lower (braking) boundary of the envelope.
    pub fn lower_boundary(&self, region: Region) -> Vec<(f64, Option<f64>)> {
        (0..self.n_speed)
            .map(|i| {
                let p0 = Self::node(
                    self.speed,
                    self.torque,
                    self.n_speed,
                    self.n_torque,
                    i * self.n_torque,
                );
                let bottom = (0..self.n_torque)
                    .find(|j| self.regions[i * self.n_torque + j] <= region)
                    .map(|j| {
                        Self::node(
                            self.speed,
                            self.torque,
                            self.n_speed,
                            self.n_torque,
                            i * self.n_torque + j,
                        )
                        .torque
                    });
                (p0.speed, bottom)
            })
            .collect()
    }

    /// The largest speed at which some node of the cumulative region up to `region` lies,
    /// or `None` when the region is empty.
    pub fn max_speed(&self, region: Region) -> Option<f64> {
        (0..self.n_speed)
            .rev()
            .find(|i| (0..self.n_torque).any(|j| self.regions[i * self.n_torque + j] <= region))
            .map(|i| {
                Self::node(
                    self.speed,
                    self.torque,
                    self.n_speed,
                    self.n_torque,
                    i * self.n_torque,
                )
                .speed
            })
    }

    /// The largest |torque| at zero speed in the cumulative region up to `region` (the stall
    /// torque of that region), or `None`.
    pub fn max_torque_at_rest(&self, region: Region) -> Option<f64> {
        (0..self.n_torque)
            .filter(|j| self.regions[*j] <= region)
            .map(|j| {
                Self::node(self.speed, self.torque, self.n_speed, self.n_torque, j)
                    .torque
                    .abs()
            })
            .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))))
    }

    /// The share of the given operating points that falls in each cumulative region
    /// (`[C, E, R]`) and outside the grid: how much of a demanded trajectory each level of
    /// capability covers.
    pub fn coverage(&self, points: &[OperatingPoint]) -> Result<([f64; 3], f64), CriteriaError> {
        if points.is_empty() {
            return Err(CriteriaError::Empty {
                what: "operating points",
            });
        }
        let mut c = [0usize; 3];
        let mut outside = 0usize;
        for p in points {
            match self.region_at(*p) {
                None => outside += 1,
                Some(r) => {
                    for (k, level) in Region::ATTAINABLE.iter().enumerate() {
                        if r <= *level {
                            c[k] += 1;
                        }
                    }
                }
            }
        }
        let n = points.len() as f64;
        Ok((c.map(|x| x as f64 / n), outside as f64 / n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn membership_enforces_nesting() {
        let m = |c, e, r| Membership {
            conservative: c,
            enhanced: e,
            reserve: r,
        };
        assert_eq!(m(true, true, true).region().unwrap(), Region::Conservative);
        assert_eq!(m(false, true, true).region().unwrap(), Region::Enhanced);
        assert_eq!(m(false, false, true).region().unwrap(), Region::Reserve);
        assert_eq!(
            m(false, false, false).region().unwrap(),
            Region::Unattainable
        );
        assert!(m(true, false, true).region().is_err());
        assert!(m(false, true, false).region().is_err());
    }

    #[test]
    fn hull_and_range_of_a_square_with_an_inner_point() {
        let mut c = PointCloud::with_capacity(5);
        for p in [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0], [1.0, 0.5]] {
            c.push(p).unwrap();
        }
        assert_eq!(c.convex_hull().len(), 4);
        assert!((c.hull_area() - 2.0).abs() < 1e-12);
        assert_eq!(c.range().unwrap(), [(0.0, 2.0), (0.0, 1.0)]);
        assert!(c.push([f64::NAN, 0.0]).is_err());
        assert!(PointCloud::<2>::default().range().is_err());
    }

    #[test]
    fn grid_areas_boundaries_and_coverage() {
        // Region by torque: |τ| ≤ 1 C, ≤ 2 E, ≤ 3 R (independent of speed).
        let (s, t, ns, nt) = ((0.0, 1.0), (-4.0, 4.0), 3, 9);
        let regions: Vec<Region> = (0..ns * nt)
            .map(|k| {
                let p = EnvelopeGrid::node(s, t, ns, nt, k);
                let m = Membership {
                    conservative: p.torque.abs() <= 1.0,
                    enhanced: p.torque.abs() <= 2.0,
                    reserve: p.torque.abs() <= 3.0,
                };
                m.region().unwrap()
            })
            .collect();
        let g = EnvelopeGrid::new(s, t, ns, nt, regions).unwrap();
        assert!(g.area(Region::Conservative) < g.area(Region::Enhanced));
        assert!(g.area(Region::Enhanced) < g.area(Region::Reserve));
        let ub = g.upper_boundary(Region::Enhanced);
        assert!(ub.iter().all(|(_, t)| *t == Some(2.0)));
        let lb = g.lower_boundary(Region::Conservative);
        assert!(lb.iter().all(|(_, t)| *t == Some(-1.0)));
        assert_eq!(g.max_speed(Region::Reserve), Some(1.0));
        assert_eq!(g.max_torque_at_rest(Region::Reserve), Some(3.0));
        let pts = [
            OperatingPoint {
                speed: 0.5,
                torque: 0.5,
            },
            OperatingPoint {
                speed: 0.5,
                torque: 2.5,
            },
            OperatingPoint {
                speed: 5.0,
                torque: 0.0,
            },
            OperatingPoint {
                speed: 0.5,
                torque: 3.9,
            },
        ];
        let (cov, out) = g.coverage(&pts).unwrap();
        assert_eq!(cov, [0.25, 0.25, 0.5]);
        assert_eq!(out, 0.25);
        assert!(EnvelopeGrid::new(s, t, 1, nt, vec![]).is_err());
    }
}
