//! Colours of dye concentrations (`colour = "dye"`), mixed in linear RGB:
//!
//! - `absorb` (Beer–Lambert): lamp × exp(−Σ_k a_k c_k (1 − colour_k)) per channel: each dye
//!   takes away the light it does not reflect, so a cyan-blue and yellow make green, as paints do;
//! - `additive`: Σ_k c_k colour_k, clamped, as lights add;
//! - `average`: (Σ_k c_k colour_k + max(0, 1 − Σc) fluid colour) / max(1, Σc), the
//!   concentration-weighted mean of the dye colours over the fluid's own colour.
//!
//! Each mix is a fixed function of a quantity linear in the concentrations (the optical depth
//! Σ a_k c_k (1 − colour_k); the sum Σ c_k colour_k; the weighted mean, linear while Σc ≤ 1),
//! so a surface interpolates those three numbers: for `absorb` and `additive` exactly the colour
//! of the interpolated concentrations, whatever the number of dyes.

use crate::scene::{DyeMix, Rgb, Scene};
use crate::sim::{ParticleView, Vector};

/// Entries of the linear-to-sRGB table: a step moves a dark sRGB channel by under one level.
const TO_SRGB_STEPS: usize = 4096;

/// A dye mix resolved against the scene.
#[derive(Clone, Debug)]
pub struct DyeColours {
    mix: DyeMix,
    /// Linear RGB of each dye.
    colours: Vec<[f32; 3]>,
    /// a_k (1 − colour_k) per channel, for `absorb`.
    optical: Vec<[f32; 3]>,
    /// Linear RGB of the lamp and of each fluid.
    lamp: [f32; 3],
    fluids: Vec<[f32; 3]>,
    to_srgb: Vec<u8>,
}

/// sRGB 0..255 to linear 0..1.
pub(crate) fn linear(c: Rgb) -> [f32; 3] {
    c.map(|v| {
        let s = f32::from(v) / 255.0;
        if s <= 0.04045 { s / 12.92 } else { ((s + 0.055) / 1.055).powf(2.4) }
    })
}

/// Linear 0..1 (clamped) to sRGB 0..255.
pub(crate) fn srgb_of_linear(l: f32) -> u8 {
    let s = if l <= 0.003_130_8 { 12.92 * l } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 };
    (s.clamp(0.0, 1.0) * 255.0).round() as u8
}

impl DyeColours {
    pub fn new(scene: &Scene) -> Self {
        let colours: Vec<[f32; 3]> = scene.dyes.iter().map(|d| linear(d.colour)).collect();
        let optical = scene.dyes.iter().zip(&colours).map(|(d, c)| c.map(|v| d.absorption * (1.0 - v))).collect();
        Self {
            mix: scene.render.dye_mix,
            colours,
            optical,
            lamp: linear(scene.render.lamp),
            fluids: scene.fluids.iter().map(|f| linear(f.colour)).collect(),
            to_srgb: (0..=TO_SRGB_STEPS).map(|k| srgb_of_linear(k as f32 / TO_SRGB_STEPS as f32)).collect(),
        }
    }

    /// The mix's linear quantity (see the module) of concentrations `c` in fluid `fluid`.
    fn linear_part(&self, c: impl Iterator<Item = f32> + Clone, fluid: u16) -> [f32; 3] {
        let mut a = [0.0f32; 3];
        let weights = match self.mix {
            DyeMix::Absorb => &self.optical,
            DyeMix::Additive | DyeMix::Average => &self.colours,
        };
        for (ck, w) in c.clone().zip(weights) {
            for ch in 0..3 {
                a[ch] += ck * w[ch];
            }
        }
        if self.mix == DyeMix::Average {
            let total: f32 = c.sum();
            let base = self.fluids.get(usize::from(fluid)).copied().unwrap_or([0.0; 3]);
            let rest = (1.0 - total).max(0.0);
            let scale = 1.0 / total.max(1.0);
            for ch in 0..3 {
                a[ch] = (a[ch] + rest * base[ch]) * scale;
            }
        }
        a
    }

    /// Changes the light `absorb` filters.
    pub fn set_lamp(&mut self, rgb: Rgb) {
        self.lamp = linear(rgb);
    }

    /// What a surface interpolates for the particle in slot `i`.
    #[inline]
    pub fn attributes<V: Vector>(&self, view: &ParticleView<'_, V>, i: usize) -> [f32; 3] {
        let c = (0..view.dye_count()).map(|k| view.concentrations(k)[i]);
        self.linear_part(c, view.fluids[i])
    }

