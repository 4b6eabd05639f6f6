//! Particles in structure-of-arrays form and the box that holds them.

/// A 3-vector as plain numbers (metres, newtons, A·m², as the context says).
pub type Vec3 = [f64; 3];

/// Positions, velocities, radii, masses and magnetic moments of N spheres, one array per
/// component so that the pair loops read contiguous memory.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Particles {
    /// Positions, m.
    pub x: [Vec<f64>; 3],
    /// Velocities, m/s.
    pub v: [Vec<f64>; 3],
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// Magnetic moments, A·m² (set by the dipole model each step).
    pub m: [Vec<f64>; 3],
}

impl Particles {
    /// Spheres of density `density` (kg/m³) at rest at `positions` with `radii`.
    pub fn new(positions: &[Vec3], radii: &[f64], density: f64) -> Self {
        assert_eq!(positions.len(), radii.len());
        let n = positions.len();
        let comp = |k: usize| positions.iter().map(|p| p[k]).collect::<Vec<_>>();
        Particles {
            x: [comp(0), comp(1), comp(2)],
            v: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            radius: radii.to_vec(),
            mass: radii.iter().map(|r| density * sphere_volume(*r)).collect(),
            m: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
        }
    }

    pub fn len(&self) -> usize {
        self.radius.len()
    }

    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }

    pub fn position(&self, i: usize) -> Vec3 {
        [self.x[0][i], self.x[1][i], self.x[2][i]]
    }

    pub fn velocity(&self, i: usize) -> Vec3 {
        [self.v[0][i], self.v[1][i], self.v[2][i]]
    }

    pub fn moment(&self, i: usize) -> Vec3 {
        [self.m[0][i], self.m[1][i], self.m[2][i]]
    }

    /// Largest radius, m.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().fold(0.0, |a: f64, &b| a.max(b))
    }
}

/// |v|: √(x² + y² + z²) where the sum of the squares is finite and normal (the same bits
/// as that formula there), and the largest component times the norm of v over it where the
/// squares would overflow or underflow: a field of 1.35e154 A/m squares to infinity, and its
/// norm is not. NaN if a component is NaN.
pub fn norm(v: Vec3) -> f64 {
    let s = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    if (s.is_finite() && s >= f64::MIN_POSITIVE) || s.is_nan() {
        return s.sqrt();
    }
    let m = v[0].abs().max(v[1].abs()).max(v[2].abs());
    if m == 0.0 || m.is_infinite() {
        return m;
    }
    let u = [v[0] / m, v[1] / m, v[2] / m];
    m * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt()
}

/// A vector of magnitude `m` along `v`, whose norm is `vn` > 0: (m/|v|)·v, as a moment is
/// formed from |H|, where m/|v| is a normal number (the same bits as that formula there), and
/// m·(v/|v|) where it is not (|H| = 1e300 A/m makes m/|H| subnormal and drops its digits).
pub fn along(m: f64, v: Vec3, vn: f64) -> Vec3 {
    let s = m / vn;
    if s.is_normal() || s == 0.0 || !s.is_finite() {
        [s * v[0], s * v[1], s * v[2]]
    } else {
        [m * (v[0] / vn), m * (v[1] / vn), m * (v[2] / vn)]
    }
}

/// Volume of a sphere of radius `r`, m³.
pub fn sphere_volume(r: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// What happens at the two faces of the box normal to one axis (`"walls"` or `"periodic"` in
/// a scene).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Faces {
    /// Two walls: spheres touch them with the same spring–dashpot law as each other.
    Walls,
    /// Periodic: a sphere leaving one face enters at the other; pairs use the nearest image.
    Periodic,
}

/// The rectangular box `[lo, hi]` on each axis, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimBox {
    pub lo: Vec3,
    pub hi: Vec3,
    pub faces: [Faces; 3],
}

impl SimBox {
    /// A cube of side `l` with walls on all six faces, corner at the origin.
    pub fn walled_cube(l: f64) -> Self {
        SimBox { lo: [0.0; 3], hi: [l; 3], faces: [Faces::Walls; 3] }
    }

    pub fn length(&self, k: usize) -> f64 {
        self.hi[k] - self.lo[k]
    }

    pub fn volume(&self) -> f64 {
        (0..3).map(|k| self.length(k)).product()
    }

    /// The minimum-image separation along axis `k` (identity for walled axes).
    #[inline(always)]
    pub fn wrap_delta(&self, k: usize, d: f64) -> f64 {
        match self.faces[k] {
            Faces::Walls => d,
            Faces::Periodic => {
                let l = self.length(k);
                d - l * (d * (1.0 / l)).round()
            }
        }
    }

    /// Put a coordinate back inside the box along a periodic axis.
    #[inline]
    pub fn wrap_position(&self, k: usize, x: f64) -> f64 {
        match self.faces[k] {
            Faces::Walls => x,
            Faces::Periodic => {
                let l = self.length(k);
                let y = x - l * ((x - self.lo[k]) / l).floor();
                if y >= self.hi[k] { y - l } else { y }
            }
        }
    }
}
