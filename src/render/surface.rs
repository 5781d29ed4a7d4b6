//! Liquid surfaces in 2D: the SPH colour field c(x) = Σ (m/ρ) W is sampled on a grid, its
//! iso-contour at `surface_level` is traced by marching squares, and the closed contours are
//! filled (even-odd, anti-aliased, through a tiny-skia mask) in the scene's colour mode, taken
//! per pixel from the interpolated field: density colouring becomes a smooth gradient.
//!
//! Marching squares: crossings on cell edges by linear interpolation; a saddle cell (two
//! diagonal corners inside) is resolved by its centre value, the mean of its corners: if that
//! is inside, the two inside corners connect through the cell. The sample grid reaches h plus
//! two cells past the particles, so the field is zero on its border and every contour closes.

use std::ops::Range;

use rayon::prelude::*;
use tiny_skia::{FillRule, Mask, PathBuilder, Stroke, Transform};

use super::camera::Camera;
use super::colour::ColourMap;
use crate::scene::Rgb;
use crate::sim::field::{NodeGrid, SampledField};
use crate::sim::{ParticleView, Vector};

/// One contour: node coordinates (i, j as floats), closed unless it reached the grid's edge.
pub type Contour = Vec<[f32; 2]>;

/// Edge ids: horizontal edge from node (i, j) to (i+1, j) is 2·(j·nx + i), vertical edge from
/// (i, j) to (i, j+1) is 2·(j·nx + i) + 1.
fn h_edge(i: usize, j: usize, nx: usize) -> u32 {
    (2 * (j * nx + i)) as u32
}
fn v_edge(i: usize, j: usize, nx: usize) -> u32 {
    (2 * (j * nx + i) + 1) as u32
}

/// The iso-contours at `level` of a field of `nx × ny` nodes (row-major, i fastest).
pub fn marching_squares(field: &[f32], nx: usize, ny: usize, level: f32) -> Vec<Contour> {
    assert_eq!(field.len(), nx * ny);
    if nx < 2 || ny < 2 {
        return Vec::new();
    }
    let f = |i: usize, j: usize| field[j * nx + i];
    let inside: Vec<u8> = field.iter().map(|&v| u8::from(v >= level)).collect();
    // Segments as pairs of crossed edges, row by row (in order: deterministic).
    let segments: Vec<[u32; 2]> = (0..ny - 1)
        .into_par_iter()
        .flat_map_iter(|j| {
            let (below, above) = (&inside[j * nx..(j + 1) * nx], &inside[(j + 1) * nx..(j + 2) * nx]);
            let mut row = Vec::new();
            for i in 0..nx - 1 {
                let case = below[i] | below[i + 1] << 1 | above[i + 1] << 2 | above[i] << 3;
                if case == 0 || case == 15 {
                    continue;
                }
                // Cell edges: bottom, right, top, left.
                let e = [h_edge(i, j, nx), v_edge(i + 1, j, nx), h_edge(i, j + 1, nx), v_edge(i, j, nx)];
                let centre_inside = || (f(i, j) + f(i + 1, j) + f(i + 1, j + 1) + f(i, j + 1)) * 0.25 >= level;
                let mut seg = |a: usize, b: usize| row.push([e[a], e[b]]);
                match case {
                    1 | 14 => seg(3, 0),
                    2 | 13 => seg(0, 1),
                    3 | 12 => seg(3, 1),
                    4 | 11 => seg(1, 2),
                    6 | 9 => seg(0, 2),
                    7 | 8 => seg(2, 3),
                    // Corners 0 and 2 inside, or 1 and 3 with the centre outside.
                    5 | 10 if (case == 5) == centre_inside() => {
                        seg(0, 1);
                        seg(2, 3);
                    }
                    _ => {
                        seg(3, 0);
                        seg(1, 2);
                    }
                }
            }
            row
        })
        .collect();
    // Where each edge's crossing lies.
    let point = |edge: u32| -> [f32; 2] {
        let k = (edge / 2) as usize;
        let (i, j) = (k % nx, k / nx);
        let (a, b, di, dj) =
            if edge.is_multiple_of(2) { (f(i, j), f(i + 1, j), 1.0, 0.0) } else { (f(i, j), f(i, j + 1), 0.0, 1.0) };
        let t = if a == b { 0.5 } else { ((level - a) / (b - a)).clamp(0.0, 1.0) };
        [i as f32 + t * di, j as f32 + t * dj]
    };
    // Segment ends (end e of segment e / 2) sorted by edge: the two ends on one edge (one at
    // the grid's border) become neighbours, and `partner` links them.
    let mut ends: Vec<(u32, u32)> =
        (0..2 * segments.len() as u32).map(|e| (segments[e as usize / 2][e as usize % 2], e)).collect();
    ends.sort_unstable();
    let mut partner = vec![u32::MAX; ends.len()];
    for w in ends.windows(2) {
        if w[0].0 == w[1].0 {
            partner[w[0].1 as usize] = w[1].1;
            partner[w[1].1 as usize] = w[0].1;
        }
    }
    let mut used = vec![false; segments.len()];
    let mut contours = Vec::new();
    for start in 0..segments.len() {
        if used[start] {
            continue;
        }
        used[start] = true;
        let [first, second] = segments[start];
        let mut contour = vec![point(first), point(second)];
        // The end we are at: end 1 of the start segment.
        let mut end = 2 * start as u32 + 1;
        loop {
            let next = partner[end as usize];
            if next == u32::MAX || used[next as usize / 2] {
                break; // closed (back at the start) or ran off the grid
            }
            used[next as usize / 2] = true;
            end = next ^ 1;
            let edge = segments[end as usize / 2][end as usize % 2];
            if edge == first {
                break;
            }
            contour.push(point(edge));
        }
        contours.push(contour);
    }
    contours
}

