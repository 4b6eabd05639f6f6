//! Symmetric quadrature rules on the reference triangle (0,0), (1,0), (0,1); weights sum to
//! the reference area ½. Points are barycentric-free (ξ, η).

/// A rule: points (ξ, η) and weights.
#[derive(Clone, Debug)]
pub struct Rule {
    pub points: Vec<[f64; 2]>,
    pub weights: Vec<f64>,
    /// Polynomials up to this degree are integrated exactly.
    pub degree: usize,
}

/// The cheapest rule here exact to `degree` (1, 2, 4 or 5; larger is an error of the caller).
pub fn triangle(degree: usize) -> Rule {
    match degree {
        0 | 1 => Rule { points: vec![[1.0 / 3.0, 1.0 / 3.0]], weights: vec![0.5], degree: 1 },
        2 => Rule {
            points: vec![[1.0 / 6.0, 1.0 / 6.0], [2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0]],
            weights: vec![1.0 / 6.0; 3],
            degree: 2,
        },
        3 | 4 => {
            // Dunavant degree 4, 6 points
            let (a1, w1) = (0.445_948_490_915_965, 0.223_381_589_678_011);
            let (a2, w2) = (0.091_576_213_509_771, 0.109_951_743_655_322);
            let mut points = Vec::new();
            let mut weights = Vec::new();
            for (a, w) in [(a1, w1), (a2, w2)] {
                let b = 1.0 - 2.0 * a;
                for p in [[a, a], [b, a], [a, b]] {
                    points.push(p);
                    weights.push(0.5 * w);
                }
            }
            Rule { points, weights, degree: 4 }
        }
        _ => {
            // Radon's 7-point rule, degree 5
            let s = 15f64.sqrt();
            let (a1, a2) = ((6.0 - s) / 21.0, (6.0 + s) / 21.0);
            let (w1, w2) = ((155.0 - s) / 2400.0, (155.0 + s) / 2400.0);
            let mut points = vec![[1.0 / 3.0, 1.0 / 3.0]];
            let mut weights = vec![9.0 / 80.0];
            for (a, w) in [(a1, w1), (a2, w2)] {
                let b = 1.0 - 2.0 * a;
                for p in [[a, a], [b, a], [a, b]] {
                    points.push(p);
                    weights.push(w);
                }
            }
            Rule { points, weights, degree: 5 }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ ξ^i η^j over the reference triangle = i! j! / (i + j + 2)!.
    fn exact(i: u32, j: u32) -> f64 {
        let f = |n: u32| (1..=n).map(f64::from).product::<f64>();
        f(i) * f(j) / f(i + j + 2)
    }

    #[test]
    fn rules_are_exact_to_their_degree() {
        for d in [1, 2, 4, 5] {
            let r = triangle(d);
            for i in 0..=d as u32 {
                for j in 0..=(d as u32 - i) {
                    let q: f64 =
                        r.points.iter().zip(&r.weights).map(|(p, w)| w * p[0].powi(i as i32) * p[1].powi(j as i32)).sum();
                    assert!((q - exact(i, j)).abs() < 1e-14, "degree {d}: ξ^{i} η^{j}");
                }
            }
        }
    }
}
