//! `liquidlight bench`: accuracy (validation cases, error against run time), speed (whole
//! processes timed from outside) and stability (the largest stable time step across stiffness,
//! viscosity, integrator and solver).

mod accuracy;
mod speed;
mod stability;

use std::path::Path;

use anyhow::{Context, Result};

pub use accuracy::{AccuracyOptions, accuracy, default_out_dir as accuracy_default_dir};
pub use speed::{SpeedOptions, speed};
pub use stability::{StabilityOptions, default_out_dir as stability_default_dir, stability};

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
