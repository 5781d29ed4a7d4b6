//! Anti-aliased disc splatting into an RGB8 image, in parallel over bands of rows. Each
//! band paints the discs that touch it in the given order, so every pixel sees the same sequence
//! of blends whatever the thread count: the image is bit-identical for any pool.

use std::ops::Range;

use rayon::prelude::*;

use super::sphere::paint_sphere;
use super::stamp::{Pen, Placed, SUBPIXEL, Stamps, blend};
use crate::scene::Rgb;

/// Rows per parallel band.
const BAND: usize = 16;

/// One disc: centre in pixels (y down), radius in pixels, colour; for spheres also the depth
/// of the centre and the radius, both in world units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub x: f32,
    pub y: f32,
    pub radius: f32,
    pub rgb: Rgb,
    pub depth: f32,
    pub world_radius: f32,
}

/// How discs are painted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    Flat,
    /// Lit spheres (light direction in view space: x right, y up, z toward the viewer), tested
    /// against a depth buffer at their surface.
    Sphere {
        light: [f32; 3],
    },
}

/// Reusable binning buffers and the depth buffer.
#[derive(Debug, Default)]
pub struct Splatter {
    bins: Bins,
    depth: Vec<f32>,
    stamps: Option<Stamps>,
    placed: Vec<Placed>,
}

/// Discs binned by band: a counting sort of (band, disc) pairs that keeps disc order within
/// a band.
#[derive(Debug, Default)]
struct Bins {
    band_start: Vec<u32>,
    items: Vec<u32>,
    cursor: Vec<u32>,
}

impl Bins {
    /// Bins discs `0..n`, disc `i` into the bands `range(i)` (inclusive), if any.
    fn fill(&mut self, bands: usize, n: usize, range: impl Fn(usize) -> Option<(usize, usize)>) {
        self.band_start.clear();
        self.band_start.resize(bands + 1, 0);
        for i in 0..n {
            if let Some((b0, b1)) = range(i) {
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
        for i in 0..n {
            if let Some((b0, b1)) = range(i) {
                for b in b0..=b1 {
                    self.items[self.cursor[b] as usize] = i as u32;
                    self.cursor[b] += 1;
                }
            }
        }
    }

    /// The discs of band `b`, in order.
    fn band(&self, b: usize) -> &[u32] {
        &self.items[self.band_start[b] as usize..self.band_start[b + 1] as usize]
    }
}

/// How [`Splatter::paint`] spends threads; either way gives the same image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Threads {
    /// In parallel bands, when there are discs enough to repay the binning: the step loop
    /// waits for this frame.
    Pool,
    /// In order on this thread, no binning: for frames drawn beside the simulation, which keeps
    /// the other cores busy. Binning and band jobs cost the dam break's frames about a quarter
    /// more CPU than painting them in order.
    One,
}

/// Discs from which [`Threads::Pool`] paints in bands: at 10 000 discs (1024², two threads,
/// one idle) bands took 0.95 of the in-order time, at 3000 (512²) 1.5 times it.
const BANDED_FROM: usize = 10_000;

impl Splatter {
    /// Paints, in one thread, flat discs of one radius (pixels) given in slot order: slot `i`
    /// is painted `ids[i]`-th (the ids are `0..n`, each once), centred at `(xs[i], ys[i])`
    /// (NaN: not drawn) in `colours[i]`. The same image as [`Self::paint`] of the discs in id
    /// order, without making them: each is placed as its stamp straight away. Returns the
    /// rows it painted in (`y0..y1`, empty when none), so encoders can take the others as
    /// untouched; `None` (nothing painted) when the radius is too large for stamps.
    pub fn paint_flat_by_id(
        &mut self,
        rgb: &mut [u8],
        (width, height): (usize, usize),
        radius: f32,
        ids: &[u32],
        (xs, ys): (&[f32], &[f32]),
        colours: &[Rgb],
    ) -> Option<Range<usize>> {
        let stamps = Stamps::cached(&mut self.stamps, radius)?;
        let reach = reach(radius);
        let (w, h) = (width as f32, height as f32);
        self.placed.clear();
        // Ids are 0..n, or sparser once a timeline has added and removed particles.
        self.placed.resize(ids.iter().copied().max().map_or(0, |m| m as usize + 1), Placed::OFF);
        // The lowest and highest centre placed: the painted rows lie within `reach` of them.
        let (mut low, mut high) = (f32::INFINITY, f32::NEG_INFINITY);
        for (((&id, &x), &y), &colour) in ids.iter().zip(xs).zip(ys).zip(colours) {
            if reaches_image(x, y, reach, w, h) {
                self.placed[id as usize] = stamps.place_at(x, y, colour);
                (low, high) = (low.min(y), high.max(y));
            }
        }
        for p in self.placed.iter().filter(|p| p.stamp != Placed::OFF.stamp) {
            stamps.paint(rgb, width, 0, height, p);
        }
        if low > high {
            return Some(0..0);
        }
        // Saturating casts: a centre far past an edge gives 0 or the height; low ≤ high keeps
        // y0 ≤ y1.
        let y0 = floor_pos(low - reach).min(height);
        let y1 = (floor_pos(high + reach) + 1).min(height);
        Some(y0..y1)
    }