/// Draws the liquid surface of `view` into an RGB frame; keeps its buffers between frames.
#[derive(Debug)]
pub struct SurfaceDrawer {
    level: f32,
    cell: f32,
    outline: Option<(f32, Rgb)>,
    attributes: [Vec<f32>; 3],
    field: SampledField,
    mask: Option<Mask>,
    /// The box (x0, x1, y0, y1) of `mask` that the last fill may have touched.
    dirty: [usize; 4],
}

impl SurfaceDrawer {
    pub fn new(level: f32, cell: f32, outline: Option<(f32, Rgb)>) -> Self {
        Self {
            level,
            cell,
            outline,
            attributes: Default::default(),
            field: SampledField::default(),
            mask: None,
            dirty: [0; 4],
        }
    }

    /// The outline's colour, for the GIF palette.
    pub fn outline_colour(&self) -> Option<Rgb> {
        self.outline.map(|o| o.1)
    }

    pub fn draw<V: Vector>(
        &mut self,
        view: &ParticleView<'_, V>,
        camera: &Camera,
        colours: &ColourMap,
        rgb: &mut [u8],
        width: usize,
        height: usize,
    ) {
        if view.is_empty() {
            return;
        }
        // The sample grid: the particles' bounding box, padded by h and two cells.
        let count = colours.attribute_count();
        let (lo, hi) = view.attributes_and_bounds(count, |i| colours.attributes(view, i), &mut self.attributes);
        if !(0..V::DIM).all(|d| (hi.axis(d) - lo.axis(d)).is_finite()) {
            return; // a blown-up particle: the run is stopping, and there is no surface to draw
        }
        let pad = view.support_radius() + 2.0 * self.cell;
        let mut dims = [1usize; 3];
        for d in 0..V::DIM {
            dims[d] = ((hi.axis(d) - lo.axis(d) + 2.0 * pad) / self.cell).ceil() as usize + 1;
        }
        // Validation keeps the grid over the box within bounds; particles stay in the box.
        debug_assert!(dims.iter().product::<usize>() <= 4 * crate::scene::MAX_SURFACE_NODES);
        let nodes = NodeGrid { origin: lo - V::splat_xyz(pad), cell: self.cell, dims };
        let [a0, a1, a2] = &self.attributes;
        view.sample_field(&nodes, [a0, a1, a2], count, &mut self.field);
        let (nx, ny) = (dims[0], dims[1]);
        let contours = marching_squares(&self.field.colour, nx, ny, self.level);
        if contours.is_empty() {
            return;
        }
        let origin = nodes.origin.to_xyz();
        let to_screen = |p: [f32; 2]| {
            let w = [origin[0] + p[0] * self.cell, origin[1] + p[1] * self.cell, 0.0];
            camera.project(w).map_or((0.0, 0.0), |s| (s.x, s.y))
        };
        let mut path = PathBuilder::new();
        let (mut bx0, mut by0, mut bx1, mut by1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
        for c in &contours {
            for (k, &p) in c.iter().enumerate() {
                let (x, y) = to_screen(p);
                (bx0, by0, bx1, by1) = (bx0.min(x), by0.min(y), bx1.max(x), by1.max(y));
                if k == 0 { path.move_to(x, y) } else { path.line_to(x, y) }
            }
            path.close();
        }
        let Some(path) = path.finish() else { return };
        // Colour each covered pixel from the field at its centre, inside the contours' box only.
        let (x0, x1) = ((bx0.floor().max(0.0) as usize).min(width), (bx1.ceil().max(0.0) as usize + 1).min(width));
        let (y0, y1) = ((by0.floor().max(0.0) as usize).min(height), (by1.ceil().max(0.0) as usize + 1).min(height));
        let mask = self.mask.get_or_insert_with(|| Mask::new(width as u32, height as u32).expect("frame size"));
        clear_box(mask, &mut self.dirty);
        mask.fill_path(&path, FillRule::EvenOdd, true, Transform::identity());
        self.dirty = [x0, x1, y0, y1];
        let lookup = FieldLookup::new(&self.field.attributes, [nx, ny], origin, self.cell, camera, x0..x1);
        let fill_box = [x0, x1, y0, y1];
        match count {
            0 => {
                let c = colours.colour_of_attributes([0.0; 3]);
                blend_masked(rgb, mask, fill_box, |_, _, out, _| out.fill(c));
            }
            1 => blend_masked(rgb, mask, fill_box, |py, xs, out, along| {
                lookup.paint_row::<1>(py, xs, colours, out, along)
            }),
            _ => blend_masked(rgb, mask, fill_box, |py, xs, out, along| {
                lookup.paint_row::<3>(py, xs, colours, out, along)
            }),
        }
        if let Some((stroke_width, colour)) = self.outline {
            let stroke = Stroke { width: stroke_width, ..Stroke::default() };
            if let Some(outline) = path.stroke(&stroke, 1.0) {
                // A miter join (limit 4) reaches at most 2 widths past the contour.
                let reach = (2.0 * stroke_width).ceil() as usize + 1;
                let bounds = [
                    x0.saturating_sub(reach),
                    (x1 + reach).min(width),
                    y0.saturating_sub(reach),
                    (y1 + reach).min(height),
                ];
                clear_box(mask, &mut self.dirty);
                mask.fill_path(&outline, FillRule::Winding, true, Transform::identity());
                self.dirty = bounds;
                blend_masked(rgb, mask, bounds, |_, _, out, _| out.fill(colour));
            }
        }
    }
}

/// Zeroes the `dirty` box of the mask (all the last fill could touch) and empties the box:
/// clearing a 1024² mask twice a frame costs more than the fills.
fn clear_box(mask: &mut Mask, dirty: &mut [usize; 4]) {
    let width = mask.width() as usize;
    let [x0, x1, y0, y1] = *dirty;
    if x0 < x1 {
        for row in mask.data_mut().chunks_exact_mut(width).take(y1).skip(y0) {
            row[x0..x1].fill(0);
        }
    }
    *dirty = [0; 4];
}

/// Blends into rows `y0..y1`, columns `x0..x1` of `rgb` the colours that `paint(py, xs, out)`
/// gives for the pixels `xs` of row `py`, wherever `mask` covers them, in parallel over rows.
/// `xs` is the covered span of the row: nothing is painted beyond it.
fn blend_masked<P: Fn(usize, Range<usize>, &mut [Rgb], &mut Vec<[f32; 3]>) + Sync>(
    rgb: &mut [u8],
    mask: &Mask,
    [x0, x1, y0, y1]: [usize; 4],
    paint: P,
) {
    let width = mask.width() as usize;
    if x0 >= x1 || y0 >= y1 {
        return;
    }
    let data = mask.data();
    rgb[y0 * width * 3..y1 * width * 3].par_chunks_mut(width * 3).enumerate().for_each_init(
        || (Vec::new(), Vec::new()),
        |(colours, scratch), (k, out)| {
            let py = y0 + k;
            let coverage = &data[py * width + x0..py * width + x1];
            let Some(first) = coverage.iter().position(|&m| m != 0) else { return };
            let last = coverage.iter().rposition(|&m| m != 0).unwrap_or(first);
            let xs = x0 + first..x0 + last + 1;
            colours.clear();
            colours.resize(xs.len(), [0; 3]);
            paint(py, xs.clone(), colours, scratch);
            let out = &mut out[xs.start * 3..xs.end * 3];
            for ((dst, &m), &c) in out.chunks_exact_mut(3).zip(&coverage[first..=last]).zip(colours.iter()) {
                match m {
                    0 => {}
                    255 => dst.copy_from_slice(&c),
                    _ => blend(dst, c, m),
                }
            }
        },
    );
}

/// Bilinear lookup of the sampled attributes at pixel centres. The map from pixels to field
/// coordinates is affine, so a row starts at one point and steps by a constant; when the camera
/// is not rolled, every row has the same columns, and their cells are found once per frame.
struct FieldLookup<'a> {
    attributes: &'a [[f32; 3]],
    nx: usize,
    ny: usize,
    origin: [f32; 3],
    cell: f32,
    camera: &'a Camera,
    /// The start and step of u along the rows that `columns` holds, and from which pixel.
    shared_row: [f32; 2],
    first_column: usize,
    /// Field cell and fraction (i, fu) of pixel columns `first_column..`.
    columns: Vec<(usize, f32)>,
}

