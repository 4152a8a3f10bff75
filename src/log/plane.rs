//! The working plane of a 3-D recording: which two coordinates the planar
//! models see.
//!
//! - `xy`, `yz`, `xz`: two of the recording's axes, unchanged (a scene file
//!   is then in the same coordinates).
//! - `fit`: the least-squares plane of the positions, the plane through
//!   their centroid whose normal is the eigenvector of the smallest
//!   eigenvalue of their 3×3 covariance (total least squares; Pearson 1901).
//!   In-plane axes: `u` is the recording's x axis projected onto the plane
//!   (its y axis when x is within 10° of the normal), `v = n × u`, with `n`
//!   turned so that `u, v, n` is right-handed and `n`'s largest component
//!   is positive. Coordinates are `(p·u, p·v)`: for a recording that lies
//!   nearly in x–y they are nearly x and y. The fit reports its normal and
//!   the RMS distance of the positions from the plane.

use serde::Serialize;

/// Which plane a 3-D recording is mapped to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Plane {
    /// x and y (the default).
    #[default]
    Xy,
    /// y and z.
    Yz,
    /// x and z.
    Xz,
    /// The least-squares plane of the recording (module docs).
    Fit,
}

/// A map from 3-D positions (m) to plane coordinates (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Projection {
    /// The plane asked for.
    pub plane: Plane,
    /// First in-plane axis (unit).
    pub u: [f64; 3],
    /// Second in-plane axis (unit).
    pub v: [f64; 3],
    /// Normal (unit).
    pub normal: [f64; 3],
    /// RMS distance of the positions from the plane through their
    /// centroid, m (for `fit` its residual; for the fixed planes the spread
    /// along the dropped axis). `None` before any position was seen.
    pub rms_residual_m: Option<f64>,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(a, a).sqrt();
    (n > 0.0 && n.is_finite()).then(|| [a[0] / n, a[1] / n, a[2] / n])
}

impl Projection {
    /// One of the fixed planes (`fit` is made by [`PlaneFit::finish`]).
    pub fn fixed(plane: Plane) -> Self {
        let e = |k: usize| {
            let mut a = [0.0; 3];
            a[k] = 1.0;
            a
        };
        let (u, v, normal) = match plane {
            Plane::Xy | Plane::Fit => (e(0), e(1), e(2)),
            Plane::Yz => (e(1), e(2), e(0)),
            // x, z with the normal −y keeps (u, v, n) right-handed.
            Plane::Xz => (e(0), e(2), [0.0, -1.0, 0.0]),
        };
        Self {
            plane,
            u,
            v,
            normal,
            rms_residual_m: None,
        }
    }

    /// Plane coordinates of `p`, m.
    pub fn project(&self, p: [f64; 3]) -> [f64; 2] {
        [dot(p, self.u), dot(p, self.v)]
    }
}

/// Accumulates the moments of the positions for the fit (Welford's
/// update, so large offsets do not cancel the spread).
#[derive(Debug, Clone, Default)]
pub struct PlaneFit {
    n: u64,
    mean: [f64; 3],
    m2: [[f64; 3]; 3],
}

/// Why no plane could be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer than three positions, or all on one line.
    #[error("the least-squares plane is not defined: the {0} positions lie on a line or a point; use a fixed plane (xy, yz or xz)")]
    Degenerate(u64),
}

impl PlaneFit {
    /// Adds a position, m.
    pub fn push(&mut self, p: [f64; 3]) {
        self.n += 1;
        let n = self.n as f64;
        let d: [f64; 3] = std::array::from_fn(|k| p[k] - self.mean[k]);
        for (m, dk) in self.mean.iter_mut().zip(d) {
            *m += dk / n;
        }
        let d2: [f64; 3] = std::array::from_fn(|k| p[k] - self.mean[k]);
        for (row, di) in self.m2.iter_mut().zip(d) {
            for (c, dj) in row.iter_mut().zip(d2) {
                *c += di * dj;
            }
        }
    }

