use super::*;

/// The step limits of one linearised contact mode, s.
///
/// **Derivation.** Near equilibrium the contacts of a cluster of equal spheres (mass m, drag
/// γ = 6πμR) are linear springs k_n and dashpots c_n, so m ẍ = −k_n K x − (c_n C + γ I) ẋ with K
/// and C the contact graphs' weighted Laplacians. Where C and K share their highest mode (a
/// straight chain, exactly; walls only approximately), that mode obeys
/// ẍ = −ω² x − λ ẋ with ω² = μ_k k_n/m and λ = (μ_c c_n + γ)/m, μ_k and μ_c the mode's
/// eigenvalues of K and C. Here c_n is the sphere–sphere dashpot ξ·2√(k_n m/2); a wall contact
/// has c = ξ·2√(k_n m) = √2 c_n, which enters μ_c with weight √2.
///
/// *Velocity Verlet* in LAMMPS' order (forces at the half-step velocity) is the leapfrog
/// v_{n+½} = v_{n−½} + h(−ω² x_n − λ v_{n−½}), x_{n+1} = x_n + h v_{n+½}. Eliminating v,
/// x_{n+1} − (2 − L − Ω²) x_n + (1 − L) x_{n−1} = 0 with L = λh, Ω = ωh, so the roots obey
/// z² − (2 − L − Ω²) z + (1 − L) = 0. The Jury conditions (|1 − L| < 1, P(1) = Ω² > 0,
/// P(−1) = 4 − 2L − Ω² > 0) give stability for Ω² + 2L < 4, i.e.
/// **h < 4 / (λ + √(λ² + 4ω²))** — 2/ω without damping, 2/λ without stiffness.
/// A root is *real and negative* — the contact's velocity and the dashpot's force flip sign
/// on every step, chatter — when the product 1 − L < 0 (h > 1/λ), or, for L ≤ 1, when the
/// sum 2 − L − Ω² is negative and the discriminant non-negative, Ω ≥ 1 + √(1 − L), whose root
/// is h = (2ω − λ)/ω². So chatter begins at **h = 1/λ if ω ≤ λ, else (2ω − λ)/ω²**, below
/// the stability limit (the two meet at λ = 0, h = 2/ω). The rule-of-thumb estimates √(m/k_n)
/// and m/(4c_n + γ) are the two ends of this.
///
/// *Overdamped* Euler, x_{n+1} = x_n + h F/γ with springs only: z = 1 − h μ_k k_n/γ, stable for
/// **h < 2γ/(μ_k k_n)**, alternating in sign above γ/(μ_k k_n).
///
/// μ for the chains the study uses: a free chain of n spheres has K = C = the path Laplacian,
/// μ = 2 + 2cos(π/n) (2 for a pair, → 4 for a long chain); between two walls
/// K is the Dirichlet Laplacian, μ_k = 2 + 2cos(π/(n+1)), and μ_c is C's Rayleigh quotient on
/// that mode. For any contact graph Gershgorin bounds μ_k ≤ max over spheres of 2z_p + z_w and
/// μ_c ≤ 2z_p + √2 z_w (z_p sphere contacts, z_w wall contacts).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModeLimits {
    pub mu_k: f64,
    pub mu_c: f64,
    pub verlet_stable_s: f64,
    pub verlet_chatter_s: f64,
    pub overdamped_stable_s: f64,
    pub overdamped_alternate_s: f64,
}

impl ModeLimits {
    /// The limits for sphere mass `m` (kg), drag `gamma` (kg/s), stiffness `kn` (N/m), the
    /// sphere–sphere dashpot `c` (kg/s) and the mode's eigenvalues `mu_k`, `mu_c`.
    pub fn new(m: f64, gamma: f64, kn: f64, c: f64, mu_k: f64, mu_c: f64) -> Self {
        let w2 = mu_k * kn / m;
        let w = w2.sqrt();
        let lam = (mu_c * c + gamma) / m;
        let stable = 4.0 / (lam + (lam * lam + 4.0 * w2).sqrt());
        let chatter = if w <= lam { 1.0 / lam } else { (2.0 * w - lam) / w2 };
        ModeLimits {
            mu_k,
            mu_c,
            verlet_stable_s: stable,
            verlet_chatter_s: chatter,
            overdamped_stable_s: 2.0 * gamma / (mu_k * kn),
            overdamped_alternate_s: gamma / (mu_k * kn),
        }
    }

    /// The highest mode of a straight chain of `n` equal spheres, free or between two walls
    /// that its end spheres touch.
    pub fn chain(m: f64, gamma: f64, kn: f64, c: f64, n: usize, walls: bool) -> Self {
        let (mu_k, mu_c) = chain_mode(n, walls);
        Self::new(m, gamma, kn, c, mu_k, mu_c)
    }
}

