//! The Rhai API: `vec3`, handles for balls, walls and contacts, model
//! functions, bulk functions, `command()`, callbacks. Every function that touches the model
//! borrows it for its own duration only and returns a Rhai error (with the script position
//! Rhai adds) instead of panicking: a handle to a deleted ball, an unknown wall, a bad value.
//!
//! To add a function: register it in [`register`] (or a new `fn register_xxx` called from
//! there). The twin of a command converts its arguments with `super::convert`, fills the
//! command's spec and calls the executor's run function through [`with_cx`] (never command
//! text); a reader uses [`read`]/[`write`]. List it in [`RHAI_FUNCTIONS`] (name, signature,
//! doc) so `help rhai` and tab completion know it.

pub use super::convert::as_f64;
use super::convert::{balls, check_keys, finite_vec3, int, num, to_vec3, v3r};
use super::{add_callback, SessionHost, Shared};
use crate::core::balls::fix;
use crate::core::math::Shown;
use crate::core::world::Other;
use crate::core::{vec3, Real, ServoTarget, Vec3, World};
use crate::exec::{self, at_least, call_at, Cx, SolveSpec, WallServoSpec};
use crate::lang::{lex, Span};
use rhai::{
    Array, Dynamic, Engine, EvalAltResult, FnPtr, ImmutableString, Map, NativeCallContext, FLOAT,
    INT,
};
use std::rc::Rc;

/// What a Rhai-facing function returns.
pub(super) type R<T> = Result<T, Box<EvalAltResult>>;

/// A 3-vector in Rhai (`vec3(x, y, z)`), type name `vec3`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Vec3R {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vec3R {
    fn v(self) -> Vec3 {
        vec3(self.x, self.y, self.z)
    }
}

/// A handle to a ball, by stable id (type name `Ball`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallRef {
    /// Stable id.
    pub id: u32,
}

/// A handle to a wall, by name (type name `Wall`).
#[derive(Clone, Debug, PartialEq)]
pub struct WallRef {
    /// Name.
    pub name: ImmutableString,
}

/// A contact as it was when `contacts()` was called (type name `Contact`).
#[derive(Clone, Debug)]
pub struct ContactV {
    ball1: BallRef,
    ball2: Dynamic,
    point: Vec3R,
    normal: Vec3R,
    overlap: f64,
    force_normal: f64,
    force_shear: Vec3R,
    force: Vec3R,
    /// Rolling-resistance moment on ball1, N·m.
    rolling_moment: Vec3R,
    /// Kind of the pair's intact bond (`cohesion`, `contact`, `parallel`), if any.
    bond: Option<&'static str>,
}

/// Ball properties, for help and completion (a test checks that every registered one is here).
pub const BALL_PROPERTIES: &[&str] = &[
    "id",
    "pos",
    "vel",
    "spin",
    "radius",
    "mass",
    "density",
    "damp",
    "force",
    "force_applied",
    "stress",
    "stress_tensor",
    "group",
    "contacts",
    "fixity",
    "force_fluid",
];
/// Ball methods, for help and completion.
pub const BALL_METHODS: &[&str] = &["fix", "free", "exists"];
/// Wall properties, for help and completion.
pub const WALL_PROPERTIES: &[&str] = &[
    "name",
    "pos",
    "normal",
    "vel",
    "spin",
    "force",
    "stress",
    "contact_count",
    "servo",
    "stiffness",
    "area",
];
/// Clump properties, for help and completion.
pub const CLUMP_PROPERTIES: &[&str] = &[
    "id", "pos", "vel", "spin", "mass", "volume", "density", "damp", "force", "torque", "inertia",
    "balls",
];
/// Clump methods, for help and completion.
pub const CLUMP_METHODS: &[&str] = &["exists"];
/// vec3 properties and methods, for help and completion.
pub const VEC3_MEMBERS: &[&str] = &["x", "y", "z", "to_array"];

/// The properties and methods a value of the Rhai type `type_name` offers after a `.` (for
/// completion); `None` for a type without any of ballast's.
pub fn members_of(type_name: &str) -> Option<Vec<&'static str>> {
    let (props, methods): (&[&str], &[&str]) = match type_name {
        "Ball" => (BALL_PROPERTIES, BALL_METHODS),
        "Wall" => (WALL_PROPERTIES, &[]),
        "Contact" => (CONTACT_PROPERTIES, &[]),
        "Clump" => (CLUMP_PROPERTIES, CLUMP_METHODS),
        "vec3" => (VEC3_MEMBERS, &[]),
        _ => return None,
    };
    Some(props.iter().chain(methods).copied().collect())
}
/// Contact properties, for help and completion.
pub const CONTACT_PROPERTIES: &[&str] = &[
    "ball1",
    "ball2",
    "point",
    "normal",
    "overlap",
    "force_normal",
    "force_shear",
    "force",
    "rolling_moment",
    "bonded",
    "bond",
];

