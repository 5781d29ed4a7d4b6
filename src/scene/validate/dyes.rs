//! Validation of the dye keys: the `[[dye]]` tables, the concentrations of fluids and blocks
//! (`dye = "name"` or `dyes = { name = c, … }`), `dye_diffusion`, and the render keys of
//! `colour = "dye"` (and `lamp`, which the projector style also uses).

use std::collections::BTreeMap;

use super::super::locate::{KeyPath, Seg};
use super::super::schema::{DyeMix, RawRender, RawScene};
use super::super::{Block, ColourMode, DIFFUSION_LIMIT, Dye, Fluid, MAX_DYES, RenderSettings, Style, TimeSettings};
use super::Checker;

/// a_k when a dye names none: a dye at concentration 1 passes e^−3 ≈ 5 % of the light it
/// absorbs, a strong colour that still mixes visibly at half strength.
const DEFAULT_ABSORPTION: f64 = 3.0;

impl Checker {
    pub(super) fn dyes(&mut self, raw: &RawScene) -> Vec<Dye> {
        let mut dyes: Vec<Dye> = Vec::new();
        for (i, d) in raw.dye.iter().enumerate() {
            let p = |key| KeyPath::entry("dye", i, key);
            if i == MAX_DYES {
                self.err(p("name"), format!("a scene may have at most {MAX_DYES} [[dye]] tables"));
            }
            if d.name.is_empty() {
                self.err(p("name"), "must not be empty");
            }
            if dyes.iter().any(|e| e.name == d.name) {
                self.err(p("name"), format!("a dye named `{}` is already defined", d.name));
            }
            let colour = self.colour(p("colour"), &d.colour);
            let absorption = self.non_negative(p("absorption"), d.absorption.unwrap_or(DEFAULT_ABSORPTION));
            dyes.push(Dye { name: d.name.clone(), colour, absorption });
        }
        dyes.truncate(MAX_DYES);
        dyes
    }

    /// One concentration per dye from `dye` or `dyes` of table entry `table` #`index`, or
    /// `None` when it gives neither.
    pub(super) fn concentrations(
        &mut self,
        (table, index): (&str, usize),
        dye: Option<&String>,
        given: Option<&BTreeMap<String, f64>>,
        dyes: &[Dye],
    ) -> Option<Vec<f32>> {
        let p = |key| KeyPath::entry(table, index, key);
        let mut c = vec![0.0f32; dyes.len()];
        let known = || {
            if dyes.is_empty() {
                "the scene has no [[dye]] tables".to_owned()
            } else {
                let names: Vec<_> = dyes.iter().map(|d| format!("`{}`", d.name)).collect();
                format!("known: {}", names.join(", "))
            }
        };
        match (dye, given) {
            (None, None) => return None,
            (Some(_), Some(_)) => {
                self.err(p("dyes"), "give `dye` (one dye at concentration 1) or `dyes`, not both");
            }
            (Some(name), None) => match dyes.iter().position(|d| &d.name == name) {
                Some(k) => c[k] = 1.0,
                None => self.err(p("dye"), format!("no [[dye]] is named `{name}`; {}", known())),
            },
            (None, Some(map)) => {
                for (name, &value) in map {
                    let mut path = p("dyes");
                    path.0.push(Seg::Key(name.clone()));
                    let Some(k) = dyes.iter().position(|d| &d.name == name) else {
                        self.err(path, format!("no [[dye]] is named `{name}`; {}", known()));
                        continue;
                    };
                    c[k] = self.in_range(path, value, 0.0, 1.0);
                }
            }
        }
        Some(c)
    }

    /// Each fluid's default concentrations and its `dye_diffusion`.
    pub(super) fn fluid_dyes(&mut self, raw: &RawScene, dyes: &[Dye], fluids: &mut [Fluid]) {
        for (i, (f, fluid)) in raw.fluid.iter().zip(fluids.iter_mut()).enumerate() {
            fluid.dyes = self
                .concentrations(("fluid", i), f.dye.as_ref(), f.dyes.as_ref(), dyes)
                .unwrap_or_else(|| vec![0.0; dyes.len()]);
            if let Some(d) = f.dye_diffusion {
                let path = KeyPath::entry("fluid", i, "dye_diffusion");
                if dyes.is_empty() {
                    self.err(path.clone(), "only applies with [[dye]] tables");
                }
                fluid.dye_diffusion = self.non_negative(path, d);
            }
        }
    }

    /// Each block's concentrations: its own, else its fluid's.
    pub(super) fn block_dyes(&mut self, raw: &RawScene, dyes: &[Dye], fluids: &[Fluid], blocks: &mut [Block]) {
        for (i, (b, block)) in raw.block.iter().zip(blocks.iter_mut()).enumerate() {
            block.dyes = self
                .concentrations(("block", i), b.dye.as_ref(), b.dyes.as_ref(), dyes)
                .or_else(|| fluids.get(block.fluid).map(|f| f.dyes.clone()))
                .unwrap_or_else(|| vec![0.0; dyes.len()]);
        }
    }

    /// A fixed step must be within the explicit diffusion limit dt ≤ 0.125 h²/D (adaptive
    /// steps keep to it by themselves).
    pub(super) fn diffusion_limit(&mut self, fluids: &[Fluid], time: &TimeSettings) {
        if time.adaptive.is_some() {
            return;
        }
        for (i, f) in fluids.iter().enumerate() {
            let limit = DIFFUSION_LIMIT * f.h * f.h / f.dye_diffusion;
            if f.dye_diffusion > 0.0 && time.dt > limit {
                self.err(
                    KeyPath::entry("fluid", i, "dye_diffusion"),
                    format!(
                        "{} m²/s diffuses too fast for dt = {} s: explicit diffusion needs dt ≤ 0.125 h²/D = {limit:.3e} s; \
                         lower dt or the diffusion, or set [time] adaptive = true",
                        f.dye_diffusion, time.dt
                    ),
                );
            }
        }
    }

    /// `colour = "dye"` needs dyes; `dye_mix` only applies with it, `lamp` with it or the projector.
    pub(super) fn dye_render(&mut self, r: &RawRender, dyes: &[Dye], render: &mut RenderSettings) {
        let p = |key| KeyPath::table("render", key);
        let dye_colours = render.colour == ColourMode::Dye;
        if dye_colours && dyes.is_empty() {
            self.err(p("colour"), "`dye` colours need at least one [[dye]] table");
        }
        if r.dye_mix.is_some() && !dye_colours {
            self.err(p("dye_mix"), "only applies with colour = \"dye\"");
        }
        // The projector shines the lamp through the fluids' colours too.
        if r.lamp.is_some() && !dye_colours && render.style != Style::Projector {
            self.err(p("lamp"), "only applies with colour = \"dye\" or style = \"projector\"");
        }
        render.dye_mix = r.dye_mix.unwrap_or(DyeMix::Absorb);
        if let Some(lamp) = &r.lamp {
            render.lamp = self.colour(p("lamp"), lamp);
        }
    }
}
