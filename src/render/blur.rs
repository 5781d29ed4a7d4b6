//! The separable Gaussian blur of the projector's glow: a buffer blurred along x, then y,
//! each output pixel summing its taps in order (a gather, in parallel over rows), so the result
//! is the same for any thread count.

use rayon::prelude::*;

/// Normalised Gaussian weights of standard deviation `sigma` taps, out to 3σ (at least one tap
/// each side).
pub fn gaussian(sigma: f32) -> Vec<f32> {
    let sigma = if sigma.is_finite() { sigma.clamp(0.3, 64.0) } else { 1.0 };
    let r = (3.0 * sigma).ceil() as i32;
    let w: Vec<f32> = (-r..=r).map(|k| (-0.5 * (k as f32 / sigma).powi(2)).exp()).collect();
    let total: f32 = w.iter().sum();
    w.iter().map(|v| v / total).collect()
}

/// Blurs the image `buffer` (rows of `width`) by `weights` along x, then y; beyond the edges is
/// black. Each output pixel sums its taps in order (tap 0 first), in parallel over rows; the
/// sums run tap by tap over whole rows, which vectorise.
pub fn blur(buffer: &mut [[f32; 3]], scratch: &mut Vec<[f32; 3]>, width: usize, weights: &[f32]) {
    if width == 0 || buffer.is_empty() {
        return;
    }
    let height = buffer.len() / width;
    let r = weights.len() / 2;
    scratch.clear();
    scratch.resize(buffer.len(), [0.0; 3]);
    scratch.par_chunks_mut(width).zip(buffer.par_chunks(width)).for_each(|(out, row)| {
        let (out, row) = (out.as_flattened_mut(), row.as_flattened());
        for (k, &w) in weights.iter().enumerate() {
            // Output x takes input x + k − r, where that is in the row.
            let (x0, x1) = (r.saturating_sub(k), (width + r).saturating_sub(k).min(width));
            if x0 >= x1 {
                continue;
            }
            let from = &row[3 * (x0 + k - r)..3 * (x1 + k - r)];
            for (o, p) in out[3 * x0..3 * x1].iter_mut().zip(from) {
                *o += w * p;
            }
        }
    });
    let scratch = &*scratch;
    buffer.par_chunks_mut(width).enumerate().for_each(|(y, out)| {
        let out = out.as_flattened_mut();
        out.fill(0.0);
        let k0 = r.saturating_sub(y);
        let k1 = weights.len().min(height + r - y);
        for k in k0..k1 {
            let row = scratch[(y + k - r) * width..][..width].as_flattened();
            for (o, p) in out.iter_mut().zip(row) {
                *o += weights[k] * p;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn impulse(n: usize) -> Vec<[f32; 3]> {
        let mut b = vec![[0.0; 3]; n * n];
        b[(n / 2) * n + n / 2] = [1.0, 2.0, 4.0];
        b
    }

    #[test]
    fn blur_keeps_the_energy_of_an_impulse_away_from_the_edges() {
        let n = 41;
        let mut b = impulse(n);
        blur(&mut b, &mut Vec::new(), n, &gaussian(3.0));
        for c in 0..3 {
            let total: f32 = b.iter().map(|p| p[c]).sum();
            assert!((total - [1.0, 2.0, 4.0][c]).abs() < 1e-5, "channel {c}: {total}");
        }
    }

    #[test]
    fn blur_is_separable_and_symmetric() {
        // An impulse blurs to the outer product of the weights: the same along x and y, and
        // mirror-symmetric about the impulse.
        let (n, w) = (31, gaussian(2.5));
        let mut b = impulse(n);
        blur(&mut b, &mut Vec::new(), n, &w);
        let (r, m) = (w.len() / 2, n / 2);
        for y in 0..n {
            for x in 0..n {
                let at = |x: usize, y: usize| b[y * n + x][0];
                let expected = match (x.abs_diff(m), y.abs_diff(m)) {
                    (dx, dy) if dx <= r && dy <= r => w[r + dx] * w[r + dy],
                    _ => 0.0,
                };
                assert!((at(x, y) - expected).abs() < 1e-7, "({x}, {y})");
                assert_eq!(at(x, y), at(y, x), "transposed ({x}, {y})");
                assert_eq!(at(x, y), at(n - 1 - x, y), "mirrored ({x}, {y})");
            }
        }
    }

    #[test]
    fn gaussian_weights_are_normalised_and_symmetric() {
        for sigma in [0.1, 1.0, 3.7, f32::NAN, 1e9] {
            let w = gaussian(sigma);
            assert!(w.len() % 2 == 1 && w.len() >= 3);
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            assert!(w.iter().zip(w.iter().rev()).all(|(a, b)| a == b));
        }
    }
}