/// The Rhai functions ballast adds: (name, signature, doc).
pub const RHAI_FUNCTIONS: &[(&str, &str, &str)] = &[
    ("command", "command(text)", "run command-language text (one or more lines); errors are Rhai errors"),
    ("cycle", "cycle(n) -> steps", "take n steps (callbacks run between steps); returns the steps taken"),
    ("solve", "solve(#{ratio, cycles, time, servo}) -> #{steps, converged, ratio, servo_error}", "cycle to a criterion, as `model solve`"),
    ("time", "time()", "model time, s"),
    ("step", "step()", "steps taken"),
    ("timestep", "timestep()", "timestep of the next step, s"),
    ("ball_count", "ball_count()", "number of balls"),
    ("unbalanced", "unbalanced()", "mean unbalanced-force ratio"),
    ("produced", "produced()", "balls deleted at destroy boundaries"),
    ("kinetic_energy", "kinetic_energy()", "kinetic energy, J"),
    ("gravity", "gravity()", "gravity vector, m/s^2"),
    ("balls", "balls()", "array of handles of every ball"),
    ("ball", "ball(id)", "handle of the ball with this id (error if none)"),
    ("balls_in", "balls_in(#{box: [xl,xu,yl,yu,zl,zu]} or #{sphere: [x,y,z,r]})", "handles of the balls whose centre lies inside"),
    ("contacts", "contacts()", "array of the contacts of the last step with the forces they applied, dashpots included (values, taken now)"),
    ("wall", "wall(name)", "handle of the wall of this name (error if none)"),
    ("walls", "walls()", "array of handles of every wall"),
    ("servo", "servo(wall_name, stress [, #{gain, vmax, area}]) or servo(wall_name, (), #{force, ...})", "servo a wall to a normal stress, Pa (or a force, N), as `wall servo`; vmax m/s, area m^2"),
    ("servo_off", "servo_off(wall_name)", "stop a wall's servo and its normal velocity, as `wall servo name W off`"),
    ("ball_servo", "ball_servo(name, stress or (), #{balls, direction, area, force, gain, vmax})", "a rigid group of balls under a servo, as `ball servo`: balls (a group name or an array of ids), direction (vec3), area (m^2), stress (Pa) or force (N), gain (-), vmax (m/s); a given group keeps what is left out; prints the group's state"),
    ("ball_servo_off", "ball_servo_off(name)", "stop a rigid group's servo and dissolve it (its balls stay fixed, at rest)"),
    ("rigid_group", "rigid_group(name) -> #{stress, normal_force, force, position, velocity, direction, stiffness, target, balls}", "a rigid group now: stress (Pa, () without an area), forces (N), mean ball centre (m), velocity (m/s), stiffness (N/m), ball ids"),
    ("generate", "generate(#{number, radius, gauss, cutoff, box, tries, group, density, seed}) -> #{placed, requested, attempts, porosity, first_id}", "random non-overlapping balls, as `ball generate`; radius: R or [RLO, RHI]; gauss: true (mean (RLO+RHI)/2, std (RHI-RLO)/2); cutoff: [LO, HI] x mean (implies gauss); density kg/m^3 (2650); seed: restart the random stream from it first; shows progress like the command"),
    ("distribute", "distribute(#{porosity, radius, gauss, cutoff, box, group, density, seed}) -> #{placed, porosity, nominal_porosity, relax_steps, overlap}", "overlapping placement to a porosity, then relaxation, as `ball distribute`"),
    ("expand", "expand(P) or expand(#{porosity, box, tolerance, growth, relax}) -> #{porosity, factor, rounds, steps, converged}", "radius expansion to porosity P, as `ball expand`"),
    ("porosity", "porosity() or porosity(#{box: [xl,xu,yl,yu,zl,zu]} or #{sphere: [x,y,z,r]})", "porosity of the domain or a region (exact volumes, overlaps subtracted)"),
    ("measure", "measure(name or #{box}/#{sphere}) -> #{porosity, coordination, stress, mean_stress, balls, contacts, volume}", "a measurement region now; stress: 3x3 array, Pa, compression positive (Love-Weber)"),
    ("measure_create", "measure_create(name, #{box} or #{sphere})", "create a named measurement region, as `measure create`"),
    ("contact_force_stats", "contact_force_stats([#{box|sphere, balls_only, walls_only, group, bins}]) -> #{count, mean, max, min, std, mean_normal, histogram, bin_width}", "statistics of contact force magnitudes, N (all contacts, or those kept)"),
    ("produced_faces", "produced_faces() -> #{x-low, x-high, y-low, y-high, z-low, z-high}", "balls deleted at each destroy face"),
    ("domain_box", "domain_box() -> [xl,xu,yl,yu,zl,zu] or ()", "the model domain, m"),
    ("servo_error", "servo_error() -> float or ()", "largest relative error |sigma - target| / target over the active servos"),
    ("ball_stresses", "ball_stresses() -> array", "bulk: mean stress of every ball, Pa, compression positive (dense order)"),
    ("callback", "callback(fn_ptr_or_name, every)", "call a function of no argument every N steps"),
    ("on_bond_break", "fn on_bond_break(e) { ... }", "defined by you: called once per bond broken in a step, e as in bond_events()"),
    ("bond", "bond(#{normal_strength, shear_strength [, gap, group]})", "contact bonds (force only) on the pairs touching now, as `contact bond`: strengths N, gap m; group: only that ball group's pairs"),
    ("parallel_bond", "parallel_bond(#{kn, normal_strength, shear_strength [, ks, radius_multiplier, gap, group]})", "parallel bonds on the pairs touching now, as `contact parallel-bond`: kn, ks Pa/m, strengths Pa, gap m"),
    ("bond_count", "bond_count()", "intact bonds (cohesion, contact and parallel)"),
    ("bond_breaks", "bond_breaks()", "bonds broken so far"),
    ("bond_events", "bond_events([since]) -> array of #{step, time, ball1, ball2, kind, mode, point}", "breakages so far (from index since)"),
    ("clumps", "clumps()", "array of handles of every clump: c.id, pos, vel, spin, mass, volume, density, inertia (3x3, kg m^2), force, torque, damp, balls; set pos, vel, spin, damp"),
    ("clump", "clump(id)", "handle of the clump with this id (error if none)"),
    ("clump_template", "clump_template(name, [x, y, z, r, ...])", "define a named clump shape, as `clump template`: centre and radius of each sphere, m"),
    ("clump_create", "clump_create(#{template or spheres, position [, rotation, scale, density, velocity, spin, damp, group]}) -> Clump", "one clump, as `clump create`: spheres [x, y, z, r, ...] m, position m, rotation rad (axis times angle), density kg/m^3, velocity m/s, spin rad/s; returns its handle"),
    ("clump_generate", "clump_generate(#{template, number [, box, scale, tries, density, group]}) -> placed", "N random non-overlapping clumps of a template, as `clump generate`: box [xl, xu, yl, yu, zl, zu] m, scale a number or [lo, hi]; returns how many were placed"),
    ("remove_callback", "remove_callback(name)", "stop calling a callback"),
    ("ids", "ids()", "bulk: array of every ball id (dense order, as the other bulk functions)"),
    ("positions", "positions()", "bulk: array of every ball position (vec3), m"),
    ("positions_flat", "positions_flat()", "bulk: [x0,y0,z0, x1,...] as floats, m (fastest)"),
    ("velocities", "velocities()", "bulk: array of every ball velocity (vec3), m/s"),
    ("radii", "radii()", "bulk: array of every ball radius, m"),
    ("masses", "masses()", "bulk: array of every ball mass, kg"),
    ("set_velocities", "set_velocities(array of vec3)", "bulk: set every ball velocity (same order as positions())"),
    ("set_positions", "set_positions(array of vec3)", "bulk: move every ball"),
    ("set_forces_applied", "set_forces_applied(array of vec3)", "bulk: set every ball's applied force, N"),
    ("scale_velocities", "scale_velocities(f)", "bulk: multiply every ball velocity and spin by f"),
    ("pressure_gradient", "pressure_gradient(vec3 [, porosity or #{porosity, cells, box, interval}])", "fluid gradient: drag -grad p/(1-n) V on every ball, Pa/m (porosity: a number or \"local\")"),
    ("fluid_grid", "fluid_grid(#{cells, viscosity, density, inlet, outlet, interval, box})", "fluid grid; inlet/outlet as [\"x-low\", P]"),
    ("fluid_off", "fluid_off()", "switch the fluid coupling off"),
    ("fluid_update", "fluid_update()", "recompute porosity, pressure, velocity and fluid forces now"),
    ("fluid_cells", "fluid_cells() -> #{nx, ny, nz, count, lo, hi, size} or ()", "the fluid grid"),
    ("fluid_cell", "fluid_cell(i, j, k) or fluid_cell(index)", "#{porosity, pressure, gradient, velocity, ball_velocity, beta, centre}"),
    ("fluid_field", "fluid_field(name) -> array", "per cell (index i + nx (j + ny k)): porosity, pressure, speed, velocity-x|y|z, gradient-x|y|z, beta, solid"),
    ("plot_reference", "plot_reference()", "the current ball positions become the reference of color_by \"displacement\", as `plot reference`"),
    ("plot_balls", "plot_balls(file [, #{color_by, forces, bonds, velocity, view, slice, limits, size, title}])", "ball picture, PNG or SVG by extension, as `plot balls`"),
    ("plot_history", "plot_history(file, name or [names] [, #{size, title, step}])", "line chart of histories, as `plot history`"),
    ("plot_fluid", "plot_fluid(file [, #{field, view, size}])", "map of the fluid pressure or porosity, as `plot fluid`"),
    ("history", "history(name, quantity or Fn(\"f\") [, every])", "record a quantity (\"wall.stress name top\") or a function every N steps (default 10), as `history add`"),
    ("history_values", "history_values(name) -> array", "the values recorded by a history"),
    ("save", "save(file)", "save the whole state (model, histories, globals, functions, callbacks), as `model save`"),
    ("restore", "restore(file)", "restore a saved state, as `model restore`"),
    ("export_vtk", "export_vtk(prefix [, every or #{every, ascii}])", "VTK files for ParaView, as `export vtk`"),
    ("export_hdf5", "export_hdf5(file [, #{append, every}])", "HDF5 snapshot (feature `hdf5`), as `export hdf5`"),
    ("export_html", "export_html(file [, #{color_by, forces, walls, series, every, balls, group}])", "self-contained 3D web page of the balls, as `export html`; its range: balls (a group name or an array of ids) or group"),
    ("vec3", "vec3(x, y, z)", "a vector: .x .y .z, + - * /, dot, cross, norm, normalize"),
    ("dot", "dot(a, b)", "dot product of two vec3"),
    ("cross", "cross(a, b)", "cross product of two vec3"),
    ("norm", "norm(v)", "length of a vec3"),
    ("normalize", "normalize(v)", "unit vector along v"),
];

