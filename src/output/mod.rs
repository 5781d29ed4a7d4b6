//! Writing results: PNG frames, an animated GIF, CSV particle dumps. Every file is written under
//! a temporary name and renamed when complete, so an interrupted run never leaves a truncated
//! file. Encoding runs on its own thread behind a bounded queue ([`OutputThread`]), so the
//! simulation goes on while frames are compressed and memory stays flat.

mod atomic;
pub mod csv;
pub mod gif;
mod lzw;
pub mod png;

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use crate::render::Image;

pub use atomic::AtomicFile;

/// An I/O failure with the path it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{action} {}: {source}", path.display())]
pub struct OutputError {
    pub action: &'static str,
    pub path: PathBuf,
    #[source]
    pub source: std::io::Error,
}

impl OutputError {
    pub fn new(action: &'static str, path: &Path, source: std::io::Error) -> Self {
        Self { action, path: path.to_owned(), source }
    }
}

/// Where a run's outputs go; `None` skips that output (and the work behind it).
#[derive(Clone, Debug, Default)]
pub struct OutputPlan {
    pub png_dir: Option<PathBuf>,
    pub gif: Option<PathBuf>,
    pub csv_dir: Option<PathBuf>,
    /// Also count neighbours at the end of the run (benchmarks report it).
    pub measure_neighbours: bool,
    /// Replace outputs of an earlier run (`--force`): its frame files are removed first, so
    /// none is left stale; otherwise existing outputs are refused.
    pub overwrite: bool,
}

impl OutputPlan {
    pub fn wants_images(&self) -> bool {
        self.png_dir.is_some() || self.gif.is_some()
    }

    /// Creates the folders and proves they are writable before any simulation time is spent,
    /// and refuses (or, with `overwrite`, clears) the outputs of an earlier run.
    pub fn prepare(&self) -> Result<(), OutputError> {
        for (dir, ext) in [(&self.png_dir, "png"), (&self.csv_dir, "csv")] {
            let Some(dir) = dir else { continue };
            let old = earlier_frames(dir, ext);
            if old.is_empty() {
                continue;
            }
            if !self.overwrite {
                return Err(OutputError::new(
                    "refusing to overwrite",
                    dir,
                    std::io::Error::new(
                        std::io::ErrorKind::AlreadyExists,
                        format!(
                            "it holds {} frame_*.{ext} files of an earlier run; add --force to replace them",
                            old.len()
                        ),
                    ),
                ));
            }
            for f in old {
                std::fs::remove_file(&f).map_err(|e| OutputError::new("cannot remove old frame", &f, e))?;
            }
        }
        if let Some(gif) = &self.gif
            && gif.exists()
            && !self.overwrite
        {
            return Err(OutputError::new(
                "refusing to overwrite",
                gif,
                std::io::Error::new(std::io::ErrorKind::AlreadyExists, "it exists; add --force to replace it"),
            ));
        }
        let gif_dir = self.gif.as_ref().map(|g| match g.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        });
        for dir in [&self.png_dir, &gif_dir, &self.csv_dir].into_iter().flatten() {
            std::fs::create_dir_all(dir).map_err(|e| OutputError::new("cannot create folder", dir, e))?;
            let probe = dir.join(".liquidlight-write-test");
            std::fs::write(&probe, b"").map_err(|e| OutputError::new("cannot write in folder", dir, e))?;
            let _ = std::fs::remove_file(&probe);
        }
        Ok(())
    }
}

/// One frame's particle dump, in id order: `columns` floats per particle then its fluid.
#[derive(Debug)]
pub struct Dump {
    pub time: f64,
    pub dimensions: usize,
    /// Per particle: position, velocity, density (2·dim + 1 values).
    pub values: Vec<f32>,
    pub fluids: Vec<u16>,
}

enum Job {
    Frame(u64, Image),
    Dump(u64, Dump),
}

/// What the output thread wrote.
#[derive(Debug, Default, Clone, Copy)]
pub struct OutputStats {
    pub pngs: u64,
    pub gif_frames: u64,
    pub dumps: u64,
    /// Seconds the thread spent encoding and writing.
    pub busy_s: f64,
    /// Of which: PNG frames, GIF frames (quantising and compressing), CSV dumps.
    pub png_s: f64,
    pub gif_s: f64,
    pub csv_s: f64,
}

/// The encoder thread and the queue that feeds it.
pub struct OutputThread {
    tx: Option<SyncSender<Job>>,
    handle: Option<JoinHandle<Result<OutputStats, OutputError>>>,
    /// Frame buffers the thread is done with, for the renderer to draw into again.
    spare: Receiver<Vec<u8>>,
}

