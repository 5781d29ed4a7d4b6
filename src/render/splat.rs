//! Anti-aliased disc splatting into an opaque RGBA8 image, in parallel over bands of rows. Each
//! band paints the discs that touch it in the given order, so every pixel sees the same sequence
//! of blends whatever the thread count: the image is bit-identical for any pool.

use rayon::prelude::*;

use crate::scene::Rgb;

/// Rows per parallel band.
const BAND: usize = 16;

/// One disc: centre in pixels (y down), radius in pixels, colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub x: f32,
    pub y: f32,
    pub radius: f32,
    pub rgb: Rgb,
}

/// Reusable binning buffers.
#[derive(Debug, Default)]
pub struct Splatter {
    band_start: Vec<u32>,
    items: Vec<u32>,
    cursor: Vec<u32>,
}

impl Splatter {
    /// Paints `discs` in order over `rgba` (`width × height`, 4 bytes a pixel, alpha 255).
    pub fn paint(&mut self, rgba: &mut [u8], width: usize, height: usize, discs: &[Disc]) {
        let bands = height.div_ceil(BAND);
        let span = |d: &Disc| -> Option<(usize, usize)> {
            let r = d.radius.max(0.5) + 0.5;
            let (y0, y1) = (d.y - r, d.y + r);
            let (x0, x1) = (d.x - r, d.x + r);
            if !(y1 >= 0.0 && y0 < height as f32 && x1 >= 0.0 && x0 < width as f32) {
                return None; // off screen, or NaN
            }
            let b0 = (y0.max(0.0) as usize) / BAND;
            let b1 = ((y1 as usize).min(height - 1)) / BAND;
            Some((b0, b1))
        };
        // Counting sort of (band, disc) pairs, keeping disc order within a band.
        self.band_start.clear();
        self.band_start.resize(bands + 1, 0);
        for d in discs {
            if let Some((b0, b1)) = span(d) {
                for b in b0..=b1 {
                    self.band_start[b + 1] += 1;
                }
            }
        }
        for b in 0..bands {
            self.band_start[b + 1] += self.band_start[b];
        }
        self.items.resize(self.band_start[bands] as usize, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.band_start[..bands]);
        for (i, d) in discs.iter().enumerate() {
            if let Some((b0, b1)) = span(d) {
                for b in b0..=b1 {
                    self.items[self.cursor[b] as usize] = i as u32;
                    self.cursor[b] += 1;
                }
            }
        }
        let (band_start, items) = (&self.band_start, &self.items);
        rgba.par_chunks_mut(BAND * width * 4).enumerate().for_each(|(b, rows)| {
            let row0 = b * BAND;
            let nrows = rows.len() / (width * 4);
            for &i in &items[band_start[b] as usize..band_start[b + 1] as usize] {
                paint_disc(rows, width, row0, nrows, &discs[i as usize]);
            }
        });
    }
}

/// Coverage of a pixel at distance `d` from the centre: a one-pixel linear ramp across the edge.
/// Discs smaller than a pixel are drawn at half a pixel with their alpha scaled by area.
#[inline]
fn paint_disc(rows: &mut [u8], width: usize, row0: usize, nrows: usize, disc: &Disc) {
    let r = disc.radius.max(0.5);
    let alpha = (disc.radius / r).powi(2);
    let reach = r + 0.5;
    let x0 = ((disc.x - reach).floor().max(0.0)) as usize;
    let x1 = ((disc.x + reach).ceil().min(width as f32)) as usize;
    let y0 = ((disc.y - reach).floor().max(row0 as f32)) as usize;
    let y1 = ((disc.y + reach).ceil().min((row0 + nrows) as f32)) as usize;
    let src = [f32::from(disc.rgb[0]), f32::from(disc.rgb[1]), f32::from(disc.rgb[2])];
    for py in y0..y1 {
        let dy = py as f32 + 0.5 - disc.y;
        let row = &mut rows[(py - row0) * width * 4..(py - row0 + 1) * width * 4];
        for px in x0..x1 {
            let dx = px as f32 + 0.5 - disc.x;
            let d = (dx * dx + dy * dy).sqrt();
            let cover = (r + 0.5 - d).clamp(0.0, 1.0) * alpha;
            if cover <= 0.0 {
                continue;
            }
            let p = &mut row[px * 4..px * 4 + 3];
            for c in 0..3 {
                let dst = f32::from(p[c]);
                p[c] = (dst + (src[c] - dst) * cover).round() as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_area_and_centre_colour() {
        let (w, h) = (64, 64);
        let mut img = vec![0u8; w * h * 4];
        let disc = Disc { x: 32.0, y: 30.0, radius: 10.0, rgb: [255, 255, 255] };
        Splatter::default().paint(&mut img, w, h, &[disc]);
        let covered: f64 = img.chunks(4).map(|p| f64::from(p[0]) / 255.0).sum();
        let area = std::f64::consts::PI * 100.0;
        // The linear edge ramp integrates to the disc area up to a fraction of a pixel per
        // unit of perimeter; 1 % of 314 px² allows for the u8 rounding along the edge.
        assert!((covered - area).abs() < 0.01 * area, "{covered} vs {area}");
        assert_eq!(&img[(30 * w + 32) * 4..(30 * w + 32) * 4 + 3], &[255, 255, 255]);
    }

    #[test]
    fn discs_crossing_bands_and_edges_paint_in_order() {
        let (w, h) = (40, 40);
        let mut img = vec![0u8; w * h * 4];
        let discs = [
            Disc { x: 20.0, y: 16.0, radius: 6.0, rgb: [255, 0, 0] },
            Disc { x: 20.0, y: 16.0, radius: 3.0, rgb: [0, 0, 255] },
            Disc { x: -2.0, y: 39.0, radius: 4.0, rgb: [0, 255, 0] },
            Disc { x: f32::NAN, y: 0.0, radius: 4.0, rgb: [0, 255, 0] },
        ];
        Splatter::default().paint(&mut img, w, h, &discs);
        let px = |x: usize, y: usize| &img[(y * w + x) * 4..(y * w + x) * 4 + 3];
        assert_eq!(px(20, 15), &[0, 0, 255], "later disc on top, across the band edge at row 16");
        assert_eq!(px(20, 12), &[255, 0, 0]);
        assert_eq!(px(0, 39), &[0, 255, 0], "clipped at the image corner");
    }
}