/// `help rhai`.
pub fn api_help() -> String {
    let mut s = String::from(
        "The Rhai API (FISH in Rhai). Rhai runs between steps, on one thread.\n\
         A `define ... end` block in a command file, a .rhai file (`script call`, `ballast run`),\n\
         or a REPL line that is not a command, runs Rhai. See also `help globals`, `help stdlib`.\n\nFunctions:\n",
    );
    let w = RHAI_FUNCTIONS
        .iter()
        .map(|(_, sig, _)| sig.len())
        .max()
        .unwrap_or(0)
        .min(48);
    for (_, sig, doc) in RHAI_FUNCTIONS {
        s.push_str(&format!("  {sig:<w$}  {doc}\n"));
    }
    s.push_str("\nFiles and jobs (for studies that drive many runs; changing files needs --allow-files, jobs --allow-jobs):\n");
    for (_, sig, doc) in super::SYS_FUNCTIONS {
        s.push_str(&format!("  {sig:<w$}  {doc}\n"));
    }
    s.push_str(&format!(
        "\nBall handles (b = ball(3), for b in balls()):\n  properties: {}\n  settable: pos, vel, spin, radius, density, damp, force_applied, group\n  \
         methods: b.fix(), b.free(), b.fix(\"velocity-z\"), b.free(\"spin\"), b.exists()\n  \
         a handle to a deleted ball is an error. `force` is the resultant of the last step (contacts, gravity,\n  \
         damping, applied); `stress` the mean stress, Pa (compression positive); `contacts` an array of contacts.\n\
         `stress_tensor` the ball's mean stress tensor [[xx,xy,xz],[yx,yy,yz],[zx,zy,zz]], Pa.\n\
         Wall handles (w = wall(\"top\")): {}; settable: vel, spin, pos\n  \
         `stiffness` the summed normal stiffness of its contacts, N/m; `area` its area, m^2 (() if unbounded).\n\
         Clump handles (k = clump(1), for k in clumps()): {}; settable: pos, vel, spin, damp\n  \
         methods: k.exists(); `balls` the member balls' handles; `inertia` the world-frame inertia tensor, kg m^2.\n\
         Contacts (for c in contacts()): {}\n  ball2 is a Ball or a Wall; force is the force on ball1, N;\n  \
         rolling_moment the rolling-resistance moment on ball1, N m (zero without rolling-friction).\n\
         vec3 values: {}; settable: x, y, z\n  \
         (and v[0], v[1], v[2]); a + b, a - b, a * s, s * a, a / s; a == b, a != b.\n\
         Every value above also has to_string() and to_debug() (what print and the REPL show); handles\n  \
         compare with == and != (the same ball, wall or clump).\n\n\
         Example:\n  define\n    let n = 0;\n    fn tick() {{ n += 1; if ball_count() > 0 {{ print(ball(0).pos.z); }} }}\n  end\n  \
         callback add tick every 100\n",
        BALL_PROPERTIES.join(", "),
        WALL_PROPERTIES.join(", "),
        CLUMP_PROPERTIES.join(", "),
        CONTACT_PROPERTIES.join(", "),
        VEC3_MEMBERS.join(", ")
    ));
    s
}

/// The error of a Rhai call made while the model is borrowed (inside a step).
pub(super) fn busy() -> Box<EvalAltResult> {
    "the model is busy (a step is running)".into()
}

pub(super) fn ball_index(w: &World, id: u32) -> R<usize> {
    w.balls()
        .index(id)
        .ok_or_else(|| exec::missing_ball(w, id).into())
}

fn wall_index(w: &World, name: &str) -> R<usize> {
    w.wall_index(name).ok_or_else(|| {
        let names: Vec<&str> = w.walls().iter().map(|w| w.name.as_str()).collect();
        if names.is_empty() {
            format!("no wall is named '{name}' (there are no walls)").into()
        } else {
            format!("no wall is named '{name}' (walls: {})", names.join(", ")).into()
        }
    })
}

