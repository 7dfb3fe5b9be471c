//! The executor: parsed commands ([`crate::lang::Command`]) to [`World`] calls.
//!
//! A module per area: `model` (domain, timestep, cycling), `ball`, `wall`, `contact`, `clump`,
//! `pack` (generation, expansion, measurement regions), `fluid`, `output` (saves, histories,
//! plots, exports, the live view), `misc` (files, callbacks, help) and `spec` (what the command
//! and Rhai share). Every handler has the signature [`Handler`] and is named by its row of
//! [`HANDLERS`], which [`execute`] looks up by `(noun, verb)`; a test keeps that table and the
//! registry's commands the same set.
//!
//! # Adding a command
//! An operation is a typed spec (in the core for model operations, here for output), checked
//! once by the spec or its run function, and run by one `pub fn NAME_run(cx, &spec, at)`;
//! the handler `fn verb(cmd: &Command, cx: &mut Cx) -> ExecResult` only fills the spec from
//! the `Command` and calls the run function with [`command_at`], and the Rhai twin fills the
//! same spec and calls the same function (see docs/architecture.md, "How to add a command").
//! 1. Declare it in [`crate::lang::registry::COMMANDS`] (keywords with unit, default, doc):
//!    the parser, `help` and tab completion follow from that alone.
//! 2. Write the spec, its run function and the handler in the noun's module here, reading
//!    defaults with [`real_or_registry`] and [`int_at_least`] (never a literal: the registry's
//!    default is the one `help` shows); report a refused option as an [`OptionError`] naming
//!    its keyword ([`Cx::refused`]), a core error with [`Cx::core_at`].
//! 3. Add its row to [`HANDLERS`], and `pub use` the spec and the run function below.
//! 4. Per-step work that is not Rhai (histories, periodic exports, fluid updates) goes into
//!    [`output_after_step`]; state that is not part of [`World`] goes into [`Model`].
//!
//! # Nothing lost
//! A handler validates every value before it changes anything. When a command makes several
//! changes that can each fail, it works on a copy (a wall, the ball arrays) or restores what it
//! changed; `cycle`/`solve` stop at a step boundary (Ctrl-C, a step refused by the core,
//! a callback error) with the steps already taken kept and the model consistent.
//!
//! The executor knows nothing of Rhai: `define` blocks, `[expr]` substitution, `script call`
//! and callbacks go through the [`Host`] trait, which the script layer implements.

mod ball;
mod clump;
mod contact;
mod fluid;
mod misc;
mod model;
mod output;
mod pack;
mod spec;
mod wall;

pub use ball::{ball_servo_run, BallServoSpec};
pub use clump::{
    clump_create_run, clump_generate_run, clump_template_run, ClumpCreateSpec,
    ClumpGenerateRunSpec, ClumpShape, ClumpTemplateSpec,
};
pub use contact::{bond_run, BondSpec};
pub use fluid::{cells, check_gradient, check_grid, fluid_gradient_run, fluid_grid_run};
pub use misc::{is_rhai_file, resolve_path, DepthGuard, MAX_CALL_DEPTH};
pub use model::{cycle_steps, servo_error, solve, solve_run, summary, SolveOutcome, SolveSpec};
pub use output::after_step as output_after_step;
pub use output::{
    export_hdf5_run, export_html_run, export_vtk_run, history_add_run, html_spec, live_tick,
    model_restore_run, model_save_run, plot_balls_run, plot_fluid_run, plot_history_run,
    plot_reference_run, start_live, Hdf5Spec, HistorySpec, PlotBallsSpec, PlotFluidSpec,
    PlotHistorySpec, VtkSpec,
};
pub use pack::{distribute_run, expand_run, generate_run};
pub use spec::{at_least, call_at, command_at, missing_ball, At, BallSelection, OptionError};
pub use wall::{wall_servo_run, WallServoSpec};

use crate::core::{CoreError, World};
use crate::lang::{
    lex, Arg, Command, DefineBlock, Item, LangError, RangeElement, RangeFilter, Script, Span,
    Substitute,
};
use std::cell::RefCell;
use std::fmt;