/// `p` to `q` by `f`, in the first `K` components.
#[inline(always)]
fn mix<const K: usize>(p: &[f32; 3], q: &[f32; 3], f: f32) -> [f32; 3] {
    let mut m = [0.0; 3];
    for k in 0..K {
        m[k] = p[k] * (1.0 - f) + q[k] * f;
    }
    m
}

/// The node interval a field coordinate falls in, and the fraction along it.
#[inline(always)]
fn cell_of(u: f32, n: usize) -> (usize, f32) {
    // Through i32: one conversion instruction (u ≥ 0), where float to usize is several.
    let i = (u as i32 as usize).min(n - 2);
    (i, u - i as f32)
}

impl<'a> FieldLookup<'a> {
    fn new(
        attributes: &'a [[f32; 3]],
        [nx, ny]: [usize; 2],
        origin: [f32; 3],
        cell: f32,
        camera: &'a Camera,
        xs: Range<usize>,
    ) -> Self {
        let mut lookup = Self {
            attributes,
            nx,
            ny,
            origin,
            cell,
            camera,
            shared_row: [f32::NAN; 2],
            first_column: xs.start,
            columns: Vec::new(),
        };
        let [u0, _, du, _] = lookup.row(0);
        lookup.shared_row = [u0, du];
        let umax = (nx - 1) as f32;
        lookup.columns = xs.map(|px| cell_of((u0 + du * px as f32).clamp(0.0, umax), nx)).collect();
        lookup
    }

