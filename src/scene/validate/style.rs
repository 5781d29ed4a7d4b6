//! Validation of `[render] style`: what the projector style draws, and the keys it replaces.
//!
//! The projector (`render/projector.rs`) draws the liquid itself, from the colour field, in 2D:
//! it filters the lamp through the dyes (`colour = "dye"`, the default when the scene has
//! dyes) or through the fluids' own colours (`colour = "fluid"`, the default without), always
//! by absorption; `surface_level` and `surface_cell` keep their meaning (the liquid's edge, the
//! sample grid), `lamp` and `background` theirs (the light, the screen outside the dish).
//! Keys that would draw something else are refused rather than ignored.

use super::super::locate::KeyPath;
use super::super::schema::{DyeMix, RawRender};
use super::super::{ColourMode, Dye, RenderSettings, Style, Surface};
use super::Checker;

impl Checker {
    /// Checks the keys of `style = "projector"` and sets what it implies: no particles, and
    /// dye colours when the scene has dyes and names no `colour`.
    pub(super) fn style(&mut self, r: &RawRender, dim: usize, dyes: &[Dye], render: &mut RenderSettings) {
        if render.style != Style::Projector {
            return;
        }
        let p = |key| KeyPath::table("render", key);
        if dim == 3 {
            self.err(p("style"), "\"projector\" draws 2D scenes only (dimensions = 2)");
            return;
        }
        match r.colour {
            None if !dyes.is_empty() => render.colour = ColourMode::Dye,
            None | Some(ColourMode::Dye | ColourMode::Fluid) => {}
            Some(_) => self.err(
                p("colour"),
                "style = \"projector\" filters the lamp through the dyes (\"dye\") or the fluids' colours \
                 (\"fluid\"); give one of those or leave `colour` out",
            ),
        }
        if matches!(r.dye_mix, Some(DyeMix::Additive | DyeMix::Average)) {
            self.err(p("dye_mix"), "style = \"projector\" mixes dyes as filters do (\"absorb\")");
        }
        if render.surface != Surface::None {
            self.err(p("surface"), "style = \"projector\" draws the liquid itself; leave `surface` out");
        }
        let drawn_otherwise = [
            ("surface_outline", r.surface_outline.is_some(), "the liquid's edges are its own bright rims"),
            ("particles", r.particles == Some(true), "it draws the liquid, not particles"),
            ("particle_diameter", r.particle_diameter.is_some(), "it draws the liquid, not particles"),
            ("box_outline", r.box_outline.is_some(), "the screen shows the dish, not the box"),
        ];
        for (key, given, why) in drawn_otherwise {
            if given {
                self.err(p(key), format!("does not apply with style = \"projector\": {why}"));
            }
        }
        render.particles = false;
    }
}
