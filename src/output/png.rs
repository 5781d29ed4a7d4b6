//! PNG frames (RGB8), through the `image` crate's encoder.

use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::{AtomicFile, OutputError};
use crate::render::Image;

pub fn write(path: &Path, image: &Image) -> Result<(), OutputError> {
    let mut file = AtomicFile::create(path)?;
    // Fast compression and the Sub filter: frames are many and large. Measured on the 181 dam
    // break frames (medians of 15): Sub 0.32 ms a frame and 51 KB, Up 0.34 ms and 52 KB, no
    // filter 0.31 ms and 55 KB; adaptive filtering saved 3 % of size for 1.7 times the time.
    PngEncoder::new_with_quality(file.writer(), CompressionType::Fast, FilterType::Sub)
        .write_image(&image.rgb, image.width, image.height, image::ExtendedColorType::Rgb8)
        .map_err(|e| OutputError::new("cannot encode PNG", path, std::io::Error::other(e)))?;
    file.commit()
}

/// Reads a PNG as RGB8 (for golden tests and tools).
pub fn read(path: &Path) -> Result<Image, OutputError> {
    let img =
        image::open(path).map_err(|e| OutputError::new("cannot read PNG", path, std::io::Error::other(e)))?.to_rgb8();
    Ok(Image { width: img.width(), height: img.height(), rgb: img.into_raw() })
}
