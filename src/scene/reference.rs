//! Every scene key with its type, default and unit: the one source for `liquidlight keys` and for
//! the scene reference in docs/scene-reference.md (a test keeps the two equal and checks that the parser
//! accepts exactly these keys).

/// One documented scene key.
#[derive(Debug)]
pub struct KeyDoc {
    /// `""` for top-level keys, else the table (`time`, `world`, …); `fluid`, `block` and
    /// `barrier` are arrays of tables.
    pub table: &'static str,
    pub key: &'static str,
    pub kind: &'static str,
    pub default: &'static str,
    pub doc: &'static str,
}

const fn k(
    table: &'static str,
    key: &'static str,
    kind: &'static str,
    default: &'static str,
    doc: &'static str,
) -> KeyDoc {
    KeyDoc { table, key, kind, default, doc }
}

pub const KEYS: &[KeyDoc] = &[
    k("", "name", "string", "file name", "Title shown by `liquidlight scenes` and `check`."),
    k(
        "",
        "dimensions",
        "2 or 3",
        "required",
        "2: true 2D (2-vectors); 3: 3D. Every vector in the file has this many components.",
    ),
    k("", "seed", "integer ≥ 0", "1", "Seeds random placement and random colours; same seed, same bits."),
    k(
        "",
        "solver",
        "\"muller2003\" | \"wcsph\" | \"isph\"",
        "\"muller2003\"",
        "The SPH method: the thesis' seed model; weakly compressible SPH (Tait equation of state with c0² = `stiffness`, Wendland C2 kernel, Monaghan artificial and Morris laminar viscosity); or incompressible SPH (a pressure Poisson solve per step, Cummins & Rudman 1999, Shao & Lo 2003: steps limited by the flow speed, not by `stiffness`).",
    ),
    k("time", "dt", "s, > 0", "required", "Time step."),
    k("time", "duration", "s, > 0", "required", "Simulated time; `--duration` overrides it."),
    k(
        "time",
        "integrator",
        "\"leapfrog\" | \"euler\"",
        "\"leapfrog\"",
        "Leap-frog with the Euler half-step start (thesis §2.2.4), or forward Euler (eq. 2.25) for comparison.",
    ),
    k(
        "time",
        "adaptive",
        "true | false",
        "false",
        "Choose each step from the CFL, force and viscous limits, at most `dt`; frames still land on 1/fps.",
    ),
    k(
        "time",
        "cfl",
        "0.01 to 1",
        "0.4; 0.125 with wcsph",
        "With `adaptive`: dt ≤ cfl · h / (c + v_max), c = √k the sound speed. WCSPH's dam break and columns keep their accuracy at 0.4 with 4× fewer steps; its Taylor–Green vortex needs ≤ 0.125. isph: c = 0, and the force step is ¼ cfl √(h/a_max); 0.08 keeps a column at rest within 0.1 % of ρ0.",
    ),
    k("world", "gravity", "m/s², vector", "[0, -9.81(, 0)]", "Gravity, added directly to the acceleration."),
    k("world", "box_min", "m, vector", "required", "Lower corner of the tank (walls)."),
    k("world", "box_max", "m, vector", "required", "Upper corner of the tank; each component > `box_min`'s."),
    k("world", "wall_damping", "0 to 1", "1", "α: the velocity is multiplied by it at each wall hit (thesis §2.2.6)."),
    k(
        "world",
        "grid_cell_factor",
        "0.5 to 16",
        "1",
        "Neighbour-grid cell side in units of h (in 3D, half that along x). 1 is fastest; the thesis used 2 and 4.",
    ),
    k(
        "world",
        "gravity_rotation",
        "rad/s",
        "0",
        "Gravity turns about the view axis at this rate and the camera turns with it, so the tank appears to rotate.",
    ),
    k(
        "world",
        "walls",
        "\"reflect\" | \"particles\" | \"periodic\"",
        "\"reflect\"; wcsph, isph: \"particles\"",
        "Damped reflection at the walls; layers of fixed wall particles filling h beyond each face and carrying the fluid's pressure (wcsph: extrapolated, Adami et al. 2012; isph: mirrored with its hydrostatic change, and required); or no walls, the box wrapping around on every axis (wcsph only; every side ≥ 3 h, no barriers).",
    ),
    k("world", "wall_spacing", "m, > 0, ≤ h", "(m/ρ0)^(1/d) of the first fluid", "Spacing of the wall particles."),
    k(
        "world",
        "shape",
        "\"box\" | \"dish\"",
        "\"box\"",
        "The container: the box, or the round dish inscribed in it (a circle in 2D; in 3D an upright cylinder about y). The dish's wall reflects or is made of wall particles, as `walls` says, and the view is masked to it.",
    ),
    k("fluid", "name", "string", "\"fluid\"", "Name that `[[block]] fluid` refers to; unique."),
    k("fluid", "h", "m, > 0", "required", "Kernel support radius; all fluids of a scene share it."),
    k("fluid", "rest_density", "kg/m^d, > 0", "required", "ρ0 in p = k(ρ − ρ0)."),
    k(
        "fluid",
        "stiffness",
        "m²/s², ≥ 0",
        "required",
        "k in p = k(ρ − ρ0); √k is the sound speed. wcsph: c0² in Tait's p = B((ρ/ρ0)^7 − 1), B = ρ0 k/7 (the same sound speed). isph: density errors are corrected as if by p = k(ρ − ρ0), over at least h/√k seconds; √k also scales the artificial viscosity, and does not limit the step.",
    ),
    k(
        "fluid",
        "viscosity",
        "Pa·s, ≥ 0",
        "0",
        "μ, dynamic viscosity (Müller 2003 viscosity force; wcsph: Morris et al. 1997 laminar term).",
    ),
    k(
        "fluid",
        "artificial_viscosity",
        "0 to 1",
        "0.02",
        "wcsph and isph: Monaghan's α, damping of approaching particles (ν ≈ α c0 h / 16 in 2D, c0 = √stiffness).",
    ),
    k(
        "fluid",
        "background_pressure",
        "Pa, ≥ 0",
        "0",
        "wcsph only: the pressure at ρ0, added to Tait's. Keeps p > 0 in a flow without a free surface (the Taylor–Green vortex); leave 0 with a free surface.",
    ),
    k("fluid", "particle_mass", "kg, > 0", "required", "Mass of each particle of this fluid."),
    k(
        "fluid",
        "colour",
        "colour",
        "\"#3070ff\"",
        "Used by `colour = \"fluid\"` (and `\"fixed\"` for the first fluid). Colours are `#rrggbb`, `#rgb` or a CSS name.",
    ),
    k(
        "fluid",
        "dye",
        "string",
        "none",
        "Name of a `[[dye]]` at concentration 1 in this fluid's blocks that give no `dye` or `dyes` of their own.",
    ),
    k(
        "fluid",
        "dyes",
        "{ name = 0 to 1, … }",
        "all 0",
        "Concentrations of several dyes, as the default of this fluid's blocks; give `dye` or `dyes`, not both.",
    ),
    k(
        "fluid",
        "dye_diffusion",
        "m²/s, ≥ 0",
        "0",
        "Diffusivity D of the dyes in this fluid (Cleary & Monaghan 1999); a pair of fluids exchanges dye at 4 D_i D_j/(D_i + D_j), none if either is 0. The total mass of each dye is conserved. A fixed dt must be ≤ 0.125 h²/D; adaptive steps keep to it.",
    ),
    k(
        "fluid",
        "miscible",
        "true or false",
        "true",
        "false: this fluid forms an immiscible pair with every other fluid. Immiscible pairs exchange no dye, and wcsph (the only solver that takes it) switches to its multiphase form: pressure force −Σ m_j (p_i + p_j)/(ρ_i ρ_j) ∇W_ij, density diffusion only within a fluid, hydrostatic start through stacked blocks.",
    ),
    k(
        "fluid",
        "surface_tension",
        "N/m, 0 to 10",
        "0",
        "wcsph only: σ of the fluid's free surface (water 0.072), by Akinci, Akinci & Teschner's (2013) cohesion and curvature forces among the fluid's particles, their coefficient γ = σ/(λ ρ0² h²) from the cohesion's tension of a flat surface in the continuum. Shapes follow (squares round up, drops merge); the Laplace pressure does not yet (docs/validation.md). Needs steps of at most about 0.25 √(ρ0 dx³/(2π σ)) (in 2D with ρ0 per m depth); adaptive steps keep to it.",
    ),
    k(
        "fluid",
        "interface_tension",
        "N/m, 0 to 10",
        "0",
        "wcsph only: σ of the interface between this fluid and the fluids it forms an immiscible pair with (a pair takes the larger of its two values), by the continuum surface force of Brackbill et al. (1992) in Morris's (2000) SPH form. Needs an immiscible pair (`miscible = false` on one of the fluids).",
    ),
    k(
        "block",
        "fluid",
        "string",
        "the only fluid",
        "Which `[[fluid]]` fills the block; required when there are several.",
    ),
    k("block", "min", "m, vector", "required", "Lower corner; the block must lie inside the box."),
    k("block", "max", "m, vector", "required", "Upper corner."),
    k("block", "count", "integer ≥ 1", "—", "Number of particles; give `count` or `spacing`, not both."),
    k("block", "spacing", "m, > 0", "—", "Particle spacing; the count follows from the block size."),
    k(
        "block",
        "placement",
        "\"lattice\" | \"random\"",
        "\"lattice\"",
        "A lattice starts near equilibrium; random is the thesis' seeded uniform fill.",
    ),
    k("block", "velocity", "m/s, vector", "zero", "Initial velocity of the block's particles."),
    k(
        "block",
        "taylor_green",
        "m/s, ≥ 0",
        "none",
        "2D, periodic box: add the Taylor–Green vortex of this amplitude U over the box, u = −U cos(2πx/L) sin(2πy/L), v = U sin(2πx/L) cos(2πy/L); wcsph starts from its pressure.",
    ),
    k("block", "dye", "string", "the fluid's", "Name of a `[[dye]]` the block's particles carry at concentration 1."),
    k(
        "block",
        "dyes",
        "{ name = 0 to 1, … }",
        "the fluid's",
        "Concentrations of several dyes, e.g. `{ cyan = 0.7, amber = 0.3 }`; give `dye` or `dyes`, not both.",
    ),
    k("barrier", "x", "m", "required", "A wall at this x, strictly inside the box, that holds the fluid on each side."),
    k("barrier", "release_at", "s, ≥ 0", "never", "Simulated time at which the barrier disappears."),
    k(
        "dye",
        "name",
        "string",
        "required",
        "Name that `dye` and `dyes` refer to (and the CSV column `dye_NAME`); unique. At most 4 dyes.",
    ),
    k(
        "dye",
        "colour",
        "colour",
        "required",
        "The dye's colour, as `[[fluid]] colour`; mixed in linear RGB by `dye_mix`.",
    ),
    k(
        "dye",
        "absorption",
        "≥ 0",
        "3",
        "a in `dye_mix = \"absorb\"`: at concentration c the dye takes exp(−a c (1 − colour)) of each channel of the light.",
    ),
    k("render", "width", "px, 16 to 8192", "512", "Image width; `--size WxH` overrides."),
    k("render", "height", "px, 16 to 8192", "512", "Image height."),
    k(
        "render",
        "fps",
        "frames per simulated s",
        "30",
        "Frames are taken every 1/fps s from t = 0; at most one per step.",
    ),
    k(
        "render",
        "colour",
        "mode",
        "\"fluid\"",
        "`density`, `velocity`, `fixed`, `random`, `fluid`, `dye`, `black`, `red`, `green` or `blue`.",
    ),
    k(
        "render",
        "dye_mix",
        "\"absorb\" | \"additive\" | \"average\"",
        "\"absorb\"",
        "With `colour = \"dye\"`: Beer–Lambert, lamp × exp(−Σ a_k c_k (1 − colour_k)) per channel (a cyan-blue and yellow make green, as paints do); Σ c_k colour_k clamped (as lights add); or the concentration-weighted mean of the dye colours over the fluid's colour where Σ c < 1. A surface interpolates the concentrations (through the mix's linear part).",
    ),
    k(
        "render",
        "lamp",
        "colour",
        "\"#ffffff\"",
        "The light `dye_mix = \"absorb\"` filters: the colour of undyed fluid.",
    ),
    k("render", "fixed_colour", "colour", "first fluid's colour", "Colour of `colour = \"fixed\"`."),
    k(
        "render",
        "style",
        "\"plain\" | \"projector\"",
        "\"plain\"",
        "How frames are drawn: as the other keys say, or as an overhead projector shows a liquid-light dish: the lamp's light through the interpolated dyes, brighter rims where immiscible fluids meet, a soft glow, the dish's edge vignetted.",
    ),
    k("render", "density_range", "[min, max]", "[0, 2·ρ0]", "Density mapped to hue 0 to 1 (HSV, s = v = 1), clamped."),
    k("render", "vmax", "m/s, > 0", "√(2·|g|·box height)", "Speed drawn white in `velocity` colouring; blue at rest."),
    k("render", "particle_diameter", "m, > 0", "first block's spacing", "Disc (2D) or sphere (3D) diameter."),
    k("render", "background", "colour", "\"#000000\"", "Background colour."),
    k(
        "render",
        "box_outline",
        "colour or \"none\"",
        "\"none\"",
        "Draws the tank walls (and active barriers) in this colour.",
    ),
    k("render", "zoom", "> 0", "1", "Magnification; 1 fits the whole box (2D) or its bounding sphere (3D)."),
    k("render", "projection", "\"orthographic\" | \"perspective\"", "\"orthographic\"", "3D only."),
    k("render", "yaw", "degrees", "30", "3D only: camera orbit about the vertical axis; 0 looks along −z."),
    k("render", "pitch", "degrees, −90 to 90", "20", "3D only: camera elevation; positive looks down."),
    k("render", "fov", "degrees, 1 to 170", "40", "3D only: vertical field of view of the perspective camera."),
    k(
        "render",
        "depth_shading",
        "0 to 1",
        "0.4",
        "3D only: brightness lost from the nearest to the farthest particle, a depth cue.",
    ),
    k(
        "render",
        "frames",
        "true | false",
        "true",
        "false takes no frames at all: nothing is rendered or written (for benchmarks).",
    ),
    k(
        "render",
        "surface",
        "\"none\" | \"marching_squares\"",
        "\"none\"",
        "2D: draw the liquid as the filled contour of the SPH colour field Σ (m/ρ) W, coloured by `colour` from the interpolated field.",
    ),
    k(
        "render",
        "surface_level",
        "0.01 to 10",
        "0.5",
        "Iso-value of the colour field (1 inside the liquid, 0 far outside).",
    ),
    k(
        "render",
        "surface_cell",
        "m, > 0",
        "h/4, ≥ 2 px",
        "Cell of the grid the colour field is sampled on (by default h/4, fine enough for round contours, but no finer than 2 pixels: the fill interpolates between nodes, so finer only costs time).",
    ),
    k(
        "render",
        "surface_outline",
        "\"none\" or { width, colour }",
        "\"none\"",
        "Outline of the surface: width in pixels (0.1 to 100) and colour.",
    ),
    k("render", "particles", "true | false", "true without a surface", "Draw the particles (on top of the surface)."),
    k(
        "render",
        "shading",
        "\"flat\" | \"sphere\"",
        "\"flat\"",
        "3D only: discs darkened with depth, or lit sphere impostors (diffuse and specular) with a depth buffer.",
    ),
];

/// The reference as a Markdown table, one section per table.
pub fn markdown() -> String {
    let mut out = String::new();
    let mut current = None;
    for key in KEYS {
        if current != Some(key.table) {
            current = Some(key.table);
            let title = match key.table {
                "" => "top level".to_owned(),
                t @ ("fluid" | "block" | "barrier" | "dye") => format!("`[[{t}]]` (repeatable)"),
                t => format!("`[{t}]`"),
            };
            out.push_str(&format!("\n#### {title}\n\n| key | type / unit | default | meaning |\n|---|---|---|---|\n"));
        }
        // A `|` inside a cell ("a" | "b") would end the cell: Markdown wants it escaped.
        let cell = |text: &str| text.replace('|', "\\|");
        out.push_str(&format!("| `{}` | {} | {} | {} |\n", key.key, cell(key.kind), cell(key.default), cell(key.doc)));
    }
    out
}
