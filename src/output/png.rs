//! PNG frames (RGB8), through the `image` crate's encoder.

use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use super::{AtomicFile, OutputError};
use crate::render::Image;

pub fn write(path: &Path, image: &Image) -> Result<(), OutputError> {
    let mut file = AtomicFile::create(path)?;
    // Fast compression: frames are many and large; a few percent of size is not worth the time.
    PngEncoder::new_with_quality(file.writer(), CompressionType::Fast, FilterType::Adaptive)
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