/// The model as the executor sees it: the [`World`] plus what lives beside it and is not
/// Rhai (histories, periodic exports, the live view).
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// The physics state.
    pub world: World,
    /// Histories, periodic exports, the displacement reference ([`crate::io::save::OutputState`]).
    pub output: crate::io::save::OutputState,
    /// `export html` pages written while cycling (not saved: a restored model starts none).
    pub html: Vec<crate::view::HtmlSeries>,
    /// The live view's server (`view start`, `ballast run --view`), kept by `model new`.
    pub live: Option<std::sync::Arc<crate::view::server::Live>>,
}

impl Model {
    /// An empty model.
    pub fn new() -> Self {
        Model {
            world: World::new(),
            output: Default::default(),
            html: Vec::new(),
            live: None,
        }
    }
}

/// What kind of failure an [`ExecError`] is; it decides the exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Lexing or parsing (exit code 2).
    Parse,
    /// A Rhai compile or runtime error (exit code 2).
    Script,
    /// A bad value, a missing object, a refused step: the model said no (exit code 1).
    Model,
    /// Stopped by Ctrl-C or a time limit (exit code 1).
    Interrupted,
}

impl ErrorKind {
    /// The process exit code: 1 for a model or runtime error (a bad value, a missing object, a
    /// refused step, an interrupt), 2 for a usage, parse or script error.
    pub fn exit_code(self) -> i32 {
        match self {
            ErrorKind::Parse | ErrorKind::Script => 2,
            ErrorKind::Model | ErrorKind::Interrupted => 1,
        }
    }
}

/// An error of a command or a script, positioned in its source.
#[derive(Clone, Debug)]
pub struct ExecError {
    /// What failed.
    pub kind: ErrorKind,
    /// Message and position (rendered `FILE:LINE:COL: error: message`, line, caret); boxed
    /// so that every `Result` of the executor stays small.
    pub error: Box<LangError>,
    /// Extra lines printed after the caret (`note: ...`).
    pub notes: Vec<String>,
}

impl ExecError {
    /// An error of `kind`.
    pub fn new(kind: ErrorKind, error: LangError) -> Self {
        ExecError {
            kind,
            error: Box::new(error),
            notes: Vec::new(),
        }
    }

    /// Adds a note line.
    pub fn note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }

    /// A command that did not parse: kind [`ErrorKind::Parse`], or [`ErrorKind::Model`] for a
    /// bad value (`1.5` where a count is wanted fails as `-5` does).
    pub fn parse(f: crate::lang::ParseFailure) -> ExecError {
        ExecError::new(
            if f.bad_value {
                ErrorKind::Model
            } else {
                ErrorKind::Parse
            },
            f.error,
        )
    }

    /// The process exit code for this error ([`ErrorKind::exit_code`]).
    pub fn exit_code(&self) -> i32 {
        self.kind.exit_code()
    }
}

impl fmt::Display for ExecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.error)?;
        // A recursion adds one note per level: show a run of equal notes once.
        let mut i = 0;
        while i < self.notes.len() {
            let n = &self.notes[i];
            let run = self.notes[i..].iter().take_while(|m| *m == n).count();
            write!(f, "\nnote: {n}")?;
            if run > 1 {
                write!(f, " (... {} more)", run - 1)?;
            }
            i += run;
        }
        Ok(())
    }
}

impl std::error::Error for ExecError {}

/// Result of a handler.
pub type ExecResult<T = ()> = Result<T, ExecError>;

/// Ctrl-C and a time limit, checked from any thread.
#[derive(Clone, Debug)]
pub struct InterruptProbe {
    /// The session's stop flag: set by the Ctrl-C handler or a live view's stop button.
    pub flag: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// When the time limit runs out.
    pub deadline: Option<std::time::Instant>,
    /// The step at which a replayed journal stops this cycle, as the interrupt did when the
    /// journal was written (`program failed step N`).
    pub stop_step: Option<u64>,
}

impl InterruptProbe {
    /// True once Ctrl-C was pressed or the deadline passed.
    pub fn hit(&self) -> bool {
        self.flag.load(std::sync::atomic::Ordering::Relaxed)
            || self
                .deadline
                .is_some_and(|t| std::time::Instant::now() >= t)
    }