/// Run `f` on the model, read-only.
pub(super) fn read<T>(sh: &Shared, f: impl FnOnce(&World) -> R<T>) -> R<T> {
    let m = sh.model.try_borrow().map_err(|_| busy())?;
    f(&m.world)
}

/// Run `f` on the model, mutably.
pub(super) fn write<T>(sh: &Shared, f: impl FnOnce(&mut World) -> R<T>) -> R<T> {
    let mut m = sh.model.try_borrow_mut().map_err(|_| busy())?;
    f(&mut m.world)
}

fn contact_values(w: &World) -> Vec<ContactV> {
    w.contacts()
        .into_iter()
        .map(|c| ContactV {
            ball1: BallRef {
                id: w.balls().id[c.ball1],
            },
            ball2: match c.other {
                Other::Ball(j) => Dynamic::from(BallRef {
                    id: w.balls().id[j],
                }),
                Other::Wall(k) => Dynamic::from(WallRef {
                    name: w.walls()[k].name.as_str().into(),
                }),
            },
            point: v3r(&c.point),
            normal: v3r(&c.normal),
            overlap: c.overlap,
            force_normal: c.force_normal,
            force_shear: v3r(&c.force_shear),
            force: v3r(&c.force()),
            rolling_moment: v3r(&c.rolling_moment),
            bond: c.bond.map(|k| k.name()),
        })
        .collect()
}

/// Mean stress of ball `i`, Pa (PFC's ball stress, compression positive).
fn ball_stress(w: &World, i: usize) -> f64 {
    // Mean of the ball stress tensor (compression positive), from the ball's own contacts.
    crate::core::measure::mean_stress(&w.ball_stress(i))
}

fn fix_bits(what: &str) -> R<u8> {
    Ok(match what.to_lowercase().as_str() {
        "velocity" => fix::VEL,
        "velocity-x" => fix::VX,
        "velocity-y" => fix::VY,
        "velocity-z" => fix::VZ,
        "spin" => fix::SPIN,
        "all" => fix::VEL | fix::SPIN,
        other => {
            return Err(format!(
            "unknown fixity '{other}' (velocity, velocity-x, velocity-y, velocity-z, spin, all)"
        )
            .into())
        }
    })
}

/// Runs executor code from inside a native function.
pub(super) fn with_cx<T>(
    ctx: &NativeCallContext,
    sh: &Rc<Shared>,
    name: &str,
    f: impl FnOnce(&mut Cx) -> exec::ExecResult<T>,
) -> R<T> {
    let mut host = SessionHost::new(ctx.engine(), sh.clone());
    // An empty source: errors name the function (`<name>`), Rhai adds the position.
    let file = format!("<{name}>");
    let script = lex(&file, "").expect("empty source lexes");
    let r = {
        let mut cx = Cx {
            model: &sh.model,
            host: &mut host,
            script: &script,
        };
        f(&mut cx)
    };
    r.map_err(|e| host.to_rhai(e))
}

/// Registers every type and function.
pub fn register(engine: &mut Engine, sh: &Rc<Shared>) {
    register_vec3(engine);
    register_ball(engine, sh);
    register_wall(engine, sh);
    register_contact(engine);
    register_model(engine, sh);
    register_bulk(engine, sh);
    register_rigid(engine, sh);
}

/// The spec of `ball_servo(name, stress or (), #{balls, direction, area, force, gain, vmax})`:
/// the keywords of `ball servo` (`vmax` or `velocity_max` for `velocity-max`).
fn ball_servo_spec(name: &str, stress: &Dynamic, opts: &Map) -> R<exec::BallServoSpec> {
    check_keys(
        opts,
        &[
            "balls",
            "direction",
            "area",
            "force",
            "gain",
            "vmax",
            "velocity_max",
        ],
        "ball_servo",
    )?;
    let real = |k: &str| opts.get(k).map(|v| num(v, k)).transpose();
    let mut spec = exec::BallServoSpec {
        name: name.to_string(),
        balls: opts
            .get("balls")
            .map(|v| balls(v, "balls"))
            .transpose()?
            .unwrap_or_default(),
        direction: opts
            .get("direction")
            .map(|v| to_vec3(v, "direction"))
            .transpose()?,
        area: real("area")?,
        gain: real("gain")?,
        velocity_max: real("vmax")?.or(real("velocity_max")?),
        ..Default::default()
    };
    if !stress.is_unit() {
        spec.target = Some(ServoTarget::Stress(num(stress, "stress")?));
    }
    if let Some(f) = real("force")? {
        spec.target = Some(ServoTarget::Force(f));
    }
    Ok(spec)
}

