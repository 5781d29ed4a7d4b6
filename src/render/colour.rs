//! Particle colours (thesis §3.6.3): HSV hue from density, blue-to-white from speed, fixed,
//! per-fluid and random colours, and dye mixtures.

use palette::{FromColor, Hsv, Srgb};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The colours frames are made of, as the renderer knows them: the GIF writer builds its
/// palette from them.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameColours {
    pub background: Rgb,
    /// Colours drawn over the background (particles, their shades, outlines); `None` when there
    /// are too many to list (random colours).
    pub drawn: Option<Vec<Rgb>>,
}

use super::dye_mix::DyeColours;
use crate::scene::{ColourMode, Rgb, Scene};
use crate::sim::{ParticleView, Vector};

/// A colour mode resolved against the scene: everything but the particle's own state.
#[derive(Clone, Debug)]
pub enum ColourMap {
    /// Hue = (ρ − lo)/(hi − lo) clamped to [0, 1] (a full turn of the hue circle), s = v = 1;
    /// looked up in `HUE_STEPS` + 1 precomputed colours.
    Density {
        lo: f32,
        inv_range: f32,
        table: Vec<Rgb>,
    },
    /// r = g = |v|/vmax clamped, b = 1.
    Velocity {
        inv_vmax: f32,
    },
    Fixed(Rgb),
    /// Indexed by fluid.
    PerFluid(Vec<Rgb>),
    /// Indexed by particle id; drawn once from the scene seed.
    PerParticle(Vec<Rgb>),
    /// From the particle's dye concentrations.
    Dye(Box<DyeColours>),
}

impl ColourMap {
    pub fn new(scene: &Scene) -> Self {
        let r = &scene.render;
        match r.colour {
            ColourMode::Density => {
                let [lo, hi] = r.density_range;
                let table = (0..=HUE_STEPS).map(|k| hue(k as f32 / HUE_STEPS as f32)).collect();
                ColourMap::Density { lo, inv_range: 1.0 / (hi - lo), table }
            }
            ColourMode::Velocity => ColourMap::Velocity { inv_vmax: 1.0 / r.vmax },
            ColourMode::Fixed => ColourMap::Fixed(r.fixed_colour),
            ColourMode::Fluid => ColourMap::PerFluid(scene.fluids.iter().map(|f| f.colour).collect()),
            ColourMode::Random => ColourMap::PerParticle(random_colours(scene.seed, scene.capacity() as usize)),
            ColourMode::Dye => ColourMap::Dye(Box::new(DyeColours::new(scene))),
            ColourMode::Black => ColourMap::Fixed([0, 0, 0]),
            ColourMode::Red => ColourMap::Fixed([255, 0, 0]),
            ColourMode::Green => ColourMap::Fixed([0, 255, 0]),
            ColourMode::Blue => ColourMap::Fixed([0, 0, 255]),
        }
    }

    /// `n` colours spread over what the map can produce, or `None` if it produces more distinct
    /// colours than that (random colours per particle).
    pub fn samples(&self, n: usize) -> Option<Vec<Rgb>> {
        let n = n.max(2);
        let t = |k: usize| k as f32 / (n - 1) as f32;
        match self {
            ColourMap::Density { .. } => Some((0..n).map(|k| hue(t(k))).collect()),
            ColourMap::Velocity { .. } => Some(
                (0..n)
                    .map(|k| {
                        let c = unit_to_u8(t(k));
                        [c, c, 255]
                    })
                    .collect(),
            ),
            ColourMap::Fixed(c) => Some(vec![*c]),
            ColourMap::PerFluid(c) => Some(c.clone()),
            ColourMap::PerParticle(c) => (c.len() <= n).then(|| c.clone()),
            ColourMap::Dye(d) => Some(d.samples(n)),
        }
    }

    /// Whether the map reads velocities (so nothing else need compute them).
    pub fn needs_velocity(&self) -> bool {
        matches!(self, ColourMap::Velocity { .. })
    }

    /// Whether the map reads dye concentrations.
    pub fn needs_dyes(&self) -> bool {
        matches!(self, ColourMap::Dye(_))
    }

    /// What a surface interpolates for the particle in slot `i`: the density, the speed, or the
    /// colour's channels (0 to 255).
    #[inline]
    pub fn attributes<V: Vector>(&self, view: &ParticleView<'_, V>, i: usize) -> [f32; 3] {
        match self {
            ColourMap::Density { .. } => [view.densities[i], 0.0, 0.0],
            ColourMap::Velocity { .. } => [view.velocity(i).length(), 0.0, 0.0],
            ColourMap::Dye(d) => d.attributes(view, i),
            _ => self.colour(view, i).map(f32::from),
        }
    }

    /// How many of [`Self::attributes`] a surface needs: none for one colour, one for density or
    /// speed, three for per-fluid, random or dye colours.
    pub fn attribute_count(&self) -> usize {
        match self {
            ColourMap::Fixed(_) => 0,
            ColourMap::Density { .. } | ColourMap::Velocity { .. } => 1,
            ColourMap::PerFluid(_) | ColourMap::PerParticle(_) | ColourMap::Dye(_) => 3,
        }
    }