    /// [`InterruptProbe::hit`], or the model has reached the replay's stop step; `step` is
    /// the model's step count.
    pub fn hit_at(&self, step: u64) -> bool {
        self.hit() || self.stop_step.is_some_and(|s| step >= s)
    }
}

/// Where an interrupted input stopped, so that a replay stops at the same point: the Rhai
/// operation count since the input began (`operations`), and for a stop between two steps
/// of a cycle the model's step count then (`step`); without `step` the stop fell between
/// two Rhai operations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StopPoint {
    /// Model step count, for a stop at a step boundary.
    pub step: Option<u64>,
    /// Rhai operations run since the input began.
    pub operations: u64,
}

/// Steps after step `step` before the next multiple of `every` (which is due); `u64::MAX`
/// for `every` = 0 (never due).
pub fn quiet_until_multiple(step: u64, every: u64) -> u64 {
    if every == 0 {
        return u64::MAX;
    }
    every - 1 - step % every
}

/// Why a [`Host`] call failed. The message (its `Display`) is what the user reads; the variant
/// is what a caller (the executor, the REPL, a test) decides on, and it gives the
/// [`ErrorKind`], so the exit code, of the command that met it.
#[derive(Clone, Debug, thiserror::Error)]
pub enum HostError {
    /// No such function, callback or variable.
    #[error("{0}")]
    NotFound(String),
    /// A value of the wrong type or shape: a function that returns no number, a saved state
    /// that does not compile or convert.
    #[error("{0}")]
    BadArgument(String),
    /// A file could not be read or written.
    #[error("{0}")]
    Io(String),
    /// Not allowed here: this host cannot do it, or the session's options forbid it.
    #[error("{0}")]
    Refused(String),
    /// Stopped by Ctrl-C or the time limit.
    #[error("{0}")]
    Interrupted(String),
    /// The Rhai function called raised an error.
    #[error("{0}")]
    Script(String),
    /// A command the host ran failed, with its own position.
    #[error("{0}")]
    Exec(ExecError),
}

impl HostError {
    /// The kind of the [`ExecError`] this becomes: a script or an interrupt stays one, a
    /// command keeps its own, anything else is the model saying no.
    pub fn kind(&self) -> ErrorKind {
        match self {
            HostError::Script(_) => ErrorKind::Script,
            HostError::Interrupted(_) => ErrorKind::Interrupted,
            HostError::Exec(e) => e.kind,
            HostError::NotFound(_)
            | HostError::BadArgument(_)
            | HostError::Io(_)
            | HostError::Refused(_) => ErrorKind::Model,
        }
    }

    /// The exit code of a command that failed with this error.
    pub fn exit_code(&self) -> i32 {
        self.kind().exit_code()
    }
}

