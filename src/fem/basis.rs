//! Lagrange bases on the reference triangle, in gmsh's node order: P1 at the corners
//! (0,0), (1,0), (0,1); P2 adds the edge mid-nodes of 0–1, 1–2, 2–0.

/// Polynomial order of the Lagrange element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Order {
    P1,
    P2,
}

impl Order {
    pub fn nodes(self) -> usize {
        match self {
            Order::P1 => 3,
            Order::P2 => 6,
        }
    }

    pub fn degree(self) -> usize {
        match self {
            Order::P1 => 1,
            Order::P2 => 2,
        }
    }

    /// Shape function values at (ξ, η).
    pub fn values(self, p: [f64; 2]) -> Vec<f64> {
        let (x, y) = (p[0], p[1]);
        let l0 = 1.0 - x - y;
        match self {
            Order::P1 => vec![l0, x, y],
            Order::P2 => {
                vec![l0 * (2.0 * l0 - 1.0), x * (2.0 * x - 1.0), y * (2.0 * y - 1.0), 4.0 * l0 * x, 4.0 * x * y, 4.0 * y * l0]
            }
        }
    }

    /// Reference gradients (∂/∂ξ, ∂/∂η) at (ξ, η).
    pub fn gradients(self, p: [f64; 2]) -> Vec<[f64; 2]> {
        let (x, y) = (p[0], p[1]);
        let l0 = 1.0 - x - y;
        match self {
            Order::P1 => vec![[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]],
            Order::P2 => vec![
                [1.0 - 4.0 * l0, 1.0 - 4.0 * l0],
                [4.0 * x - 1.0, 0.0],
                [0.0, 4.0 * y - 1.0],
                [4.0 * (l0 - x), -4.0 * x],
                [4.0 * y, 4.0 * x],
                [-4.0 * y, 4.0 * (l0 - y)],
            ],
        }
    }
}

/// The affine map of a straight-edged triangle with corners c: x = c0 + J (ξ, η).
#[derive(Clone, Copy, Debug)]
pub struct Affine {
    pub origin: [f64; 2],
    /// J = [[x1 − x0, x2 − x0], [y1 − y0, y2 − y0]].
    pub jac: [[f64; 2]; 2],
    /// det J (twice the signed area).
    pub det: f64,
    /// J⁻ᵀ, which maps reference gradients to physical ones.
    pub inv_t: [[f64; 2]; 2],
}

impl Affine {
    pub fn new(c: [[f64; 2]; 3]) -> Affine {
        let jac = [[c[1][0] - c[0][0], c[2][0] - c[0][0]], [c[1][1] - c[0][1], c[2][1] - c[0][1]]];
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let inv_t = [[jac[1][1] / det, -jac[1][0] / det], [-jac[0][1] / det, jac[0][0] / det]];
        Affine { origin: c[0], jac, det, inv_t }
    }

    pub fn point(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.origin[0] + self.jac[0][0] * p[0] + self.jac[0][1] * p[1],
            self.origin[1] + self.jac[1][0] * p[0] + self.jac[1][1] * p[1],
        ]
    }

    pub fn gradient(&self, g: [f64; 2]) -> [f64; 2] {
        [self.inv_t[0][0] * g[0] + self.inv_t[0][1] * g[1], self.inv_t[1][0] * g[0] + self.inv_t[1][1] * g[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_nodal_property() {
        let nodes = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]];
        for order in [Order::P1, Order::P2] {
            for (i, p) in nodes.iter().take(order.nodes()).enumerate() {
                let v = order.values(*p);
                for (j, vj) in v.iter().enumerate() {
                    assert!((vj - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
                }
            }
            let g = order.gradients([0.2, 0.3]);
            let s = g.iter().fold([0.0, 0.0], |a, b| [a[0] + b[0], a[1] + b[1]]);
            assert!(s[0].abs() < 1e-14 && s[1].abs() < 1e-14);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let p = [0.21, 0.33];
        let h = 1e-6;
        for order in [Order::P1, Order::P2] {
            let g = order.gradients(p);
            let (vx0, vx1) = (order.values([p[0] - h, p[1]]), order.values([p[0] + h, p[1]]));
            let (vy0, vy1) = (order.values([p[0], p[1] - h]), order.values([p[0], p[1] + h]));
            for i in 0..order.nodes() {
                assert!(((vx1[i] - vx0[i]) / (2.0 * h) - g[i][0]).abs() < 1e-8);
                assert!(((vy1[i] - vy0[i]) / (2.0 * h) - g[i][1]).abs() < 1e-8);
            }
        }
    }
}