impl OutputThread {
    /// Starts the thread; `fps` sets the GIF frame delays, `size` its dimensions and `colours`
    /// its palette.
    pub fn spawn(plan: OutputPlan, fps: f64, size: (u32, u32), colours: gif::FrameColours) -> Self {
        // Two frames in flight: enough to overlap encoding with simulation, little memory.
        let (tx, rx) = sync_channel(2);
        let (spare_tx, spare) = sync_channel(4);
        let handle = std::thread::Builder::new()
            .name("liquidlight-output".into())
            .spawn(move || writer_loop(rx, spare_tx, plan, fps, size, colours))
            .expect("cannot start the output thread");
        Self { tx: Some(tx), handle: Some(handle), spare }
    }

    /// A frame buffer to render into again, if the thread has one to spare.
    pub fn spare_buffer(&self) -> Option<Vec<u8>> {
        self.spare.try_recv().ok()
    }

    pub fn frame(&mut self, index: u64, image: Image) -> Result<(), OutputError> {
        self.send(Job::Frame(index, image))
    }

    pub fn dump(&mut self, index: u64, dump: Dump) -> Result<(), OutputError> {
        self.send(Job::Dump(index, dump))
    }

    fn send(&mut self, job: Job) -> Result<(), OutputError> {
        if let Some(Ok(())) = self.tx.as_ref().map(|tx| tx.send(job)) {
            return Ok(());
        }
        // The thread has stopped, which it only does on an error: report that error.
        drop(self.tx.take());
        let result = match self.handle.take().map(|h| h.join()) {
            Some(Ok(result)) => result,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Ok(OutputStats::default()),
        };
        Err(result.err().unwrap_or_else(|| {
            OutputError::new("output thread stopped", Path::new("."), std::io::Error::other("no error reported"))
        }))
    }

    /// Waits for everything queued to be written, finalises the GIF, and reports.
    pub fn finish(mut self) -> Result<OutputStats, OutputError> {
        drop(self.tx.take());
        match self.handle.take().map(|h| h.join()) {
            Some(Ok(result)) => result,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Ok(OutputStats::default()),
        }
    }
}

impl Drop for OutputThread {
    fn drop(&mut self) {
        drop(self.tx.take());
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn writer_loop(
    rx: Receiver<Job>,
    spare: SyncSender<Vec<u8>>,
    plan: OutputPlan,
    fps: f64,
    size: (u32, u32),
    colours: gif::FrameColours,
) -> Result<OutputStats, OutputError> {
    let mut stats = OutputStats::default();
    let mut gif = match &plan.gif {
        Some(path) => Some(gif::GifWriter::create(path, size.0, size.1, fps, colours)?),
        None => None,
    };
    for job in rx {
        let start = std::time::Instant::now();
        match job {
            Job::Frame(index, image) => {
                if let Some(dir) = &plan.png_dir {
                    let t = std::time::Instant::now();
                    png::write(&dir.join(frame_name(index, "png")), &image)?;
                    stats.pngs += 1;
                    stats.png_s += t.elapsed().as_secs_f64();
                }
                if let Some(g) = gif.as_mut() {
                    let t = std::time::Instant::now();
                    g.add_frame(&image)?;
                    stats.gif_frames += 1;
                    stats.gif_s += t.elapsed().as_secs_f64();
                }
                // Back to the renderer; if it has enough spares already, just drop it.
                let _ = spare.try_send(image.rgb);
            }
            Job::Dump(index, dump) => {
                if let Some(dir) = &plan.csv_dir {
                    let t = std::time::Instant::now();
                    csv::write(&dir.join(frame_name(index, "csv")), &dump)?;
                    stats.dumps += 1;
                    stats.csv_s += t.elapsed().as_secs_f64();
                }
            }
        }
        stats.busy_s += start.elapsed().as_secs_f64();
    }
    if let Some(g) = gif {
        let start = std::time::Instant::now();
        g.finish()?;
        stats.busy_s += start.elapsed().as_secs_f64();
    }
    Ok(stats)
}

/// The `frame_*.EXT` files in `dir` (none if it does not exist).
fn earlier_frames(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            name.starts_with("frame_") && name.ends_with(&format!(".{ext}"))
        })
        .collect()
}

/// `frame_00042.png`: five digits, more when needed.
pub fn frame_name(index: u64, ext: &str) -> String {
    format!("frame_{index:05}.{ext}")
}
