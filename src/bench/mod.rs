//! `liquidlight bench`: accuracy (validation cases, error against run time), speed (whole
//! processes timed from outside) and stability (the largest stable time step across stiffness,
//! viscosity, integrator and solver).

mod accuracy;
pub mod plot;
mod speed;
mod stability;

use std::path::Path;

use anyhow::{Context, Result};

pub use accuracy::{AccuracyOptions, accuracy, estimate as accuracy_estimate};
pub use speed::{SpeedOptions, estimate as speed_estimate, speed};
pub use stability::{StabilityOptions, estimate as stability_estimate, stability};

use crate::scene::{Scene, Solver};

/// Seconds a run of `scene` takes on `threads` threads of a 2-core x86-64 machine, roughly:
/// its particle-steps (an adaptive run's steps from the solver's stable step at the start) at
/// each solver's typical rate, plus a millisecond a frame and the process's start. For the
/// time estimate the benchmarks print before they start, not a measurement.
pub fn run_seconds(scene: &Scene, threads: u16) -> f64 {
    let steps = if scene.time.adaptive.is_some() {
        (scene.time.duration / f64::from(scene.stable_dt_estimate().min(scene.time.dt))).max(1.0)
    } else {
        scene.steps() as f64
    };
    // Particle-steps per second on two threads and a cost per step (its parallel passes), fitted
    // to runs of `bench speed` and `bench accuracy`.
    let (rate, per_step) = match (scene.solver, scene.dimensions) {
        (Solver::Muller2003, 2) => (40e6, 20e-6),
        (Solver::Muller2003, _) => (12e6, 20e-6),
        (Solver::Wcsph, _) => (4e6, 50e-6),
        (Solver::Isph, _) => (0.3e6, 500e-6),
    };
    let rate = if threads == 1 { rate / 1.8 } else { rate };
    // The wall particles of `wcsph` and `isph` (layers around the box) and the flow's own speed
    // (shorter adaptive steps than at rest) roughly treble a small validation run.
    let n = scene.capacity() as f64;
    let steps = if scene.solver == Solver::Muller2003 { steps } else { 3.0 * steps };
    // Setting up the particles and the process costs about a microsecond a particle.
    steps * (n / rate + per_step) + 1e-3 * scene.frame_count() as f64 + 1e-6 * n + 0.05
}

/// Peak resident memory of this process (Linux `VmHWM`), if known.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Where `bench` writes its report when asked to.
pub fn write_report(path: &Path, text: &str) -> Result<()> {
    let mut f = crate::output::AtomicFile::create(path)?;
    std::io::Write::write_all(&mut f, text.as_bytes()).with_context(|| format!("writing {}", path.display()))?;
    f.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    /// The time `bench accuracy --quick` announces stays within 3× of the 186 s it took on a
    /// 2-core machine (the machine's own swings are 2×): the model behind the estimate is not
    /// off by an order of magnitude.
    #[test]
    fn the_quick_accuracy_estimate_is_near_its_measured_time() {
        let (runs, seconds) = super::accuracy_estimate(true).unwrap();
        assert_eq!(runs, 30);
        assert!((186.0 / 3.0..186.0 * 3.0).contains(&seconds), "{seconds} s");
        let (_, full) = super::accuracy_estimate(false).unwrap();
        assert!(full > 5.0 * seconds, "the full run is the long one: {full} s");
    }
}