/// `ball_servo`, `ball_servo_off`, `rigid_group`: rigid groups of balls under a servo.
fn register_rigid(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn(
        "ball_servo",
        move |ctx: NativeCallContext, name: &str, stress: Dynamic, opts: Map| -> R<()> {
            let spec = ball_servo_spec(name, &stress, &opts)?;
            with_cx(&ctx, &s, "ball_servo", |cx| {
                exec::ball_servo_run(cx, &spec, &call_at)
            })
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "ball_servo_off",
        move |ctx: NativeCallContext, name: &str| -> R<()> {
            let spec = exec::BallServoSpec {
                name: name.to_string(),
                off: true,
                ..Default::default()
            };
            with_cx(&ctx, &s, "ball_servo_off", |cx| {
                exec::ball_servo_run(cx, &spec, &call_at)
            })
        },
    );
    let s = sh.clone();
    engine.register_fn("rigid_group", move |name: &str| -> R<Map> {
        read(&s, |w| {
            let k = w
                .rigid_index(name)
                .ok_or_else(|| format!("rigid_group: no rigid group is named '{name}'"))?;
            let g = &w.rigid()[k];
            let mut m = Map::new();
            m.insert(
                "stress".into(),
                g.stress().map_or(Dynamic::UNIT, Dynamic::from),
            );
            m.insert("normal_force".into(), g.normal_force().into());
            m.insert("force".into(), Dynamic::from(v3r(&g.force)));
            m.insert("position".into(), Dynamic::from(v3r(&w.rigid_position(k))));
            m.insert("velocity".into(), Dynamic::from(v3r(&g.vel)));
            m.insert("direction".into(), Dynamic::from(v3r(&g.direction)));
            m.insert("stiffness".into(), g.stiffness_sum.into());
            m.insert("target".into(), g.servo.target_value().into());
            m.insert(
                "balls".into(),
                g.members
                    .iter()
                    .map(|&id| Dynamic::from(id as INT))
                    .collect::<Array>()
                    .into(),
            );
            Ok(m)
        })
    });
}

fn register_vec3(engine: &mut Engine) {
    engine.register_type_with_name::<Vec3R>("vec3");
    engine.register_fn("vec3", |x: Dynamic, y: Dynamic, z: Dynamic| -> R<Vec3R> {
        Ok(Vec3R {
            x: num(&x, "x")?,
            y: num(&y, "y")?,
            z: num(&z, "z")?,
        })
    });
    engine.register_fn("vec3", |a: Array| -> R<Vec3R> {
        Ok(v3r(&to_vec3(&Dynamic::from_array(a), "vec3(array)")?))
    });
    engine.register_get_set("x", |v: &mut Vec3R| v.x, |v: &mut Vec3R, x: FLOAT| v.x = x);
    engine.register_get_set("y", |v: &mut Vec3R| v.y, |v: &mut Vec3R, y: FLOAT| v.y = y);
    engine.register_get_set("z", |v: &mut Vec3R| v.z, |v: &mut Vec3R, z: FLOAT| v.z = z);
    engine.register_fn("+", |a: Vec3R, b: Vec3R| v3r(&(a.v() + b.v())));
    engine.register_fn("-", |a: Vec3R, b: Vec3R| v3r(&(a.v() - b.v())));
    engine.register_fn("-", |a: Vec3R| v3r(&(-a.v())));
    engine.register_fn("*", |a: Vec3R, s: FLOAT| v3r(&(a.v() * s)));
    engine.register_fn("*", |s: FLOAT, a: Vec3R| v3r(&(a.v() * s)));
    engine.register_fn("*", |a: Vec3R, s: INT| v3r(&(a.v() * s as f64)));
    engine.register_fn("*", |s: INT, a: Vec3R| v3r(&(a.v() * s as f64)));
    engine.register_fn("/", |a: Vec3R, s: FLOAT| v3r(&(a.v() / s)));
    engine.register_fn("/", |a: Vec3R, s: INT| v3r(&(a.v() / s as f64)));
    engine.register_fn("==", |a: Vec3R, b: Vec3R| a == b);
    engine.register_fn("!=", |a: Vec3R, b: Vec3R| a != b);
    engine.register_fn("dot", |a: Vec3R, b: Vec3R| a.v().dot(&b.v()));
    engine.register_fn("cross", |a: Vec3R, b: Vec3R| v3r(&a.v().cross(&b.v())));
    engine.register_fn("norm", |a: Vec3R| a.v().norm());
    engine.register_fn("normalize", |a: Vec3R| -> R<Vec3R> {
        let n = a.v().norm();
        if n > 0.0 && n.is_finite() {
            Ok(v3r(&(a.v() / n)))
        } else {
            Err("cannot normalize a zero vector".into())
        }
    });
    engine.register_fn("to_array", |a: Vec3R| -> Array {
        vec![a.x.into(), a.y.into(), a.z.into()]
    });
    engine.register_indexer_get(|a: &mut Vec3R, i: INT| -> R<FLOAT> {
        match i {
            0 => Ok(a.x),
            1 => Ok(a.y),
            2 => Ok(a.z),
            _ => Err(format!("vec3 index {i} out of range (0, 1, 2)").into()),
        }
    });
    let show = |a: &mut Vec3R| format!("vec3({}, {}, {})", Shown(a.x), Shown(a.y), Shown(a.z));
    engine.register_fn("to_string", show);
    engine.register_fn("to_debug", show);
}

macro_rules! ball_get {
    ($engine:expr, $sh:expr, $name:expr, |$w:ident, $i:ident| $body:expr) => {{
        let s = $sh.clone();
        $engine.register_get($name, move |b: &mut BallRef| -> R<_> {
            read(&s, |$w| {
                let $i = ball_index($w, b.id)?;
                Ok($body)
            })
        });
    }};
}

macro_rules! ball_set {
    ($engine:expr, $sh:expr, $name:expr, |$w:ident, $i:ident, $v:ident| $body:expr) => {{
        let s = $sh.clone();
        $engine.register_set($name, move |b: &mut BallRef, $v: Dynamic| -> R<()> {
            write(&s, |$w| {
                let $i = ball_index($w, b.id)?;
                $body
            })
        });
    }};
}

fn register_ball(engine: &mut Engine, sh: &Rc<Shared>) {
    engine.register_type_with_name::<BallRef>("Ball");
    engine.register_get("id", |b: &mut BallRef| b.id as INT);
    ball_get!(engine, sh, "pos", |w, i| v3r(&w.balls().pos[i]));
    ball_get!(engine, sh, "vel", |w, i| v3r(&w.balls().vel[i]));
    ball_get!(engine, sh, "spin", |w, i| v3r(&w.balls().spin[i]));
    ball_get!(engine, sh, "radius", |w, i| w.balls().radius[i]);
    ball_get!(engine, sh, "mass", |w, i| w.balls().mass[i]);
    ball_get!(engine, sh, "density", |w, i| w.balls().density(i));
    ball_get!(engine, sh, "damp", |w, i| w.balls().damp[i]);
    ball_get!(engine, sh, "force", |w, i| v3r(&w.balls().force[i]));
    ball_get!(engine, sh, "force_applied", |w, i| v3r(&w
        .balls()
        .applied(i)));
    ball_get!(engine, sh, "stress", |w, i| ball_stress(w, i));
    ball_get!(engine, sh, "fixity", |w, i| w.balls().fixity[i] as INT);
    ball_get!(engine, sh, "group", |w, i| ImmutableString::from(
        w.groups()
            .get(w.balls().group[i] as usize)
            .map(String::as_str)
            .unwrap_or("default")
    ));
    ball_get!(engine, sh, "contacts", |w, i| {
        let id = w.balls().id[i];
        let mut a = Array::new();
        for c in contact_values(w) {
            let other_is = c
                .ball2
                .clone()
                .try_cast::<BallRef>()
                .is_some_and(|b| b.id == id);
            if c.ball1.id == id || other_is {
                a.push(Dynamic::from(c));
            }
        }
        a
    });
    ball_set!(engine, sh, "pos", |w, i, v| {
        let p = finite_vec3(&v, "pos")?;
        w.set_position(i, p).map_err(|e| e.to_string().into())
    });
    ball_set!(engine, sh, "vel", |w, i, v| {
        w.balls_mut().vel_mut()[i] = finite_vec3(&v, "vel")?;
        Ok(())
    });
    ball_set!(engine, sh, "spin", |w, i, v| {
        w.balls_mut().spin_mut()[i] = finite_vec3(&v, "spin")?;
        Ok(())
    });
    ball_set!(engine, sh, "force_applied", |w, i, v| {
        let f = finite_vec3(&v, "force_applied")?;
        w.balls_mut().set_applied(i, f);
        Ok(())
    });
    ball_set!(engine, sh, "radius", |w, i, v| w
        .set_radius(i, num(&v, "radius")?)
        .map_err(|e| e.to_string().into()));
    ball_set!(engine, sh, "density", |w, i, v| w
        .set_density(i, num(&v, "density")?)
        .map_err(|e| e.to_string().into()));
    ball_set!(engine, sh, "damp", |w, i, v| w
        .set_local_damping(i, num(&v, "damp")?)
        .map_err(|e| e.to_string().into()));
    ball_set!(engine, sh, "group", |w, i, v| {
        let name = v
            .into_string()
            .map_err(|t| format!("group must be a string, got {t}"))?;
        let g = w.group_id(&name).map_err(|e| e.to_string())?;
        w.set_group(i, g).map_err(|e| e.to_string().into())
    });
    for (name, free) in [("fix", false), ("free", true)] {
        let s = sh.clone();
        engine.register_fn(name, move |b: &mut BallRef| -> R<()> {
            write(&s, |w| {
                let i = ball_index(w, b.id)?;
                let bits = fix::VEL | fix::SPIN;
                let old = w.balls().fixity[i];
                w.set_fixity(i, if free { old & !bits } else { old | bits });
                Ok(())
            })
        });
        let s = sh.clone();
        engine.register_fn(name, move |b: &mut BallRef, what: &str| -> R<()> {
            let bits = fix_bits(what)?;
            write(&s, |w| {
                let i = ball_index(w, b.id)?;
                let old = w.balls().fixity[i];
                w.set_fixity(i, if free { old & !bits } else { old | bits });
                Ok(())
            })
        });
    }
    let s = sh.clone();
    engine.register_fn("exists", move |b: &mut BallRef| -> R<bool> {
        read(&s, |w| Ok(w.balls().index(b.id).is_some()))
    });
    engine.register_fn("==", |a: BallRef, b: BallRef| a == b);
    engine.register_fn("!=", |a: BallRef, b: BallRef| a != b);
    let show = |b: &mut BallRef| format!("Ball({})", b.id);
    engine.register_fn("to_string", show);
    engine.register_fn("to_debug", show);
}

macro_rules! wall_get {
    ($engine:expr, $sh:expr, $name:expr, |$w:ident, $k:ident| $body:expr) => {{
        let s = $sh.clone();
        $engine.register_get($name, move |h: &mut WallRef| -> R<_> {
            read(&s, |$w| {
                let $k = wall_index($w, &h.name)?;
                Ok($body)
            })
        });
    }};
}

fn register_wall(engine: &mut Engine, sh: &Rc<Shared>) {
    engine.register_type_with_name::<WallRef>("Wall");
    engine.register_get("name", |h: &mut WallRef| h.name.clone());
    wall_get!(engine, sh, "pos", |w, k| v3r(&w.walls()[k].point));
    wall_get!(engine, sh, "normal", |w, k| v3r(&w.walls()[k].normal));
    wall_get!(engine, sh, "vel", |w, k| v3r(&w.walls()[k].vel));
    wall_get!(engine, sh, "spin", |w, k| v3r(&w.walls()[k].spin));
    wall_get!(engine, sh, "force", |w, k| v3r(&w.walls()[k].force));
    wall_get!(engine, sh, "stress", |w, k| w.wall_stress(k).unwrap_or(0.0));
    wall_get!(
        engine,
        sh,
        "contact_count",
        |w, k| w.walls()[k].contact_count as INT
    );
    wall_get!(engine, sh, "servo", |w, k| {
        let mut m = Map::new();
        if let Some(s) = &w.walls()[k].servo {
            let (kind, t) = match s.target {
                ServoTarget::Stress(t) => ("stress", t),
                ServoTarget::Force(t) => ("force", t),
            };
            m.insert(kind.into(), t.into());
            m.insert("gain".into(), s.gain.into());
            m.insert("vmax".into(), s.velocity_max.into());
        }
        m
    });
    for (prop, which) in [("vel", 0), ("spin", 1), ("pos", 2)] {
        let s = sh.clone();
        engine.register_set(prop, move |h: &mut WallRef, v: Dynamic| -> R<()> {
            let v = finite_vec3(&v, prop)?;
            write(&s, |w| {
                let k = wall_index(w, &h.name)?;
                match which {
                    0 => w.set_wall_velocity(k, v),
                    1 => w.set_wall_spin(k, v),
                    _ => w.set_wall_position(k, v),
                }
                .map_err(|e| e.to_string().into())
            })
        });
    }
    let show = |h: &mut WallRef| format!("Wall({})", h.name);
    engine.register_fn("to_string", show);
    engine.register_fn("to_debug", show);
    engine.register_fn("==", |a: WallRef, b: WallRef| a == b);
}

fn register_contact(engine: &mut Engine) {
    engine.register_type_with_name::<ContactV>("Contact");
    engine.register_get("ball1", |c: &mut ContactV| c.ball1);
    engine.register_get("ball2", |c: &mut ContactV| c.ball2.clone());
    engine.register_get("point", |c: &mut ContactV| c.point);
    engine.register_get("normal", |c: &mut ContactV| c.normal);
    engine.register_get("overlap", |c: &mut ContactV| c.overlap);
    engine.register_get("force_normal", |c: &mut ContactV| c.force_normal);
    engine.register_get("force_shear", |c: &mut ContactV| c.force_shear);
    engine.register_get("force", |c: &mut ContactV| c.force);
    engine.register_get("rolling_moment", |c: &mut ContactV| c.rolling_moment);
    engine.register_get("bonded", |c: &mut ContactV| c.bond.is_some());
    engine.register_get("bond", |c: &mut ContactV| {
        c.bond
            .map_or(Dynamic::UNIT, |k| Dynamic::from(k.to_string()))
    });
    let show = |c: &mut ContactV| format!("Contact(ball {} - {})", c.ball1.id, c.ball2);
    engine.register_fn("to_string", show);
    engine.register_fn("to_debug", show);
}

fn register_model(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn(
        "command",
        move |ctx: NativeCallContext, text: &str| -> R<()> {
            let Some(_depth) = exec::DepthGuard::enter() else {
                return Err(format!(
                    "command(): commands and Rhai call each other more than {} levels deep",
                    exec::MAX_CALL_DEPTH
                )
                .into());
            };
            let mut host = SessionHost::new(ctx.engine(), s.clone());
            exec::run_source("<command>", text, &s.model, &mut host).map_err(|e| host.to_rhai(e))
        },
    );
    let s = sh.clone();
    engine.register_fn("cycle", move |ctx: NativeCallContext, n: INT| -> R<INT> {
        if n < 0 {
            return Err(format!("cycle: the number of steps must be >= 0, got {n}").into());
        }
        with_cx(&ctx, &s, "cycle", |cx| {
            exec::cycle_steps(cx, n as u64, 0, Span::new(1, 1, 1), |_| false)
        })
        .map(|k| k as INT)
    });
    let solve_fn = move |ctx: &NativeCallContext, s: &Rc<Shared>, opts: Map| -> R<Map> {
        check_keys(&opts, &["ratio", "cycles", "time", "servo"], "solve")?;
        let get = |k: &str| opts.get(k).map(|v| num(v, k)).transpose();
        let spec = SolveSpec {
            ratio: get("ratio")?,
            servo: get("servo")?,
            time: get("time")?,
            cycles: match opts.get("cycles") {
                Some(v) => at_least("cycles", int(v, "cycles")?, 1).map_err(|e| e.message)?,
                None => SolveSpec::default().cycles,
            },
        };
        let out = with_cx(ctx, s, "solve", |cx| exec::solve_run(cx, &spec, &call_at))?;
        let mut m = Map::new();
        m.insert("steps".into(), (out.steps as INT).into());
        m.insert("converged".into(), out.converged.into());
        m.insert("ratio".into(), out.ratio.into());
        m.insert("servo_error".into(), out.servo_error.into());
        Ok(m)
    };
    let s = sh.clone();
    engine.register_fn("solve", move |ctx: NativeCallContext, opts: Map| {
        solve_fn(&ctx, &s, opts)
    });
    let s = sh.clone();
    engine.register_fn("solve", move |ctx: NativeCallContext| {
        solve_fn(&ctx, &s, Map::new())
    });

    let s = sh.clone();
    engine.register_fn("time", move || -> R<FLOAT> { read(&s, |w| Ok(w.time())) });
    let s = sh.clone();
    engine.register_fn("step", move || -> R<INT> {
        read(&s, |w| Ok(w.step_count() as INT))
    });
    let s = sh.clone();
    engine.register_fn("timestep", move || -> R<FLOAT> { read(&s, |w| Ok(w.dt())) });
    let s = sh.clone();
    engine.register_fn("ball_count", move || -> R<INT> {
        read(&s, |w| Ok(w.balls().len() as INT))
    });
    let s = sh.clone();
    engine.register_fn("unbalanced", move || -> R<FLOAT> {
        read(&s, |w| Ok(w.unbalanced_ratio()))
    });
    let s = sh.clone();
    engine.register_fn("produced", move || -> R<INT> {
        read(&s, |w| Ok(w.produced() as INT))
    });
    let s = sh.clone();
    engine.register_fn("kinetic_energy", move || -> R<FLOAT> {
        read(&s, |w| Ok(w.kinetic_energy()))
    });
    let s = sh.clone();
    engine.register_fn("gravity", move || -> R<Vec3R> {
        read(&s, |w| Ok(v3r(&w.gravity())))
    });

    let s = sh.clone();
    engine.register_fn("balls", move || -> R<Array> {
        read(&s, |w| {
            Ok(w.balls()
                .id
                .iter()
                .map(|&id| Dynamic::from(BallRef { id }))
                .collect())
        })
    });
    let s = sh.clone();
    engine.register_fn("ball", move |id: INT| -> R<BallRef> {
        read(&s, |w| {
            if id < 0 || id > u32::MAX as INT {
                return Err(format!("no ball has id {id}").into());
            }
            ball_index(w, id as u32).map(|_| BallRef { id: id as u32 })
        })
    });
    let s = sh.clone();
    engine.register_fn("balls_in", move |opts: Map| -> R<Array> {
        let get = |k: &str| -> R<Option<Vec<f64>>> {
            match opts.get(k) {
                None => Ok(None),
                Some(v) => {
                    let a = v
                        .as_array_ref()
                        .map_err(|t| format!("balls_in: `{k}` must be an array, got {t}"))?;
                    a.iter()
                        .map(|x| num(x, k))
                        .collect::<R<Vec<f64>>>()
                        .map(Some)
                }
            }
        };
        let bx = get("box")?;
        let sp = get("sphere")?;
        if bx.is_none() && sp.is_none() {
            return Err(
                "balls_in needs #{box: [xl,xu,yl,yu,zl,zu]} or #{sphere: [x,y,z,r]}".into(),
            );
        }
        if bx.as_ref().is_some_and(|b| b.len() != 6) {
            return Err("balls_in: `box` takes 6 numbers [xl,xu,yl,yu,zl,zu]".into());
        }
        if sp.as_ref().is_some_and(|b| b.len() != 4) {
            return Err("balls_in: `sphere` takes 4 numbers [x,y,z,r]".into());
        }
        read(&s, |w| {
            let b = w.balls();
            let mut out = Array::new();
            for i in 0..b.len() {
                let p = b.pos[i];
                if let Some(e) = &bx {
                    if !(p.x >= e[0]
                        && p.x <= e[1]
                        && p.y >= e[2]
                        && p.y <= e[3]
                        && p.z >= e[4]
                        && p.z <= e[5])
                    {
                        continue;
                    }
                }
                if let Some(q) = &sp {
                    if (p - vec3(q[0], q[1], q[2])).norm() > q[3] {
                        continue;
                    }
                }
                out.push(Dynamic::from(BallRef { id: b.id[i] }));
            }
            Ok(out)
        })
    });
    let s = sh.clone();
    engine.register_fn("contacts", move || -> R<Array> {
        read(&s, |w| {
            Ok(contact_values(w).into_iter().map(Dynamic::from).collect())
        })
    });
    let s = sh.clone();
    engine.register_fn("wall", move |name: &str| -> R<WallRef> {
        read(&s, |w| {
            wall_index(w, name).map(|k| WallRef {
                name: w.walls()[k].name.as_str().into(),
            })
        })
    });
    let s = sh.clone();
    engine.register_fn("walls", move || -> R<Array> {
        read(&s, |w| {
            Ok(w.walls()
                .iter()
                .map(|x| {
                    Dynamic::from(WallRef {
                        name: x.name.as_str().into(),
                    })
                })
                .collect())
        })
    });
    // `servo(name, stress, #{gain, vmax, area})`, or `#{force: F, ...}` with `()` for the
    // stress: the keywords of `wall servo`.
    let servo_fn = move |ctx: &NativeCallContext,
                         s: &Rc<Shared>,
                         name: &str,
                         stress: Dynamic,
                         opts: Map|
          -> R<()> {
        check_keys(
            &opts,
            &["gain", "vmax", "velocity_max", "area", "force"],
            "servo",
        )?;
        let get = |k: &str| opts.get(k).map(|v| num(v, k)).transpose();
        let target = match (stress.is_unit(), get("force")?) {
            (true, Some(f)) => ServoTarget::Force(f),
            (false, None) => ServoTarget::Stress(num(&stress, "stress")?),
            _ => {
                return Err(
                    "servo: give the stress, or () and #{force: F}, not both nor neither".into(),
                )
            }
        };
        let spec = WallServoSpec {
            wall: name.to_string(),
            target: Some(target),
            gain: get("gain")?,
            velocity_max: get("vmax")?.or(get("velocity_max")?),
            area: get("area")?,
        };
        with_cx(ctx, s, "servo", |cx| {
            exec::wall_servo_run(cx, &spec, &call_at)
        })
    };
    let s = sh.clone();
    engine.register_fn(
        "servo",
        move |ctx: NativeCallContext, name: &str, stress: Dynamic, opts: Map| {
            servo_fn(&ctx, &s, name, stress, opts)
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "servo",
        move |ctx: NativeCallContext, name: &str, stress: Dynamic| {
            servo_fn(&ctx, &s, name, stress, Map::new())
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "servo_off",
        move |ctx: NativeCallContext, name: &str| -> R<()> {
            let spec = WallServoSpec {
                wall: name.to_string(),
                target: None,
                gain: None,
                velocity_max: None,
                area: None,
            };
            with_cx(&ctx, &s, "servo_off", |cx| {
                exec::wall_servo_run(cx, &spec, &call_at)
            })
        },
    );

    let s = sh.clone();
    engine.register_fn("callback", move |f: FnPtr, every: INT| -> R<()> {
        if every < 1 {
            return Err(format!("callback: `every` must be >= 1, got {every}").into());
        }
        add_callback(&s, f.fn_name().to_string(), f, every as u64);
        Ok(())
    });
    let s = sh.clone();
    engine.register_fn(
        "callback",
        move |ctx: NativeCallContext, name: &str, every: INT| -> R<()> {
            let mut host = SessionHost::new(ctx.engine(), s.clone());
            if every < 1 {
                return Err(format!("callback: `every` must be >= 1, got {every}").into());
            }
            exec::Host::callback_add(&mut host, name, every as u64).map_err(|e| e.into())
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "remove_callback",
        move |ctx: NativeCallContext, name: &str| -> R<()> {
            let mut host = SessionHost::new(ctx.engine(), s.clone());
            exec::Host::callback_remove(&mut host, name).map_err(|e| e.into())
        },
    );
    let s = sh.clone();
    engine.register_fn(
        "remove_callback",
        move |ctx: NativeCallContext, f: FnPtr| -> R<()> {
            let mut host = SessionHost::new(ctx.engine(), s.clone());
            exec::Host::callback_remove(&mut host, f.fn_name()).map_err(|e| e.into())
        },
    );
}

fn vec_array(v: &[Vec3]) -> Array {
    v.iter().map(|p| Dynamic::from(v3r(p))).collect()
}

fn set_all(sh: &Shared, what: &str, a: Array, f: impl Fn(&mut World, usize, Vec3)) -> R<()> {
    write(sh, |w| {
        if a.len() != w.balls().len() {
            return Err(format!(
                "{what}: the array has {} values for {} balls",
                a.len(),
                w.balls().len()
            )
            .into());
        }
        let vals = a
            .iter()
            .map(|d| finite_vec3(d, what))
            .collect::<R<Vec<Vec3>>>()?;
        for (i, v) in vals.into_iter().enumerate() {
            f(w, i, v);
        }
        Ok(())
    })
}

fn register_bulk(engine: &mut Engine, sh: &Rc<Shared>) {
    let s = sh.clone();
    engine.register_fn("ids", move || -> R<Array> {
        read(&s, |w| {
            Ok(w.balls()
                .id
                .iter()
                .map(|&i| Dynamic::from(i as INT))
                .collect())
        })
    });
    let s = sh.clone();
    engine.register_fn("positions", move || -> R<Array> {
        read(&s, |w| Ok(vec_array(&w.balls().pos)))
    });
    let s = sh.clone();
    engine.register_fn("positions_flat", move || -> R<Array> {
        read(&s, |w| {
            let mut a = Array::with_capacity(3 * w.balls().len());
            for p in &w.balls().pos {
                a.push(Dynamic::from_float(p.x));
                a.push(Dynamic::from_float(p.y));
                a.push(Dynamic::from_float(p.z));
            }
            Ok(a)
        })
    });
    let s = sh.clone();
    engine.register_fn("velocities", move || -> R<Array> {
        read(&s, |w| Ok(vec_array(&w.balls().vel)))
    });
    let s = sh.clone();
    engine.register_fn("radii", move || -> R<Array> {
        read(&s, |w| {
            Ok(w.balls()
                .radius
                .iter()
                .map(|&r| Dynamic::from_float(r))
                .collect())
        })
    });
    let s = sh.clone();
    engine.register_fn("masses", move || -> R<Array> {
        read(&s, |w| {
            Ok(w.balls()
                .mass
                .iter()
                .map(|&r| Dynamic::from_float(r))
                .collect())
        })
    });
    let s = sh.clone();
    engine.register_fn("set_velocities", move |a: Array| {
        set_all(&s, "set_velocities", a, |w, i, v| {
            w.balls_mut().vel_mut()[i] = v
        })
    });
    let s = sh.clone();
    engine.register_fn("set_positions", move |a: Array| {
        // Finite and in range (set_all checks), so the setter cannot refuse.
        set_all(&s, "set_positions", a, |w, i, v| {
            let _ = w.set_position(i, v);
        })
    });
    let s = sh.clone();
    engine.register_fn("set_forces_applied", move |a: Array| {
        set_all(&s, "set_forces_applied", a, |w, i, v| {
            w.balls_mut().set_applied(i, v)
        })
    });
    let s = sh.clone();
    engine.register_fn("scale_velocities", move |f: Dynamic| -> R<()> {
        let f: Real = num(&f, "factor")?;
        if !f.is_finite() {
            return Err("scale_velocities: the factor must be finite".into());
        }
        write(&s, |w| {
            w.balls_mut().vel_mut().iter_mut().for_each(|v| *v *= f);
            w.balls_mut().spin_mut().iter_mut().for_each(|v| *v *= f);
            Ok(())
        })
    });
}