    /// Paints `discs` in order over `rgb` (`width × height`, 3 bytes a pixel).
    pub fn paint(
        &mut self,
        rgb: &mut [u8],
        width: usize,
        height: usize,
        discs: &[Disc],
        style: Style,
        threads: Threads,
    ) {
        let banded = threads == Threads::Pool && discs.len() >= BANDED_FROM;
        let bands = height.div_ceil(BAND);
        let on_screen = |d: &Disc| on_screen(d, width, height);
        if style == Style::Flat
            && let Some(first) = discs.first()
            && discs.iter().all(|d| d.radius.to_bits() == first.radius.to_bits())
            && let Some(stamps) = Stamps::cached(&mut self.stamps, first.radius)
        {
            // Each disc is placed once (its stamp and corner), and binned by the rows its stamp
            // covers.
            self.placed.clear();
            self.placed.extend(discs.iter().map(|d| match on_screen(d) {
                Some(_) => stamps.place(d),
                None => Placed::OFF,
            }));
            let placed = &self.placed;
            if !banded {
                for p in placed.iter().filter(|p| p.stamp != Placed::OFF.stamp) {
                    stamps.paint(rgb, width, 0, height, p);
                }
                return;
            }
            self.bins.fill(bands, placed.len(), |i| {
                stamps.rows_covered(&placed[i], height).map(|(y0, y1)| (y0 / BAND, (y1 - 1) / BAND))
            });
            let bins = &self.bins;
            rgb.par_chunks_mut(BAND * width * 3).with_max_len(1).enumerate().for_each(|(b, rows)| {
                let nrows = rows.len() / (width * 3);
                for &i in bins.band(b) {
                    stamps.paint(rows, width, b * BAND, nrows, &placed[i as usize]);
                }
            });
            return;
        }
        if style != Style::Flat {
            self.depth.clear();
            self.depth.resize(width * height, f32::INFINITY);
        }
        if !banded {
            for d in discs.iter().filter(|d| on_screen(d).is_some()) {
                match style {
                    Style::Flat => paint_disc(rgb, width, 0, height, d),
                    Style::Sphere { light } => paint_sphere(rgb, &mut self.depth, width, 0, height, d, light),
                }
            }
            return;
        }
        self.bins.fill(bands, discs.len(), |i| {
            on_screen(&discs[i]).map(|(y0, y1)| (floor_pos(y0) / BAND, floor_pos(y1).min(height - 1) / BAND))
        });
        let bins = &self.bins;
        match style {
            Style::Flat => rgb.par_chunks_mut(BAND * width * 3).with_max_len(1).enumerate().for_each(|(b, rows)| {
                let row0 = b * BAND;
                let nrows = rows.len() / (width * 3);
                for &i in bins.band(b) {
                    paint_disc(rows, width, row0, nrows, &discs[i as usize]);
                }
            }),
            Style::Sphere { light } => {
                rgb.par_chunks_mut(BAND * width * 3).zip(self.depth.par_chunks_mut(BAND * width)).enumerate().for_each(
                    |(b, (rows, depth))| {
                        let row0 = b * BAND;
                        let nrows = rows.len() / (width * 3);
                        for &i in bins.band(b) {
                            paint_sphere(rows, depth, width, row0, nrows, &discs[i as usize], light);
                        }
                    },
                )
            }
        }
    }
}

/// The rows `y0, y1` (fractional) a disc's reach spans, if it reaches the image: a NaN disc
/// does not.
#[inline(always)]
pub(super) fn on_screen(d: &Disc, width: usize, height: usize) -> Option<(f32, f32)> {
    let r = reach(d.radius);
    reaches_image(d.x, d.y, r, width as f32, height as f32).then_some((d.y - r, d.y + r))
}

/// Whether a disc at (x, y) of reach `r` touches a `width × height` image (a NaN centre
/// does not).
#[inline(always)]
pub(super) fn reaches_image(x: f32, y: f32, r: f32, width: f32, height: f32) -> bool {
    y + r >= 0.0 && y - r < height && x + r >= 0.0 && x - r < width
}

/// How far from its centre a disc of `radius` may touch pixels: its reach, and a sixteenth of
/// a pixel for a stamp's snapped centre.
#[inline(always)]
pub(super) fn reach(radius: f32) -> f32 {
    radius.max(0.5) + 0.5 + 1.0 / SUBPIXEL as f32
}

/// ⌊x⌋ for x ≥ 0 without a libm call (baseline x86-64 has no rounding instruction).
#[inline(always)]
pub(super) fn floor_pos(x: f32) -> usize {
    x.max(0.0) as usize
}

/// ⌊x⌋ for |x| < 2^23 (on-screen discs), likewise.
#[inline(always)]
pub(super) fn floor(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

/// ⌈x⌉ for x ≥ 0, likewise.
#[inline(always)]
pub(super) fn ceil_pos(x: f32) -> usize {
    let x = x.max(0.0);
    let t = x as usize;
    t + usize::from((t as f32) < x)
}

/// Coverage of a pixel at distance `d` from the centre: a one-pixel linear ramp across the edge,
/// in 8-bit fixed point. Discs smaller than a pixel are drawn at half a pixel with their
/// coverage scaled by area. Each row visits only the pixels the disc can touch, and pixels wholly
/// inside skip the square root.
#[inline]
fn paint_disc(rows: &mut [u8], width: usize, row0: usize, nrows: usize, disc: &Disc) {
    let pen = Pen::new(disc.radius);
    let reach = pen.reach;
    let y0 = floor_pos(disc.y - reach).max(row0);
    let y1 = ceil_pos(disc.y + reach).min(row0 + nrows);
    let src = disc.rgb.map(i32::from);
    for py in y0..y1 {
        let dy = py as f32 + 0.5 - disc.y;
        let dy2 = dy * dy;
        let half = (reach * reach - dy2).max(0.0).sqrt();
        let x0 = floor_pos(disc.x - half);
        let x1 = ceil_pos(disc.x + half).min(width);
        if x0 >= x1 {
            continue;
        }
        let row = (py - row0) * width * 3;
        // Pixel x as f32 counts exactly (x < 2^24), so dx is what `px as f32 + 0.5 - disc.x` is.
        let mut fx = x0 as f32;
        for p in rows[row + x0 * 3..row + x1 * 3].as_chunks_mut::<3>().0 {
            *p = blend(*p, src, pen.cover(fx + 0.5 - disc.x, dy2));
            fx += 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_area_and_centre_colour() {
        let (w, h) = (64, 64);
        let mut img = vec![0u8; w * h * 3];
        let disc = Disc { x: 32.0, y: 30.0, radius: 10.0, rgb: [255, 255, 255], depth: 0.0, world_radius: 0.0 };
        Splatter::default().paint(&mut img, w, h, &[disc], Style::Flat, Threads::One);
        let covered: f64 = img.chunks(3).map(|p| f64::from(p[0]) / 255.0).sum();
        let area = std::f64::consts::PI * 100.0;
        // The linear edge ramp integrates to the disc area up to a fraction of a pixel per
        // unit of perimeter; 1 % of 314 px² allows for the u8 rounding along the edge.
        assert!((covered - area).abs() < 0.01 * area, "{covered} vs {area}");
        assert_eq!(&img[(30 * w + 32) * 3..(30 * w + 32) * 3 + 3], &[255, 255, 255]);
    }

    #[test]
    fn stamps_match_exact_discs_within_their_snapping() {
        // Small discs (the usual 2D frame) take the stamp path; each one alone on black is
        // compared with the exact per-pixel path. The centre snaps by at most 1/32 pixel per
        // axis, so a pixel's distance moves by at most √2/32 px and its coverage by at most
        // 256·√2/32 ≈ 11.3 of 256: a channel of 255 by at most 12 after rounding.
        let (w, h) = (48, 40);
        let mut state = 7u32;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32
        };
        for radius in [0.3f32, 1.7, 3.2, 6.4] {
            for _ in 0..40 {
                // Centres anywhere, including across the image and band edges.
                let disc = Disc {
                    x: -3.0 + 54.0 * rnd(),
                    y: -3.0 + 46.0 * rnd(),
                    radius,
                    rgb: [255, 255, 255],
                    depth: 0.0,
                    world_radius: 0.0,
                };
                let mut stamped = vec![0u8; w * h * 3];
                let mut splatter = Splatter::default();
                splatter.paint(&mut stamped, w, h, &[disc], Style::Flat, Threads::One);
                assert!(splatter.stamps.is_some(), "radius {radius} is stamped");
                let mut exact = vec![0u8; w * h * 3];
                for (b, rows) in exact.chunks_mut(BAND * w * 3).enumerate() {
                    paint_disc(rows, w, b * BAND, rows.len() / (w * 3), &disc);
                }
                let worst = stamped.iter().zip(&exact).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
                assert!(worst <= 12, "radius {radius} at ({}, {}): differs by {worst}", disc.x, disc.y);
                let sum = |img: &[u8]| img.iter().step_by(3).map(|&v| f64::from(v)).sum::<f64>();
                // The covered area moves by at most the perimeter times the shift (and a pixel
                // of rounding).
                let perimeter = 2.0 * std::f64::consts::PI * f64::from(radius.max(0.5) + 0.5);
                let bound = 255.0 * (perimeter * std::f64::consts::SQRT_2 / 32.0 + 1.0);
                assert!((sum(&stamped) - sum(&exact)).abs() <= bound, "radius {radius}: area");
            }
        }
    }

    #[test]
    fn later_discs_paint_over_earlier_ones_and_clip_at_the_edges() {
        let (w, h) = (40, 40);
        let mut img = vec![0u8; w * h * 3];
        let discs = [
            Disc { x: 20.0, y: 16.0, radius: 6.0, rgb: [255, 0, 0], depth: 0.0, world_radius: 0.0 },
            Disc { x: 20.0, y: 16.0, radius: 3.0, rgb: [0, 0, 255], depth: 0.0, world_radius: 0.0 },
            Disc { x: -2.0, y: 39.0, radius: 4.0, rgb: [0, 255, 0], depth: 0.0, world_radius: 0.0 },
            Disc { x: f32::NAN, y: 0.0, radius: 4.0, rgb: [0, 255, 0], depth: 0.0, world_radius: 0.0 },
        ];
        // Four discs, too few for bands: they paint in order; the bands are covered by
        // `banded_and_in_order_painting_give_the_same_image`.
        Splatter::default().paint(&mut img, w, h, &discs, Style::Flat, Threads::Pool);
        let px = |x: usize, y: usize| &img[(y * w + x) * 3..(y * w + x) * 3 + 3];
        assert_eq!(px(20, 15), &[0, 0, 255], "later disc on top");
        assert_eq!(px(20, 12), &[255, 0, 0]);
        assert_eq!(px(0, 39), &[0, 255, 0], "clipped at the image corner");
    }

    #[test]
    fn discs_placed_by_id_paint_as_the_discs_in_id_order() {
        // Slots in a shuffled order of ids, some centres off the image and one NaN: the stamps
        // must land in id order, as `paint` draws the discs sorted by id.
        let (w, h) = (97usize, 64usize);
        let mut noise = crate::shared::test_noise(5);
        let n = 600;
        let mut ids: Vec<u32> = (0..n as u32).collect();
        for k in (1..n).rev() {
            ids.swap(k, noise() as usize % (k + 1));
        }
        let centre = |i: usize| -> Option<(f32, f32, Rgb)> {
            match i {
                3 => None,
                7 => Some((f32::NAN, 5.0, [1, 2, 3])),
                8 => Some((5.0, f32::INFINITY, [1, 2, 3])),
                _ => Some((
                    (i * 7919 % 1000) as f32 / 1000.0 * (w as f32 + 16.0) - 8.0,
                    (i * 104_729 % 1000) as f32 / 1000.0 * (h as f32 + 16.0) - 8.0,
                    [(i * 37) as u8, (i * 11) as u8, (255 - i % 256) as u8],
                )),
            }
        };
        let radius = 2.3;
        // Not drawn: a NaN centre.
        let (xs, ys, colours): (Vec<f32>, Vec<f32>, Vec<Rgb>) =
            (0..n).map(|i| centre(i).unwrap_or((f32::NAN, f32::NAN, [0; 3]))).collect();
        let mut by_id = vec![9u8; w * h * 3];
        let rows = Splatter::default().paint_flat_by_id(&mut by_id, (w, h), radius, &ids, (&xs, &ys), &colours);
        let rows = rows.expect("stamps for this radius");
        let mut discs = vec![Disc { x: f32::NAN, y: f32::NAN, radius, rgb: [0; 3], depth: 0.0, world_radius: 0.0 }; n];
        for (i, &id) in ids.iter().enumerate() {
            if let Some((x, y, rgb)) = centre(i) {
                discs[id as usize] = Disc { x, y, radius, rgb, depth: 0.0, world_radius: 0.0 };
            }
        }
        let mut in_order = vec![9u8; w * h * 3];
        Splatter::default().paint(&mut in_order, w, h, &discs, Style::Flat, Threads::One);
        assert!(in_order.iter().any(|&c| c != 9), "something painted");
        assert!(by_id == in_order, "placing by id differs from painting in id order");
        assert_eq!(rows, 0..h, "discs past the top and bottom edges");
        // Discs in a band across the middle: every changed row lies in the rows reported
        // painted, which end near where the changes do (within the discs' reach of their
        // centres, so the faint edge rows that blend to the same bytes leave a row or two).
        let band: Vec<f32> = ys.iter().map(|y| 40.0 + y.rem_euclid(50.0)).collect();
        let mut banded = vec![9u8; w * h * 3];
        let rows = Splatter::default().paint_flat_by_id(&mut banded, (w, h), radius, &ids, (&xs, &band), &colours);
        let rows = rows.expect("stamps for this radius");
        let stride = w * 3;
        let changed: Vec<usize> = (0..h).filter(|&y| banded[y * stride..][..stride].iter().any(|&c| c != 9)).collect();
        let (first, last) = (changed[0], changed[changed.len() - 1]);
        assert!(rows.start <= first && last < rows.end, "{rows:?} misses rows {first}..={last}");
        assert!(first - rows.start <= 2 && rows.end - 1 - last <= 2, "{rows:?} is wider than {first}..={last}");
        assert!(first >= 35 && last <= 95, "the band is where it was put: {first}..={last}");
        // Discs all off the image paint no row.
        let far = vec![-1000.0f32; n];
        let none = Splatter::default().paint_flat_by_id(&mut by_id, (w, h), radius, &ids, (&far, &far), &colours);
        assert_eq!(none.map(|r| r.is_empty()), Some(true));
        // A radius too large for stamps is left to `paint`.
        assert!(Splatter::default().paint_flat_by_id(&mut by_id, (w, h), 40.0, &ids, (&xs, &ys), &colours).is_none());
    }

    #[test]
    fn banded_and_in_order_painting_give_the_same_image() {
        // Enough discs for bands, scattered over the image and past its edges: stamps (one
        // radius), exact discs (mixed radii) and depth-tested spheres.
        let (w, h) = (203usize, 150usize);
        let mut noise = crate::shared::test_noise(7);
        let mut unit = move || (noise() % 10_000) as f32 / 10_000.0;
        let mut scatter = |n: usize, radius: &mut dyn FnMut(usize) -> f32| -> Vec<Disc> {
            (0..n)
                .map(|i| Disc {
                    x: unit() * (w as f32 + 20.0) - 10.0,
                    y: unit() * (h as f32 + 20.0) - 10.0,
                    radius: radius(i),
                    rgb: [(i * 37) as u8, (i * 11) as u8, (255 - i % 256) as u8],
                    depth: unit(),
                    world_radius: 0.01,
                })
                .collect()
        };
        let stamped = scatter(BANDED_FROM, &mut |_| 1.7);
        let mixed = scatter(BANDED_FROM, &mut |i| [0.4, 2.5, 9.0][i % 3]);
        let light = [-0.45, 0.55, 0.70];
        for (discs, style) in [(&stamped, Style::Flat), (&mixed, Style::Flat), (&mixed, Style::Sphere { light })] {
            let paint = |threads| {
                let mut img = vec![9u8; w * h * 3];
                Splatter::default().paint(&mut img, w, h, discs, style, threads);
                img
            };
            let banded = paint(Threads::Pool);
            assert!(banded.iter().any(|&c| c != 9), "{style:?}: something painted");
            assert!(banded == paint(Threads::One), "{style:?}: in order differs from banded");
        }
    }

    #[test]
    fn spheres_intersect_by_depth_and_are_lit_from_the_light() {
        let (w, h) = (40, 40);
        let mut img = vec![0u8; w * h * 3];
        // A far red sphere painted after a near blue one: the depth test keeps blue in front
        // where they overlap, and each is brighter on the lit (upper left) side.
        let near = Disc { x: 16.0, y: 20.0, radius: 8.0, rgb: [0, 0, 255], depth: 1.0, world_radius: 0.1 };
        let far = Disc { x: 24.0, y: 20.0, radius: 8.0, rgb: [255, 0, 0], depth: 2.0, world_radius: 0.1 };
        let light = [-0.5, 0.5, 0.707];
        Splatter::default().paint(&mut img, w, h, &[near, far], Style::Sphere { light }, Threads::One);
        let px = |x: usize, y: usize| &img[(y * w + x) * 3..(y * w + x) * 3 + 3];
        assert!(px(20, 20)[2] > px(20, 20)[0], "the near sphere covers the overlap: {:?}", px(20, 20));
        assert!(px(28, 20)[0] > 0, "the far sphere shows beyond the near one");
        assert!(px(13, 16)[2] > px(19, 24)[2], "lit side brighter: {:?} vs {:?}", px(13, 16), px(19, 24));
    }
}
