//! A column of depth H at rest (Adami, Hu & Adams 2012, §6): the exact pressure is
//! p(y) = ρ0 g (H − y), with the free surface at y = H.
//!
//! - **Pressure error**: the relative L2 error over all particles,
//!   √(Σ (p_i − ρ0 g (H − y_i))²) / √(Σ (ρ0 g (H − y_i))²), with each solver's own pressure.
//! - **Density error**: the largest |ρ_i/ρ0 − 1| of the particles more than one support radius h
//!   below the highest particle (summation and kernel sums are truncated in that band). A
//!   weakly compressible fluid at rest is denser at the bed by about gH/c0², so this is bounded
//!   below by the scene's sound speed, not by the solver's accuracy.
//! - **Stillness**: the largest speed, against 1 % of √(gH).

/// The figures of one column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydrostaticScore {
    pub pressure_l2: f64,
    pub max_density_deviation: f64,
    pub max_speed: f64,
    /// 1 % of √(gH): the largest speed of a column "at rest".
    pub still_speed: f64,
}

/// One particle as the score reads it.
#[derive(Clone, Copy, Debug)]
pub struct Sample {
    /// Height above the bed (m).
    pub y: f32,
    pub pressure: f32,
    pub density: f32,
    pub speed: f32,
}

/// Scores `particles` of a column of depth `depth` (m) and rest density `rest_density` under
/// gravity `g`, with support radius `h`; `None` without particles.
pub fn score(particles: &[Sample], depth: f64, rest_density: f64, g: f64, h: f64) -> Option<HydrostaticScore> {
    let top = particles.iter().map(|s| f64::from(s.y)).reduce(f64::max)?;
    let (mut err2, mut ref2, mut dev, mut vmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in particles {
        let y = f64::from(s.y);
        let exact = rest_density * g * (depth - y);
        err2 += (f64::from(s.pressure) - exact).powi(2);
        ref2 += exact * exact;
        if y < top - h {
            dev = dev.max((f64::from(s.density) / rest_density - 1.0).abs());
        }
        vmax = vmax.max(f64::from(s.speed));
    }
    Some(HydrostaticScore {
        pressure_l2: (err2 / ref2).sqrt(),
        max_density_deviation: dev,
        max_speed: vmax,
        still_speed: 0.01 * (g * depth).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_column_scores_zero_and_errors_scale() {
        let (h_col, rho0, g) = (0.5, 1000.0, 9.81);
        let column: Vec<Sample> = (0..50)
            .map(|k| {
                let y = 0.005 + 0.01 * k as f64;
                let p = rho0 * g * (h_col - y);
                Sample { y: y as f32, pressure: p as f32, density: 1000.0, speed: 0.0 }
            })
            .collect();
        let s = score(&column, h_col, rho0, g, 0.03).unwrap();
        assert!(s.pressure_l2 < 1e-6 && s.max_density_deviation == 0.0, "{s:?}");
        // Pressures 2 % high everywhere: an L2 error of 2 %.
        let high: Vec<Sample> = column.iter().map(|c| Sample { pressure: c.pressure * 1.02, ..*c }).collect();
        assert!((score(&high, h_col, rho0, g, 0.03).unwrap().pressure_l2 - 0.02).abs() < 1e-5);
        // A dense particle in the surface band is not counted; one below it is.
        let mut dense = column.clone();
        dense[49].density = 1010.0;
        assert_eq!(score(&dense, h_col, rho0, g, 0.03).unwrap().max_density_deviation, 0.0);
        dense[10].density = 1003.0;
        let d = score(&dense, h_col, rho0, g, 0.03).unwrap().max_density_deviation;
        assert!((d - 0.003).abs() < 1e-6, "{d}");
    }
}