/// The scripting side, as the executor needs it (implemented by [`crate::script`]).
/// Implementations are re-entrant: a callback may run a command that runs a callback.
pub trait Host: Substitute {
    /// Print a line of output (`model list`, reports).
    fn print(&mut self, text: &str);
    /// True once Ctrl-C was pressed (or a time limit passed): long commands stop at the next
    /// step boundary.
    fn interrupted(&self) -> bool;
    /// Run a `define ... end` block of `script`.
    fn define(&mut self, script: &Script, block: &DefineBlock) -> ExecResult;
    /// Run a Rhai file (`script call`); `at` is where the command stands, for errors.
    fn script_call(&mut self, path: &str, script: &Script, at: Span) -> ExecResult;
    /// Register a Rhai function (of no argument) to call every `every` steps.
    fn callback_add(&mut self, function: &str, every: u64) -> Result<(), HostError>;
    /// Stop calling a Rhai function.
    fn callback_remove(&mut self, function: &str) -> Result<(), HostError>;
    /// Called after each step of `cycle`/`solve`, with the model not borrowed: runs the
    /// callbacks that are due at step `step`.
    fn between_steps(&mut self, model: &RefCell<Model>, step: u64) -> ExecResult;
    /// How many steps after step `step` need no `between_steps` call, whatever happens in
    /// them (`u64::MAX`: none ever will). The default, 0, has it called after every step.
    fn quiet_steps(&self, _step: u64) -> u64 {
        0
    }
    /// Ctrl-C and the time limit as a check the world's worker threads can make, so that quiet
    /// steps run as one batch; `None` (the default): this host's cycles are never batched.
    fn interrupt_probe(&self) -> Option<InterruptProbe> {
        None
    }
    /// The callback (or other function called between steps) running now, for messages.
    fn running_hook(&self) -> Option<String> {
        None
    }
    /// Called by `model new`: the host forgets what belongs to the old model (its callbacks).
    fn model_cleared(&mut self) {}
    /// The host's part of a save file (callbacks, globals, function sources), with notes on
    /// what could not be saved.
    fn save_state(&mut self) -> Result<(crate::io::save::HostState, Vec<String>), HostError> {
        Ok(Default::default())
    }
    /// Replace the host's state by a saved one (`model restore`); on error nothing changed.
    fn restore_state(&mut self, _state: &crate::io::save::HostState) -> Result<(), HostError> {
        Ok(())
    }
    /// The value of a Rhai function of no argument that returns a number (for histories of
    /// Rhai functions: `history add name h myfunction`).
    fn call_number(&mut self, function: &str) -> Result<f64, HostError> {
        Err(HostError::Refused(format!(
            "cannot call the Rhai function `{function}` here"
        )))
    }
    /// What stopped a cycle when [`Host::interrupted`] said so ("interrupted (Ctrl-C)", the
    /// time limit, ...).
    fn interrupt_cause(&self) -> String {
        "interrupted".to_string()
    }
    /// `program failed`: the next input failed when the journal was written; stop it at `stop`
    /// (where the interrupt stopped it then) if given. Starts the operation count of
    /// [`StopPoint`] afresh.
    fn plan_stop(&mut self, _stop: Option<StopPoint>) {}
    /// Where the first interrupt of this input was noticed, if any (cleared by
    /// [`Host::plan_stop`] and by the REPL before each input).
    fn stop_seen(&self) -> Option<StopPoint> {
        None
    }
    /// Help the host adds to the command language's (`help rhai`, and the list of topics for
    /// a bare `help`); `None` to use [`crate::lang::help_text`] alone.
    fn help(&self, _topic: Option<&str>) -> Option<String> {
        None
    }
}

/// What a handler works with.
pub struct Cx<'a> {
    /// The model (borrow it briefly: never across a call into the host).
    pub model: &'a RefCell<Model>,
    /// The scripting side.
    pub host: &'a mut dyn Host,
    /// The source the command came from (for positioned errors).
    pub script: &'a Script,
}

impl Cx<'_> {
    /// A model error at `span` of the current source.
    pub fn err(&self, span: Span, message: impl Into<String>) -> ExecError {
        ExecError::new(ErrorKind::Model, self.script.error(span, message))
    }

    /// A host error at `span`, of the kind the error gives (a command's own error as it is).
    pub fn host_error(&self, span: Span, e: HostError) -> ExecError {
        match e {
            HostError::Exec(e) => e,
            e => ExecError::new(e.kind(), self.script.error(span, e.to_string())),
        }
    }

    /// A core error at `span`.
    pub fn core(&self, span: Span, e: CoreError) -> ExecError {
        self.err(span, e.to_string())
    }

    /// Print a line.
    pub fn print(&mut self, text: impl AsRef<str>) {
        self.host.print(text.as_ref());
    }
}

/// A command handler.
pub type Handler = fn(&Command, &mut Cx) -> ExecResult;