    fn to_field(&self, x: f32, y: f32) -> [f32; 2] {
        let w = self.camera.unproject_2d(x, y);
        [(w[0] - self.origin[0]) / self.cell, (w[1] - self.origin[1]) / self.cell]
    }

    /// Field coordinates (u, v) of pixel (0, py), and their steps per pixel along the row.
    fn row(&self, py: usize) -> [f32; 4] {
        let a = self.to_field(0.5, py as f32 + 0.5);
        let b = self.to_field(1.5, py as f32 + 0.5);
        [a[0], a[1], b[0] - a[0], b[1] - a[1]]
    }

    /// The colours of pixels `xs` of row `py`: `K` attributes interpolated, then mapped.
    fn paint_row<const K: usize>(
        &self,
        py: usize,
        xs: Range<usize>,
        colours: &ColourMap,
        out: &mut [Rgb],
        along: &mut Vec<[f32; 3]>,
    ) {
        let (nx, ny) = (self.nx, self.ny);
        let [u0, v0, du, dv] = self.row(py);
        let (umax, vmax) = ((nx - 1) as f32, (ny - 1) as f32);
        let mix = mix::<K>;
        let at = |(i, fu): (usize, f32), (j, fv): (usize, f32)| {
            let (p, q) = (
                &self.attributes[j * nx + i..j * nx + i + 2],
                &self.attributes[(j + 1) * nx + i..(j + 1) * nx + i + 2],
            );
            colours.colour_of_attributes(mix(&mix(&p[0], &p[1], fu), &mix(&q[0], &q[1], fu), fv))
        };
        if dv == 0.0 && [u0, du] == self.shared_row && xs.start >= self.first_column {
            // One value of v along the row, and the shared columns: interpolate in v once per
            // node column, then in u per pixel.
            let (j, fv) = cell_of(v0.clamp(0.0, vmax), ny);
            let columns = &self.columns[xs.start - self.first_column..xs.end - self.first_column];
            let (i0, i1) = (columns[0].0, columns[columns.len() - 1].0 + 2);
            let (p, q) =
                (&self.attributes[j * nx + i0..j * nx + i1], &self.attributes[(j + 1) * nx + i0..(j + 1) * nx + i1]);
            along.clear();
            along.extend(p.iter().zip(q).map(|(p, q)| mix(p, q, fv)));
            for (out, &(i, fu)) in out.iter_mut().zip(columns) {
                let k = i - i0;
                *out = colours.colour_of_attributes(mix(&along[k], &along[k + 1], fu));
            }
        } else {
            for (px, out) in xs.zip(out) {
                let u = (u0 + du * px as f32).clamp(0.0, umax);
                let v = (v0 + dv * px as f32).clamp(0.0, vmax);
                *out = at(cell_of(u, nx), cell_of(v, ny));
            }
        }
    }
}

