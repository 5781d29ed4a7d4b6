//! Validation of the tension keys: `[[fluid]] surface_tension` (free surfaces, Akinci et al.
//! 2013) and `interface_tension` (between immiscible fluids, CSF), both WCSPH only.

use super::super::Fluid;
use super::super::locate::KeyPath;
use super::super::schema::{RawScene, Solver};
use super::Checker;

/// The largest σ taken, N/m: a hundred times water's 0.072. More would only be a typing slip;
/// the time step such a tension needs is checked by the guard, not here.
const MAX_TENSION: f64 = 10.0;

impl Checker {
    pub(super) fn tension(&mut self, raw: &RawScene, solver: Solver, fluids: &mut [Fluid]) {
        let immiscible = fluids.iter().any(|f| !f.miscible);
        for (i, (f, fluid)) in raw.fluid.iter().zip(fluids.iter_mut()).enumerate() {
            let p = |key| KeyPath::entry("fluid", i, key);
            for (key, value) in [("surface_tension", f.surface_tension), ("interface_tension", f.interface_tension)] {
                let Some(v) = value else { continue };
                let sigma = self.in_range(p(key), v, 0.0, MAX_TENSION);
                if solver != Solver::Wcsph {
                    self.err(p(key), "only applies with solver = \"wcsph\"");
                }
                if key == "surface_tension" {
                    fluid.surface_tension = sigma;
                } else {
                    if !immiscible {
                        self.err(
                            p(key),
                            "acts between immiscible fluids: set miscible = false on this fluid or another one",
                        );
                    }
                    fluid.interface_tension = sigma;
                }
            }
        }
    }
}