/// The handler of every command, by canonical `(noun, verb)` as in
/// [`crate::lang::registry::COMMANDS`] (`help` has the verb ""). A test checks that the two
/// tables name the same commands, so a command cannot be registered without a handler or
/// handled without being registered (and so unknown to the parser, `help` and completion).
pub static HANDLERS: &[(&str, &str, Handler)] = &[
    ("model", "new", model::new),
    ("model", "domain", model::domain),
    ("model", "seed", model::seed),
    ("model", "gravity", model::gravity),
    ("model", "timestep", model::timestep),
    ("model", "damping", model::damping),
    ("model", "cycle", model::cycle),
    ("model", "solve", model::solve_cmd),
    ("model", "threads", model::threads),
    ("model", "list", model::list),
    ("ball", "create", ball::create),
    ("ball", "generate", pack::generate),
    ("ball", "distribute", pack::distribute),
    ("ball", "expand", pack::expand),
    ("measure", "create", pack::measure_create),
    ("measure", "list", pack::measure_list),
    ("ball", "attribute", ball::attribute),
    ("ball", "fix", ball::fix),
    ("ball", "free", ball::free),
    ("ball", "servo", ball::servo),
    ("ball", "delete", ball::delete),
    ("ball", "list", ball::list),
    ("wall", "create", wall::create),
    ("wall", "delete", wall::delete),
    ("wall", "list", wall::list),
    ("wall", "generate", wall::generate),
    ("wall", "attribute", wall::attribute),
    ("wall", "servo", wall::servo),
    ("contact", "model", contact::model),
    ("contact", "property", contact::property),
    ("contact", "bond", contact::bond),
    ("contact", "parallel-bond", contact::parallel_bond),
    ("clump", "template", clump::template),
    ("clump", "create", clump::create),
    ("clump", "generate", clump::generate),
    ("clump", "list", clump::list),
    ("fluid", "gradient", fluid::gradient),
    ("fluid", "grid", fluid::grid),
    ("fluid", "off", fluid::off),
    ("fluid", "list", fluid::list),
    ("script", "call", misc::script_call),
    ("program", "call", misc::script_call),
    ("program", "failed", misc::program_failed),
    ("callback", "add", misc::callback_add),
    ("callback", "remove", misc::callback_remove),
    ("model", "save", output::model_save),
    ("model", "restore", output::model_restore),
    ("history", "add", output::history_add),
    ("history", "export", output::history_export),
    ("history", "list", output::history_list),
    ("plot", "balls", output::plot_balls),
    ("plot", "history", output::plot_history),
    ("plot", "fluid", output::plot_fluid),
    ("plot", "reference", output::plot_reference),
    ("export", "vtk", output::export_vtk),
    ("export", "hdf5", output::export_hdf5),
    ("export", "html", output::export_html),
    ("view", "start", output::view_start),
    ("view", "stop", output::view_stop),
    ("help", "", misc::help),
];

/// The handler of the command `noun verb` (canonical names).
pub fn handler(noun: &str, verb: &str) -> Option<Handler> {
    HANDLERS
        .iter()
        .find(|(n, v, _)| *n == noun && *v == verb)
        .map(|(_, _, h)| *h)
}

/// Runs one parsed command.
pub fn execute(cmd: &Command, cx: &mut Cx) -> ExecResult {
    match handler(cmd.noun, cmd.verb) {
        Some(h) => h(cmd, cx),
        None => Err(not_available(cmd, cx)),
    }
}

/// The error of a registered command that has no handler yet.
pub fn not_available(cmd: &Command, cx: &Cx) -> ExecError {
    cx.err(
        cmd.span,
        format!(
            "`{}` is not available yet in this version of ballast",
            cmd.full_name()
        ),
    )
}

