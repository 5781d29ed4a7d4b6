//! The 2D Taylor–Green vortex in a periodic box: u = −U e^{bt} cos(kx) sin(ky),
//! v = U e^{bt} sin(kx) cos(ky), b = −2νk², an exact solution of the Navier–Stokes equations.
//! The kinetic energy decays as exp(2bt) = exp(−4νk²t), which is exp(−16π²νt) for L = 1.
//!
//! **Metric**: the decay rate r is the least-squares slope of −ln E against t over every
//! sample of the run (every 1/fps from t = 0), E = Σ ½ m |v|²; the error is |r − r_exact| /
//! r_exact with r_exact = 2ν(k_x² + k_y²), k = 2π/side, ν = μ/ρ0.

/// The figures of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaylorGreenScore {
    pub rate: f64,
    pub exact_rate: f64,
    pub rate_error: f64,
    /// E at the last sample over E at t = 0, and the exact ratio.
    pub energy_ratio: f64,
    pub exact_energy_ratio: f64,
}

/// The least-squares slope of ln E over t, negated; `None` with fewer than 2 samples or a
/// non-positive energy.
pub fn decay_rate(samples: &[(f64, f64)]) -> Option<f64> {
    if samples.len() < 2 || samples.iter().any(|&(_, e)| !(e > 0.0 && e.is_finite())) {
        return None;
    }
    let n = samples.len() as f64;
    let mt = samples.iter().map(|s| s.0).sum::<f64>() / n;
    let ml = samples.iter().map(|s| s.1.ln()).sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for &(t, e) in samples {
        num += (t - mt) * (e.ln() - ml);
        den += (t - mt) * (t - mt);
    }
    (den > 0.0).then(|| -num / den)
}

/// Scores the energy samples of a vortex with kinematic viscosity `nu` in a box of `sides`.
pub fn score(samples: &[(f64, f64)], nu: f64, sides: [f64; 2]) -> Option<TaylorGreenScore> {
    let rate = decay_rate(samples)?;
    let k2: f64 = sides.iter().map(|s| (2.0 * std::f64::consts::PI / s).powi(2)).sum();
    let exact_rate = 2.0 * nu * k2;
    let (first, last) = (samples[0], samples[samples.len() - 1]);
    Some(TaylorGreenScore {
        rate,
        exact_rate,
        rate_error: (rate - exact_rate).abs() / exact_rate,
        energy_ratio: last.1 / first.1,
        exact_energy_ratio: (-exact_rate * (last.0 - first.0)).exp(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_decay_scores_zero_and_a_faster_one_its_excess() {
        let nu = 0.01;
        let exact = 16.0 * std::f64::consts::PI.powi(2) * nu;
        let samples: Vec<(f64, f64)> =
            (0..=20).map(|k| f64::from(k) * 0.05).map(|t| (t, 250.0 * (-exact * t).exp())).collect();
        let s = score(&samples, nu, [1.0, 1.0]).unwrap();
        assert!((s.rate - exact).abs() < 1e-9 && s.rate_error < 1e-9, "{s:?}");
        let fast: Vec<(f64, f64)> = samples.iter().map(|&(t, _)| (t, 250.0 * (-1.1 * exact * t).exp())).collect();
        assert!((score(&fast, nu, [1.0, 1.0]).unwrap().rate_error - 0.1).abs() < 1e-9);
        assert_eq!(decay_rate(&samples[..1]), None);
        assert_eq!(decay_rate(&[(0.0, 1.0), (1.0, 0.0)]), None);
    }
}
