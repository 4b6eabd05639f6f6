//! Constitutive laws of the carrier fluid in simple shear: shear stress τ (Pa) as a function
//! of shear rate γ̇ ≥ 0 (1/s). A new law is one new type implementing [`Rheology`].

/// A generalised-Newtonian law in simple shear.
pub trait Rheology: Send + Sync {
    /// Shear stress τ(γ̇) in Pa for γ̇ ≥ 0 (1/s); for yield-stress laws τ(0⁺) = τ0.
    fn stress(&self, shear_rate: f64) -> f64;
    /// Yield stress τ0 in Pa (0 for laws without one, including the regularised laws, whose
    /// stress at γ̇ → 0 vanishes).
    fn yield_stress(&self) -> f64;
    /// Apparent viscosity η = τ/γ̇ in Pa·s (γ̇ > 0).
    fn apparent_viscosity(&self, shear_rate: f64) -> f64 {
        self.stress(shear_rate) / shear_rate
    }
    /// Short name for reports.
    fn name(&self) -> &'static str;
}

/// Newtonian: τ = μ γ̇.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Newtonian {
    /// Viscosity μ, Pa·s.
    pub viscosity: f64,
}

/// Bingham: τ = τ0 + μ γ̇ where the fluid flows (|τ| > τ0), γ̇ = 0 where |τ| ≤ τ0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bingham {
    /// Plastic viscosity μ, Pa·s.
    pub viscosity: f64,
    /// Yield stress τ0, Pa.
    pub yield_stress: f64,
}

/// Herschel–Bulkley: τ = τ0 + K γ̇ⁿ where the fluid flows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HerschelBulkley {
    /// Consistency K, Pa·sⁿ.
    pub consistency: f64,
    /// Flow index n (n < 1 shear-thinning).
    pub index: f64,
    /// Yield stress τ0, Pa.
    pub yield_stress: f64,
}

/// Bi-viscous regularisation of Bingham: τ = μ_r γ̇ for γ̇ ≤ γ̇_c = τ0/(μ_r − μ), and
/// τ = τ0 + μ γ̇ above, with μ_r = `ratio`·μ the "unyielded" viscosity. The Bingham law is
/// the limit ratio → ∞.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiViscous {
    pub viscosity: f64,
    pub yield_stress: f64,
    /// μ_r/μ > 1.
    pub ratio: f64,
}

/// Papanastasiou regularisation of Bingham: τ = μ γ̇ + τ0 (1 − e^{−m γ̇}); the Bingham law is
/// the limit m → ∞ (m in s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Papanastasiou {
    pub viscosity: f64,
    pub yield_stress: f64,
    /// Regularisation parameter m, s.
    pub m: f64,
}

impl Rheology for Newtonian {
    fn stress(&self, g: f64) -> f64 {
        self.viscosity * g
    }
    fn yield_stress(&self) -> f64 {
        0.0
    }
    fn name(&self) -> &'static str {
        "newtonian"
    }
}

impl Rheology for Bingham {
    fn stress(&self, g: f64) -> f64 {
        if g > 0.0 { self.yield_stress + self.viscosity * g } else { 0.0 }
    }
    fn yield_stress(&self) -> f64 {
        self.yield_stress
    }
    fn name(&self) -> &'static str {
        "bingham"
    }
}

impl Rheology for HerschelBulkley {
    fn stress(&self, g: f64) -> f64 {
        if g > 0.0 { self.yield_stress + self.consistency * g.powf(self.index) } else { 0.0 }
    }
    fn yield_stress(&self) -> f64 {
        self.yield_stress
    }
    fn name(&self) -> &'static str {
        "herschel-bulkley"
    }
}

impl Rheology for BiViscous {
    fn stress(&self, g: f64) -> f64 {
        let mu_r = self.ratio * self.viscosity;
        let gc = self.yield_stress / (mu_r - self.viscosity);
        if g <= gc { mu_r * g } else { self.yield_stress + self.viscosity * g }
    }
    fn yield_stress(&self) -> f64 {
        0.0
    }
    fn apparent_viscosity(&self, g: f64) -> f64 {
        let mu_r = self.ratio * self.viscosity;
        if g <= self.yield_stress / (mu_r - self.viscosity) { mu_r } else { self.viscosity + self.yield_stress / g }
    }
    fn name(&self) -> &'static str {
        "bi-viscous"
    }
}

impl Rheology for Papanastasiou {
    fn stress(&self, g: f64) -> f64 {
        self.viscosity * g - self.yield_stress * (-self.m * g).exp_m1()
    }
    fn yield_stress(&self) -> f64 {
        0.0
    }
    /// η = μ + τ0 (1 − e^{−mγ̇})/γ̇, → μ + τ0 m as γ̇ → 0 (evaluated without cancellation).
    fn apparent_viscosity(&self, g: f64) -> f64 {
        let x = self.m * g;
        let f = if x < 1e-8 { self.m * (1.0 - 0.5 * x) } else { -(-x).exp_m1() / g };
        self.viscosity + self.yield_stress * f
    }
    fn name(&self) -> &'static str {
        "papanastasiou"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regularisations_tend_to_bingham() {
        let b = Bingham { viscosity: 0.1, yield_stress: 1e3 };
        for g in [1.0, 10.0, 1e3] {
            let p = Papanastasiou { viscosity: 0.1, yield_stress: 1e3, m: 1e6 };
            let v = BiViscous { viscosity: 0.1, yield_stress: 1e3, ratio: 1e9 };
            assert!((p.stress(g) - b.stress(g)).abs() <= 1e-9 * b.stress(g));
            assert!((v.stress(g) - b.stress(g)).abs() <= 1e-9 * b.stress(g));
        }
        let p = Papanastasiou { viscosity: 0.1, yield_stress: 1e3, m: 10.0 };
        assert!((p.apparent_viscosity(1e-12) - (0.1 + 1e4)).abs() < 1e-6);
        assert!((p.apparent_viscosity(1.0) * 1.0 - p.stress(1.0)).abs() < 1e-9);
    }
}