/// Runs every item of a lexed script in order: commands are parsed just before they run (so
/// `@x` sees what the items before defined), `define` blocks go to the host. Stops at the
/// first error; what ran before it stays done.
///
/// `program failed [step N] [operations N]` (which a REPL journal writes) says that the next
/// item failed when the journal was written: it runs, stopped where the interrupt stopped it
/// then, and its error is expected, so the replay goes on; its success is an error (the
/// replay has diverged).
pub fn run_script(script: &Script, model: &RefCell<Model>, host: &mut dyn Host) -> ExecResult {
    let mut expect_failure: Option<Span> = None;
    for item in &script.items {
        let span = match item {
            Item::Command(t) => t[0].span,
            Item::Define(d) => d.span,
        };
        let mut planned = false;
        let r = (|| {
            if host.interrupted() {
                return Err(ExecError::new(
                    ErrorKind::Interrupted,
                    script.error(span, "interrupted before this command"),
                ));
            }
            match item {
                Item::Define(block) => host.define(script, block),
                Item::Command(tokens) => {
                    let cmd = crate::lang::parse_command_classified(script, tokens, host)
                        .map_err(ExecError::parse)?;
                    if (cmd.noun, cmd.verb) == ("program", "failed") && expect_failure.is_none() {
                        let operations = cmd.int("operations").unwrap_or(0).max(0) as u64;
                        let step = cmd.int("step").map(|s| s.max(0) as u64);
                        let stop = (step.is_some() || cmd.get("operations").is_some())
                            .then_some(StopPoint { step, operations });
                        host.plan_stop(stop);
                        expect_failure = Some(cmd.span);
                        planned = true;
                        return Ok(());
                    }
                    let mut cx = Cx {
                        model,
                        host,
                        script,
                    };
                    execute(&cmd, &mut cx)
                }
            }
        })();
        if planned {
            continue;
        }
        match expect_failure.take() {
            None => r?,
            Some(at) => {
                host.plan_stop(None);
                if r.is_ok() {
                    return Err(ExecError::new(
                        ErrorKind::Model,
                        script.error(
                            span,
                            format!("this input failed when the journal was written (`program failed` on line {}) but succeeds here: the replay has diverged", at.line),
                        ),
                    ));
                }
            }
        }
    }
    if let Some(at) = expect_failure {
        host.plan_stop(None);
        return Err(ExecError::new(
            ErrorKind::Parse,
            script.error(
                at,
                "`program failed` must be followed by the input that failed",
            ),
        ));
    }
    Ok(())
}

/// Lexes `text` (named `file` in errors) and runs it with [`run_script`].
pub fn run_source(
    file: &str,
    text: &str,
    model: &RefCell<Model>,
    host: &mut dyn Host,
) -> ExecResult {
    let script = lex(file, text).map_err(|e| ExecError::new(ErrorKind::Parse, e))?;
    run_script(&script, model, host)
}

/// The dense indices of the balls a range phrase selects (all balls without a range), in
/// index order. Elements intersect. `name` does not apply to balls; an unknown group is an
/// error.
pub fn select_balls(world: &World, cmd: &Command, cx: &Cx) -> ExecResult<Vec<usize>> {
    select_range(world, &cmd.range, cx)
}

/// The dense indices of the balls the elements of a range phrase select, as [`select_balls`].
pub fn select_range(world: &World, range: &[RangeElement], cx: &Cx) -> ExecResult<Vec<usize>> {
    let b = world.balls();
    let mut keep = vec![true; b.len()];
    for el in range {
        match &el.filter {
            RangeFilter::Id { lo, hi } => {
                for (i, k) in keep.iter_mut().enumerate() {
                    let id = b.id[i] as i64;
                    *k &= id >= *lo && id <= *hi;
                }
            }
            RangeFilter::Group(g) => {
                let Some(gid) = world.find_group(g) else {
                    return Err(cx.err(el.span, format!("no ball group is named '{g}'")));
                };
                for (i, k) in keep.iter_mut().enumerate() {
                    *k &= b.group[i] == gid;
                }
            }
            RangeFilter::Name(_) => {
                return Err(cx.err(
                    el.span,
                    "`range name` selects walls; balls are chosen by id, group or position",
                ))
            }
            RangeFilter::Position { axis, lo, hi } => {
                for (i, k) in keep.iter_mut().enumerate() {
                    let x = b.pos[i][*axis];
                    *k &= x >= *lo && x <= *hi;
                }
            }
        }
    }
    Ok(keep
        .iter()
        .enumerate()
        .filter(|(_, &k)| k)
        .map(|(i, _)| i)
        .collect())
}

/// The group a `range` phrase names, for commands that act per group (`contact model`,
/// `contact property`): `None` without a range; an error for any other element.
pub fn range_group(world: &World, cmd: &Command, cx: &Cx) -> ExecResult<Option<u16>> {
    group_of_range(world, &cmd.range, &cmd.full_name(), cx)
}