    /// The colour of interpolated attributes (see [`Self::attributes`]).
    #[inline]
    pub fn colour_of_attributes(&self, a: [f32; 3]) -> Rgb {
        match self {
            ColourMap::Density { lo, inv_range, table } => {
                let t = ((a[0] - lo) * inv_range).clamp(0.0, 1.0);
                // Through i32: one conversion instruction, where a float to usize is several.
                table[(t * HUE_STEPS as f32 + 0.5) as i32 as usize]
            }
            ColourMap::Velocity { inv_vmax } => {
                let c = unit_to_u8((a[0] * inv_vmax).clamp(0.0, 1.0));
                [c, c, 255]
            }
            ColourMap::Fixed(c) => *c,
            ColourMap::Dye(d) => d.colour_of_attributes(a),
            _ => a.map(|c| (c.clamp(0.0, 255.0) + 0.5) as u8),
        }
    }

    /// Colour of the particle in slot `i` of the view.
    #[inline]
    pub fn colour<V: Vector>(&self, view: &ParticleView<'_, V>, i: usize) -> Rgb {
        match self {
            ColourMap::Velocity { inv_vmax } => {
                let s = (view.velocity(i).length() * inv_vmax).clamp(0.0, 1.0);
                let c = unit_to_u8(s);
                [c, c, 255]
            }
            ColourMap::Dye(d) => d.colour_of_attributes(d.attributes(view, i)),
            _ => self.colour_of(view.densities[i], view.fluids[i], view.ids[i]),
        }
    }

    /// Colour of a particle of this density, fluid and id, for every map but velocity's and
    /// dyes' (callers check [`Self::needs_velocity`] and [`Self::needs_dyes`]).
    #[inline]
    pub(crate) fn colour_of(&self, density: f32, fluid: u16, id: u32) -> Rgb {
        match self {
            ColourMap::Density { lo, inv_range, table } => density_colour(*lo, *inv_range, table, density),
            ColourMap::Velocity { .. } => unreachable!("velocity colours need the velocities"),
            ColourMap::Dye(_) => unreachable!("dye colours need the concentrations"),
            ColourMap::Fixed(c) => *c,
            ColourMap::PerFluid(c) => c[fluid as usize],
            ColourMap::PerParticle(c) => c[id as usize],
        }
    }

    /// [`Self::colour_of`] of every particle (slot `i`: `densities[i]`, `fluids[i]`, `ids[i]`),
    /// into `out`: the map is matched once, not per particle.
    pub(crate) fn colours_of(&self, densities: &[f32], fluids: &[u16], ids: &[u32], out: &mut Vec<Rgb>) {
        out.clear();
        match self {
            ColourMap::Density { lo, inv_range, table } => {
                out.extend(densities.iter().map(|&d| density_colour(*lo, *inv_range, table, d)))
            }
            ColourMap::Velocity { .. } => unreachable!("velocity colours need the velocities"),
            ColourMap::Dye(_) => unreachable!("dye colours need the concentrations"),
            ColourMap::Fixed(c) => out.resize(ids.len(), *c),
            ColourMap::PerFluid(c) => out.extend(fluids.iter().map(|&f| c[f as usize])),
            ColourMap::PerParticle(c) => out.extend(ids.iter().map(|&i| c[i as usize])),
        }
    }
}

#[inline(always)]
fn density_colour(lo: f32, inv_range: f32, table: &[Rgb], density: f32) -> Rgb {
    let t = ((density - lo) * inv_range).clamp(0.0, 1.0);
    // NaN clamps to NaN and casts to 0: a blown-up particle is drawn, not a panic.
    table[(t * HUE_STEPS as f32 + 0.5) as i32 as usize]
}

/// Steps of the density hue table: finer than 8-bit colour resolves (a step moves a channel by
/// at most 255·6/1024 < 1.5 levels).
const HUE_STEPS: usize = 1024;

/// Fully saturated, full-value colour at hue `t` turns (0 and 1 are red).
pub fn hue(t: f32) -> Rgb {
    let c: Srgb<f32> = Srgb::from_color(Hsv::new(t * 360.0, 1.0, 1.0));
    [unit_to_u8(c.red), unit_to_u8(c.green), unit_to_u8(c.blue)]
}

#[inline]
fn unit_to_u8(x: f32) -> u8 {
    (x.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// Vivid random colours (any hue, saturation 0.6 to 1, value 0.8 to 1), one per particle id.
fn random_colours(seed: u64, n: usize) -> Vec<Rgb> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0xC0_10_55);
    (0..n)
        .map(|_| {
            let h: f32 = rng.random();
            let s: f32 = 0.6 + 0.4 * rng.random::<f32>();
            let v: f32 = 0.8 + 0.2 * rng.random::<f32>();
            let c: Srgb<f32> = Srgb::from_color(Hsv::new(h * 360.0, s, v));
            [unit_to_u8(c.red), unit_to_u8(c.green), unit_to_u8(c.blue)]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hue_ramp_endpoints() {
        assert_eq!(hue(0.0), [255, 0, 0]);
        assert_eq!(hue(1.0 / 3.0), [0, 255, 0]);
        assert_eq!(hue(2.0 / 3.0), [0, 0, 255]);
        assert_eq!(hue(1.0), [255, 0, 0]);
    }
}
