//! Animated GIF, frame delays matching the scene's fps. GIF delays are whole hundredths of a
//! second, so each frame's delay is rounded from the exact frame times: at 30 fps the delays run
//! 3, 4, 3, 3, 4, 3, … and the animation keeps real time over its length.

use std::path::Path;

use super::{AtomicFile, OutputError};
use crate::render::Image;

pub struct GifWriter {
    encoder: gif::Encoder<AtomicFile>,
    fps: f64,
    frames: u64,
    path: std::path::PathBuf,
}

impl GifWriter {
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, OutputError> {
        let file = AtomicFile::create(path)?;
        let (w, h) = (u16::try_from(width), u16::try_from(height));
        let (Ok(w), Ok(h)) = (w, h) else {
            return Err(OutputError::new(
                "GIF is limited to 65535 pixels a side:",
                path,
                std::io::Error::other("image too large"),
            ));
        };
        let mut encoder = gif::Encoder::new(file, w, h, &[]).map_err(|e| gif_error(path, e))?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(|e| gif_error(path, e))?;
        Ok(Self { encoder, fps, frames: 0, path: path.to_owned() })
    }

    pub fn add_frame(&mut self, image: &Image) -> Result<(), OutputError> {
        // NeuQuant palette per frame; speed 10 is the crate's recommended trade-off.
        let mut frame = gif::Frame::from_rgb_speed(image.width as u16, image.height as u16, &image.rgb, 10);
        frame.delay = delay(self.fps, self.frames);
        self.encoder.write_frame(&frame).map_err(|e| gif_error(&self.path, e))?;
        self.frames += 1;
        Ok(())
    }

    /// Writes the trailer and renames the file into place: the GIF is playable from here on.
    pub fn finish(self) -> Result<(), OutputError> {
        let path = self.path.clone();
        let file = self.encoder.into_inner().map_err(|e| gif_error(&path, e))?;
        file.commit()
    }
}

/// Centiseconds that frame `k` stays on screen at `fps`.
fn delay(fps: f64, k: u64) -> u16 {
    let at = |k: u64| (k as f64 * 100.0 / fps).round() as u64;
    (at(k + 1) - at(k)).clamp(1, u64::from(u16::MAX)) as u16
}

fn gif_error(path: &Path, e: gif::EncodingError) -> OutputError {
    match e {
        gif::EncodingError::Io(io) => OutputError::new("cannot write GIF", path, io),
        other => OutputError::new("cannot encode GIF", path, std::io::Error::other(other)),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn delays_keep_real_time() {
        let delays: Vec<u16> = (0..30).map(|k| super::delay(30.0, k)).collect();
        assert_eq!(delays.iter().map(|&d| u32::from(d)).sum::<u32>(), 100);
        assert!(delays.iter().all(|&d| d == 3 || d == 4), "{delays:?}");
        assert_eq!(super::delay(1000.0, 0), 1, "faster than GIF allows: one centisecond");
    }
}