/// The group the elements of a range phrase name, as [`range_group`] (`what`: the command).
pub fn group_of_range(
    world: &World,
    range: &[RangeElement],
    what: &str,
    cx: &Cx,
) -> ExecResult<Option<u16>> {
    let mut group = None;
    for el in range {
        match &el.filter {
            RangeFilter::Group(g) => match world.find_group(g) {
                Some(gid) => group = Some(gid),
                None => return Err(cx.err(el.span, format!("no ball group is named '{g}'"))),
            },
            _ => {
                return Err(cx.err(
                    el.span,
                    format!(
                        "`{what}` takes only `range group G` (contact properties are set per ball group)"
                    ),
                ))
            }
        }
    }
    Ok(group)
}

/// The integer keyword `name`, checked to be at least `min`; the registry's default when it
/// is absent.
pub fn int_at_least(cmd: &Command, name: &str, min: i64, cx: &Cx) -> ExecResult<u64> {
    let default = match cmd.get(name) {
        Some(_) => 0,
        None => registry_default(cmd, &[name], cx)? as u64,
    };
    int_arg_at_least(cmd.get(name), name, min, default, cx)
}

/// The real keyword `name`, or the registry's default when it is absent.
pub fn real_or_registry(cmd: &Command, name: &str, cx: &Cx) -> ExecResult<f64> {
    match cmd.real(name) {
        Some(v) => Ok(v),
        None => registry_default(cmd, &[name], cx),
    }
}

/// The default the registry documents for keyword (or positional) `key` of `noun verb`, as
/// text (a word such as `stress` or `xz`): the one source of the word defaults both front
/// ends apply. `tests/it/registry_lists.rs` checks every keyword the executor asks for.
pub fn registry_text(noun: &str, verb: &str, key: &str) -> &'static str {
    crate::lang::registry::find_command(noun, verb)
        .and_then(|c| c.find_param(key))
        .map(|k| k.default)
        .filter(|d| !d.is_empty())
        .unwrap_or_else(|| panic!("the registry documents a default for `{noun} {verb} {key}`"))
}

/// The numbers of the default the registry documents for `key` of `noun verb` (`1600`).
pub fn registry_reals(noun: &str, verb: &str, key: &str) -> Vec<f64> {
    registry_text(noun, verb, key)
        .split_whitespace()
        .filter_map(|w| crate::lang::lexer::parse_number(w).map(|(v, _)| v))
        .collect()
}

/// The default the registry documents for the keyword at `path` of `cmd` (`["damp"]`, or
/// `["auto", "safety"]` for a sub-keyword), as a number: the one source of the defaults the
/// executor applies, so `help` cannot show another value than an omitted keyword gets.
pub fn registry_default(cmd: &Command, path: &[&str], cx: &Cx) -> ExecResult<f64> {
    let mut kw = path.first().and_then(|n| cmd.spec.find_param(n));
    for n in path.iter().skip(1) {
        kw = kw.and_then(|k| k.find_sub(n));
    }
    kw.and_then(|k| k.default_real()).ok_or_else(|| {
        cx.err(
            cmd.span,
            format!(
                "internal error: the registry gives `{}` no numeric default for `{}`",
                cmd.full_name(),
                path.join(" ")
            ),
        )
    })
}

/// [`int_at_least`] for an argument already looked up (a flag's sub-keyword, say).
pub fn int_arg_at_least(
    arg: Option<&Arg>,
    name: &str,
    min: i64,
    default: u64,
    cx: &Cx,
) -> ExecResult<u64> {
    match arg {
        Some(a) => {
            let v = a.value.as_int().unwrap_or(min - 1);
            if v < min {
                return Err(cx.err(a.value_span, format!("`{name}` must be >= {min}, got {v}")));
            }
            Ok(v as u64)
        }
        None => Ok(default),
    }
}

/// Formats a vector for listings.
pub fn fmt_vec(v: &crate::core::Vec3) -> String {
    use crate::core::math::Shown;
    format!(
        "({:.6e}, {:.6e}, {:.6e})",
        Shown(v.x),
        Shown(v.y),
        Shown(v.z)
    )
}