/// (μ_k, μ_c) of the highest mode of a chain of `n` spheres (see [`ModeLimits`]).
pub fn chain_mode(n: usize, walls: bool) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    if !walls {
        let mu = if n < 2 { 0.0 } else { 2.0 + 2.0 * (pi / n as f64).cos() };
        return (mu, mu);
    }
    let mu_k = 2.0 + 2.0 * (pi / (n + 1) as f64).cos();
    // The Dirichlet mode v_j = sin(jπn/(n+1)); C = path Laplacian + √2 at both ends.
    let v: Vec<f64> = (1..=n).map(|j| (j as f64 * pi * n as f64 / (n + 1) as f64).sin()).collect();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let lap: f64 = v.windows(2).map(|w| (w[0] - w[1]).powi(2)).sum();
    let ends = v[0] * v[0] + v[n - 1] * v[n - 1];
    (mu_k, (lap + std::f64::consts::SQRT_2 * ends) / vv)
}

/// The time scales that bound a stable step, s (for the lightest sphere).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepEstimates {
    /// Drag relaxation m/(6πμR): the overdamped model's time scale.
    pub drag_relaxation_s: f64,
    /// √(m/k_n): the contact's natural time (an undamped pair is stable for dt < √2·√(m/k_n)).
    pub contact_time_s: f64,
    /// Velocity Verlet on a long chain (μ = 4), damping and drag included: 4/(λ + √(λ² + 4ω²)).
    pub chain_verlet_s: f64,
    /// Above this a long chain's contacts chatter under velocity Verlet (a negative root).
    pub chain_chatter_s: f64,
    /// The overdamped model's explicit limit on a long chain, 2γ/(4k_n).
    pub overdamped_chain_s: f64,
    /// The most contacts on one sphere now (spheres, walls), and the Gershgorin limits of
    /// the present contact graph ([`ModeLimits`]); a chain's when there are no contacts.
    pub max_contacts: (usize, usize),
    pub graph: ModeLimits,
}

impl StepEstimates {
    pub fn of(sys: &System) -> Self {
        let (mut m, mut r) = (f64::INFINITY, 0.0);
        for i in 0..sys.p.len() {
            if sys.p.mass[i] < m {
                m = sys.p.mass[i];
                r = sys.p.radius[i];
            }
        }
        let kn = sys.inter.contact.kn;
        let gamma = 6.0 * PI * sys.inter.viscosity * r;
        let c = sys.inter.contact.damping(0.5 * m);
        let chain = ModeLimits::new(m, gamma, kn, c, 4.0, 4.0);
        // Gershgorin on the present contact graph, never below a long chain's μ = 4.
        let (mut zk, mut zc, mut worst) = (0.0f64, 0.0f64, (0, 0));
        for (zp, zw) in sys.contact_counts() {
            let (a, b) = (2.0 * zp as f64 + zw as f64, 2.0 * zp as f64 + std::f64::consts::SQRT_2 * zw as f64);
            if a > zk || (a == zk && b > zc) {
                (zk, zc, worst) = (a, b, (zp, zw));
            }
        }
        let (zk, zc) = if zk < 4.0 { (4.0, 4.0) } else { (zk, zc) };
        StepEstimates {
            drag_relaxation_s: m / gamma,
            contact_time_s: (m / kn).sqrt(),
            chain_verlet_s: chain.verlet_stable_s,
            chain_chatter_s: chain.verlet_chatter_s,
            overdamped_chain_s: chain.overdamped_stable_s,
            max_contacts: worst,
            graph: ModeLimits::new(m, gamma, kn, c, zk, zc),
        }
    }

    /// One line for messages. The overdamped step's *alternating* bound γ/(μ_k k_n), half its
    /// stability limit, is where the highest linear contact mode starts to decay with a sign
    /// flip on every step. Above it a contact with no load can cross zero on every step while
    /// its sphere's loaded contacts decay: slow and quasi-static shear of
    /// `reference/dem/shear_mrf132dg.toml` at 4e-9 s (alternating above 3.7e-9 s with 8
    /// contacts on a sphere) tripped a guard without a dead band on such a contact, at 6e-8 R of
    /// overlap against about 1e-4 R for the loaded ones; with the guard's dead band
    /// ([`crate::dem::integrate::GuardParams::chatter_band`]) those runs go through.
    pub fn describe(&self) -> String {
        format!(
            "drag relaxation m/(6πμR) = {:.3e} s, √(m/k_n) = {:.3e} s; long chain: verlet stable < {:.3e} s, chatter > {:.3e} s, overdamped < {:.3e} s; present contacts (up to {} spheres + {} walls on one sphere): verlet stable < {:.3e} s, chatter > {:.3e} s, overdamped < {:.3e} s, alternating > {:.3e} s",
            self.drag_relaxation_s,
            self.contact_time_s,
            self.chain_verlet_s,
            self.chain_chatter_s,
            self.overdamped_chain_s,
            self.max_contacts.0,
            self.max_contacts.1,
            self.graph.verlet_stable_s,
            self.graph.verlet_chatter_s,
            self.graph.overdamped_stable_s,
            self.graph.overdamped_alternate_s
        )
    }
}