    /// The colour of (interpolated) attributes.
    #[inline]
    pub fn colour_of_attributes(&self, a: [f32; 3]) -> Rgb {
        let lin = match self.mix {
            DyeMix::Absorb => std::array::from_fn(|ch| self.lamp[ch] * (-a[ch]).exp()),
            DyeMix::Additive | DyeMix::Average => a,
        };
        // Through i32: NaN becomes 0, and the index stays in the table.
        lin.map(|l| self.to_srgb[(l.clamp(0.0, 1.0) * TO_SRGB_STEPS as f32 + 0.5) as i32 as usize])
    }

    /// At most `n` colours of mixtures, for the GIF palette (per fluid, for `average`): half
    /// on a lattice of full-strength mixtures (concentrations summing to 1, where two dyed
    /// waters stirred together lie), half on a coarser lattice of all with a sum up to 1.
    pub fn samples(&self, n: usize) -> Vec<Rgb> {
        let k = self.colours.len();
        if k == 0 {
            return vec![self.colour_of_attributes([0.0; 3])];
        }
        let fluids = if self.mix == DyeMix::Average { self.fluids.len().max(1) } else { 1 };
        let budget = (n / fluids).max(4);
        let mut out = Vec::new();
        for (face, share) in [(true, budget / 2), (false, budget - budget / 2)] {
            // Lattice points at `steps` divisions: C(steps + k − 1, k − 1) with a sum of 1,
            // C(steps + k, k) with a sum up to 1.
            let terms = if face { k - 1 } else { k };
            let points = |steps: usize| (1..=terms).fold(1usize, |p, j| p * (steps + j) / j);
            let mut steps = 1;
            while points(steps + 1) <= share && steps < 255 {
                steps += 1;
            }
            let mut c = vec![0usize; k];
            loop {
                let sum: usize = c.iter().sum();
                if sum == steps || (!face && sum < steps) {
                    let conc = c.iter().map(|&v| v as f32 / steps as f32);
                    for f in 0..fluids {
                        let colour = self.colour_of_attributes(self.linear_part(conc.clone(), f as u16));
                        if !out.contains(&colour) && out.len() < n {
                            out.push(colour);
                        }
                    }
                }
                // The next lattice point of the cube, odometer-wise.
                let Some(d) = c.iter().position(|&v| v < steps) else { break };
                c[d] += 1;
                c[..d].fill(0);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(mix: &str) -> Scene {
        let text = format!(
            "dimensions = 2\n[time]\ndt = 0.01\nduration = 1\n[world]\nbox_min = [0, 0]\nbox_max = [1, 1]\n\
             [[fluid]]\nh = 0.1\nrest_density = 1\nstiffness = 1\nparticle_mass = 1\ncolour = \"#808080\"\n\
             [[block]]\nmin = [0, 0]\nmax = [1, 1]\ncount = 4\n\
             [[dye]]\nname = \"blue\"\ncolour = \"#00b0ff\"\n[[dye]]\nname = \"yellow\"\ncolour = \"#ffff00\"\n\
             [render]\ncolour = \"dye\"\ndye_mix = \"{mix}\"\n"
        );
        Scene::parse(&text, "mix").unwrap()
    }

    fn colour(d: &DyeColours, c: [f32; 2]) -> Rgb {
        d.colour_of_attributes(d.linear_part(c.into_iter(), 0))
    }

    #[test]
    fn absorbing_blue_and_yellow_make_green() {
        let d = DyeColours::new(&scene("absorb"));
        assert_eq!(colour(&d, [0.0, 0.0]), [255, 255, 255], "no dye: the lamp");
        // A paint blue reflects some green, yellow all of it: green survives both.
        let [r, g, b] = colour(&d, [0.5, 0.5]).map(i32::from);
        assert!(g > r + 30 && g > b + 30, "a green mixture, got {:?}", [r, g, b]);
        let [r, g, b] = colour(&d, [1.0, 0.0]).map(i32::from);
        assert!(b > 200 && r < 100 && g < 150, "blue alone: {:?}", [r, g, b]);
    }

    #[test]
    fn additive_and_average_mixes() {
        let d = DyeColours::new(&scene("additive"));
        assert_eq!(colour(&d, [1.0, 1.0]), [255, 255, 255], "blue + yellow light is white");
        let d = DyeColours::new(&scene("average"));
        assert_eq!(colour(&d, [0.0, 0.0]), [128, 128, 128], "no dye: the fluid's colour");
        let [r, g, b] = colour(&d, [2.0, 0.0]);
        assert!(r == 0 && g.abs_diff(0xb0) <= 1 && b == 255, "a weighted mean, not a sum: {:?}", [r, g, b]);
    }

    #[test]
    fn palette_samples_hold_the_mixtures() {
        let d = DyeColours::new(&scene("absorb"));
        let s = d.samples(62);
        assert!(s.len() > 30 && s.len() <= 62, "{}", s.len());
        assert!(s.contains(&colour(&d, [0.5, 0.5])), "the even mixture is in the palette");
    }
}