    /// The spread (RMS) along `axis` (unit), m.
    fn rms_along(&self, axis: [f64; 3]) -> f64 {
        let mut s = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                s += axis[i] * self.m2[i][j] * axis[j];
            }
        }
        (s.max(0.0) / self.n.max(1) as f64).sqrt()
    }

    /// The RMS spread of the positions within the plane of `p`, m.
    pub fn in_plane_rms(&self, p: &Projection) -> f64 {
        self.rms_along(p.u).hypot(self.rms_along(p.v))
    }

    /// The residual of a fixed plane's projection.
    pub fn report_fixed(&self, plane: Plane) -> Projection {
        let mut p = Projection::fixed(plane);
        p.rms_residual_m = (self.n > 0).then(|| self.rms_along(p.normal));
        p
    }

    /// The least-squares plane (module docs).
    ///
    /// # Errors
    /// [`FitError::Degenerate`] for fewer than three positions or positions
    /// on a line.
    pub fn finish(&self) -> Result<Projection, FitError> {
        let (values, vectors) = jacobi_eigen(self.m2);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        let scale = values[order[2]].max(0.0);
        if self.n < 3 || !(values[order[1]] > 1e-12 * scale && scale > 0.0) {
            return Err(FitError::Degenerate(self.n));
        }
        let mut normal = vectors[order[0]];
        let big = (0..3)
            .max_by(|&a, &b| normal[a].abs().total_cmp(&normal[b].abs()))
            .unwrap_or(2);
        if normal[big] < 0.0 {
            normal = normal.map(|c| -c);
        }
        let x = [1.0, 0.0, 0.0];
        let axis = if dot(x, normal).abs() > 10f64.to_radians().cos() {
            [0.0, 1.0, 0.0]
        } else {
            x
        };
        let along = dot(axis, normal);
        let u = unit(std::array::from_fn(|k| axis[k] - along * normal[k]))
            .ok_or(FitError::Degenerate(self.n))?;
        let v = cross(normal, u);
        Ok(Projection {
            plane: Plane::Fit,
            u,
            v,
            normal,
            rms_residual_m: Some(self.rms_along(normal)),
        })
    }
}

/// Eigenvalues and unit eigenvectors (as rows) of a symmetric 3×3 matrix
/// by cyclic Jacobi rotations (Golub & Van Loan, §8.5).
fn jacobi_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off <= 1e-300 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            a[p] = std::array::from_fn(|k| c * rp[k] - s * rq[k]);
            a[q] = std::array::from_fn(|k| s * rp[k] + c * rq[k]);
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let vectors = std::array::from_fn(|j| [v[0][j], v[1][j], v[2][j]]);
    ([a[0][0], a[1][1], a[2][2]], vectors)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Agreement of a fitted normal with the true one (rounding only: the
    /// points lie exactly on the plane).
    const NORMAL_TOL: f64 = 1e-9;

    #[test]
    fn fit_finds_a_tilted_plane_and_its_residual() {
        let n_true = unit([0.3, -0.2, 1.0]).unwrap();
        let a = unit(cross(n_true, [1.0, 0.0, 0.0])).unwrap();
        let b = cross(n_true, a);
        let mut fit = PlaneFit::default();
        for i in 0..200 {
            let (s, t) = ((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos());
            fit.push(std::array::from_fn(|k| {
                5.0 + 0.1 * s * a[k] + 0.07 * t * b[k]
            }));
        }
        let p = fit.finish().unwrap();
        assert!((dot(p.normal, n_true).abs() - 1.0).abs() < NORMAL_TOL);
        assert!(p.rms_residual_m.unwrap() < 1e-9);
        assert!(dot(p.u, p.normal).abs() < NORMAL_TOL && dot(p.u, p.v).abs() < NORMAL_TOL);
    }

    #[test]
    fn points_on_a_line_have_no_plane() {
        let mut fit = PlaneFit::default();
        for i in 0..10 {
            fit.push([i as f64, 2.0 * i as f64, 0.0]);
        }
        assert_eq!(fit.finish(), Err(FitError::Degenerate(10)));
    }
}
