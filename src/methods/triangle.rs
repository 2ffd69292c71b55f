//! The kinematics of the methods on one linear triangle: the strain matrices B (13) and
//! Bhat (16) and the bond transform T (2). Strains use tensor shear `[exx, eyy, exy]`.

pub use crate::geom::{Point, Triangle};
use nalgebra::SMatrix;

/// B, Bhat and T of a triangle.
pub trait Kinematics {
    /// Strain matrix B (3x6) over `[u1 v1 u2 v2 u3 v3]`, eq. (13).
    fn b(&self) -> SMatrix<f64, 3, 6>;

    /// Strain matrix Bhat(x) (3x6) over `[exx1 eyy1 exx2 eyy2 exx3 eyy3]`, eq. (16).
    fn bhat(&self, x: Point) -> SMatrix<f64, 3, 6>;

    /// Transform T (2x3) of local edge `e`, eq. (2): strain to normal and shear deformation.
    fn t(&self, e: usize) -> SMatrix<f64, 2, 3>;
}

impl Kinematics for Triangle {
    fn b(&self) -> SMatrix<f64, 3, 6> {
        let mut b = SMatrix::<f64, 3, 6>::zeros();
        for i in 0..3 {
            b[(0, 2 * i)] = self.dndx[i];
            b[(1, 2 * i + 1)] = self.dndy[i];
            b[(2, 2 * i)] = 0.5 * self.dndy[i];
            b[(2, 2 * i + 1)] = 0.5 * self.dndx[i];
        }
        b
    }

    fn bhat(&self, x: Point) -> SMatrix<f64, 3, 6> {
        let n = self.shape(x);
        let mut b = SMatrix::<f64, 3, 6>::zeros();
        for i in 0..3 {
            let dx = x[0] - self.p[i][0];
            let dy = x[1] - self.p[i][1];
            b[(0, 2 * i)] = self.dndx[i] * dx + n[i];
            b[(1, 2 * i + 1)] = self.dndy[i] * dy + n[i];
            b[(2, 2 * i)] = 0.5 * self.dndy[i] * dx;
            b[(2, 2 * i + 1)] = 0.5 * self.dndx[i] * dy;
        }
        b
    }

    fn t(&self, e: usize) -> SMatrix<f64, 2, 3> {
        let d = self.edge_vector(e);
        let l = d.norm();
        let (nx, ny) = (d[0] / l, d[1] / l);
        SMatrix::<f64, 2, 3>::new(
            nx * nx,
            ny * ny,
            2.0 * nx * ny,
            -nx * ny,
            nx * ny,
            nx * nx - ny * ny,
        ) * l
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri() -> Triangle {
        Triangle::new([[0.3, -0.2], [2.1, 0.4], [0.9, 1.7]])
    }

    #[test]
    fn b_gives_the_tensor_strain_of_a_linear_field() {
        // u = a x + b y, v = c x + d y: exx = a, eyy = d, exy = (b + c)/2.
        let (a, b, c, d) = (0.3, -0.7, 0.2, 1.1);
        let t = tri();
        let mut u = nalgebra::SVector::<f64, 6>::zeros();
        for i in 0..3 {
            u[2 * i] = a * t.p[i][0] + b * t.p[i][1];
            u[2 * i + 1] = c * t.p[i][0] + d * t.p[i][1];
        }
        let s = t.b() * u;
        assert!((s[0] - a).abs() < 1e-13);
        assert!((s[1] - d).abs() < 1e-13);
        assert!((s[2] - 0.5 * (b + c)).abs() < 1e-13);
    }

    #[test]
    fn bhat_is_the_strain_of_the_enriched_field() {
        // Finite differences of u = sum N_i (x - x_i) exx_i, v = sum N_i (y - y_i) eyy_i.
        let t = tri();
        let uhat = [0.4, -0.3, 1.2, 0.7, -0.5, 0.9];
        let field = |x: Point| {
            let n = t.shape(x);
            let mut uv = [0.0; 2];
            for i in 0..3 {
                uv[0] += n[i] * (x[0] - t.p[i][0]) * uhat[2 * i];
                uv[1] += n[i] * (x[1] - t.p[i][1]) * uhat[2 * i + 1];
            }
            uv
        };
        let x = [1.0, 0.6];
        let h = 1e-6;
        let d = |dx: f64, dy: f64| {
            let (p, m) = (field([x[0] + dx, x[1] + dy]), field([x[0] - dx, x[1] - dy]));
            [(p[0] - m[0]) / (2.0 * h), (p[1] - m[1]) / (2.0 * h)]
        };
        let (ddx, ddy) = (d(h, 0.0), d(0.0, h));
        let expect = [ddx[0], ddy[1], 0.5 * (ddy[0] + ddx[1])];
        let s = t.bhat(x) * nalgebra::SVector::<f64, 6>::from_column_slice(&uhat);
        for c in 0..3 {
            assert!(
                (s[c] - expect[c]).abs() < 1e-8,
                "{c}: {} vs {}",
                s[c],
                expect[c]
            );
        }
    }

    #[test]
    fn t_gives_normal_elongation_and_shear_slip() {
        // Bond along 30 degrees; uniform strain; compare with (eps n) . n l and (eps n) . t l.
        let t = Triangle::new([[0.0, 0.0], [3f64.sqrt(), 1.0], [-1.0, 2.0]]);
        let s = nalgebra::Vector3::new(0.2, -0.1, 0.05);
        let d = t.t(0) * s;
        let (nx, ny, l) = (3f64.sqrt() / 2.0, 0.5, 2.0);
        let en = [s[0] * nx + s[2] * ny, s[2] * nx + s[1] * ny];
        assert!((d[0] - l * (en[0] * nx + en[1] * ny)).abs() < 1e-14);
        assert!((d[1] - l * (-en[0] * ny + en[1] * nx)).abs() < 1e-14);
    }
}