/// `src` over `dst` with coverage `m` out of 255.
#[inline]
fn blend(dst: &mut [u8], src: Rgb, m: u8) {
    let k = u32::from(m);
    for c in 0..3 {
        dst[c] = ((u32::from(src[c]) * k + u32::from(dst[c]) * (255 - k) + 127) / 255) as u8;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f = 1 − r²/R² sampled on [−1, 1]² with n × n nodes.
    fn circle(n: usize, radius: f32) -> (Vec<f32>, f32) {
        let cell = 2.0 / (n - 1) as f32;
        let f = (0..n * n)
            .map(|k| {
                let (x, y) = (-1.0 + (k % n) as f32 * cell, -1.0 + (k / n) as f32 * cell);
                1.0 - (x * x + y * y) / (radius * radius)
            })
            .collect();
        (f, cell)
    }

    fn area_and_perimeter(c: &Contour, cell: f32) -> (f32, f32) {
        let (mut area, mut perimeter) = (0.0, 0.0);
        for k in 0..c.len() {
            let (a, b) = (c[k], c[(k + 1) % c.len()]);
            area += a[0] * b[1] - b[0] * a[1];
            perimeter += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        }
        ((area * 0.5).abs() * cell * cell, perimeter * cell)
    }

    #[test]
    fn a_circle_has_its_area_and_perimeter_within_one_percent_at_64_cells() {
        // 65 nodes a side = 64 cells over [−1, 1]²; the level-0.5 contour of 1 − r²/R² is the
        // circle of radius R/√2.
        let (f, cell) = circle(65, 0.8);
        let contours = marching_squares(&f, 65, 65, 0.5);
        assert_eq!(contours.len(), 1);
        let r = 0.8 / 2f32.sqrt();
        let (area, perimeter) = area_and_perimeter(&contours[0], cell);
        let (a0, p0) = (std::f32::consts::PI * r * r, std::f32::consts::TAU * r);
        assert!((area / a0 - 1.0).abs() < 0.01, "area {area} vs {a0}");
        assert!((perimeter / p0 - 1.0).abs() < 0.01, "perimeter {perimeter} vs {p0}");
    }

    /// A 4 × 4 field, zero on the border, with the inner 2 × 2 corners [[1, 0], [0, 1]]: the
    /// central cell is a saddle whose centre value (mean of its corners) is 0.5.
    fn saddle() -> Vec<f32> {
        let mut f = vec![0.0; 16];
        f[5] = 1.0; // (1, 1)
        f[10] = 1.0; // (2, 2)
        f
    }

    #[test]
    fn saddle_with_the_centre_inside_connects_the_inside_corners() {
        // Level 0.4: the centre (0.5) is inside, so the two diagonal corners make one region.
        assert_eq!(marching_squares(&saddle(), 4, 4, 0.4).len(), 1);
    }

    #[test]
    fn saddle_with_the_centre_outside_separates_the_inside_corners() {
        // Level 0.6: the centre is outside, so each inside corner has its own contour.
        assert_eq!(marching_squares(&saddle(), 4, 4, 0.6).len(), 2);
    }

    #[test]
    fn a_field_below_the_level_has_no_contour() {
        assert!(marching_squares(&[0.2; 100], 10, 10, 0.5).is_empty());
        assert!(marching_squares(&[0.9; 100], 10, 10, 1.0).is_empty());
    }

    #[test]
    fn contours_are_closed_loops_of_distinct_points() {
        let (f, _) = circle(33, 0.9);
        let c = &marching_squares(&f, 33, 33, 0.3)[0];
        assert!(c.len() > 20);
        let first = c[0];
        assert!(c[1..].iter().all(|p| *p != first), "the closing point is not repeated");
    }
}
