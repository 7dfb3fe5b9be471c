//! Rhai as FISH: the scripting session that owns the Rhai [`Engine`], the model, the global
//! variables, the persistent functions and the callbacks, and implements the executor's
//! [`Host`].
//!
//! # Global variables (FISH's model)
//! A variable defined at the top level of a `define ... end` block, a `.rhai` file, or a REPL
//! input is a **global**: every later block, REPL input, `@name`/`[expr]` substitution, and
//! every function and callback sees it and can assign it:
//!
//! ```text
//! define
//!   let hits = 0;
//!   fn count() { hits += 1; }      // assigns the global
//! end
//! callback add count every 10
//! model cycle 100
//! define
//!   print(hits);                   // 10
//! end
//! ```
//!
//! Mechanism: the globals live in one table of *shared* values (`Dynamic::into_shared`, a
//! reference-counted cell). Each block runs statement by statement in a scope pre-filled with
//! the globals; after each top-level statement, the variables it defined are made shared and
//! recorded in the table. Inside functions (which in Rhai cannot see the caller's scope) a
//! variable resolver ([`Engine::on_var`]) finds a name that is not local in the table and
//! pushes the same shared cell into the function's scope, so reads and assignments reach
//! the global. A local `let` of the same name shadows the global, as in Rhai. `const` at the
//! top level makes a read-only global. A global is visible from the statement after the one
//! that defines it (also in the same block).
//!
//! Functions (`fn`) of every block and file persist (a later definition of the same name and
//! arity replaces the earlier one); `import "m" as x;` at the top level persists too (later
//! blocks, substitutions and callbacks can use `x::f`).
//!
//! Rhai runs on one thread, between steps: callbacks are called after a step completes, never
//! inside the parallel force pass (rayon stays inside the core), so the engine is built
//! without Rhai's `sync` feature.

mod api;
mod bonds;
mod convert;
mod fluid;
mod output;
mod pack;
mod registered;
mod stdlib;
mod sys;

pub use api::{
    api_help, members_of, Vec3R, BALL_METHODS, BALL_PROPERTIES, CLUMP_METHODS, CLUMP_PROPERTIES,
    CONTACT_PROPERTIES, RHAI_FUNCTIONS, VEC3_MEMBERS, WALL_PROPERTIES,
};
pub use output::{from_saved, to_saved, SavedValueError};
pub use registered::{function_names, registered, Registered};
pub use stdlib::{stdlib_help, stdlib_module_names, stdlib_source, LibResolver};
pub use sys::SYS_FUNCTIONS;

use crate::exec::{self, ErrorKind, ExecError, ExecResult, Host, HostError, Model, StopPoint};
use crate::lang::{lex, DefineBlock, LangError, Script, Span, Substitute, SubstituteError, Value};
use rhai::{Dynamic, Engine, EvalAltResult, FnPtr, Position, Scope, Stmt, AST};
use std::cell::{Cell, Ref, RefCell, RefMut};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// `help globals`.
pub const GLOBALS_HELP: &str = "\
Global variables (FISH's model)

A variable defined at the top level of a `define ... end` block, a .rhai file, or a REPL
input is global: later blocks, REPL inputs, `@name` and `[expr]` in commands, and every
function and callback can read it and assign it.

  define
    let hits = 0;
    fn count() { hits += 1; }    // assigns the global `hits`
  end
  callback add count every 10
  model cycle 100
  define
    print(hits);                 // 10
  end

- A global is visible from the statement after the one that defines it, in the same block too.
- `let` inside a function or a `{ }` block makes a local that shadows a global of that name.
- `const` at the top level makes a read-only global.
- `fn` definitions persist (a later definition of the same name and arity replaces the older);
  so do top-level `import \"m\" as x;` statements.
- `@name` and `[expr]` see globals, not the locals of a running function: inside a function,
  build the command text instead: command(`ball create position (0,0,0) radius ${r}`).
- `model new` keeps globals and functions, and removes the callbacks.";

/// `help repl`.
pub const REPL_HELP: &str = "\
The REPL

- A line whose first word is a command noun (model, ball, wall, contact, ..., or a unique
  prefix of one) is a command; anything else is Rhai. Both share one model and one set of
  globals and functions.
- `define` opens a multi-line Rhai block closed by a line `end`; a Rhai line with unbalanced
  braces, brackets or parentheses, and a command ending with `&`, continue on the next line,
  which starts with the continuation prompt `    ...> ` (not part of the input).
- Tab completes commands, keywords, Rhai functions, globals, and after `b.` the properties
  of the value of `b` (a ball, wall, contact, clump or vec3).
- Ctrl-C during a `model cycle`, `solve` or a script stops it at a step boundary, the model
  intact; Ctrl-C at the prompt clears the line; Ctrl-D or `quit` leaves.
- A line `WORD WORD ...` whose first word is a near miss of a command noun (`blal create`)
  is read as a command, for its `did you mean` error.
- History is kept in ~/.ballast_history; every input is appended to the journal
  (`--journal FILE`, default ./ballast-journal.dem), which `ballast run` replays bit for bit:
  an input that failed after it ran (a cycle stopped by Ctrl-C or a callback error) follows
  a line `program failed [step N] [operations N]`, so the replay stops it at the same point
  and goes on; one that changed nothing is commented out.";

/// Where printed text goes.
enum Output {
    Stdout,
    Capture(String),
}

/// The table of global variables: shared cells (read-only plain values for constants),
/// in definition order.
#[derive(Default)]
struct Globals {
    names: Vec<String>,
    values: HashMap<String, Dynamic>,
}

impl Globals {
    fn set(&mut self, name: &str, v: Dynamic) {
        if !self.values.contains_key(name) {
            self.names.push(name.to_string());
        }
        self.values.insert(name.to_string(), v);
    }

    fn get(&self, name: &str) -> Option<&Dynamic> {
        self.values.get(name)
    }

    fn scope(&self) -> Scope<'static> {
        let mut s = Scope::with_capacity(self.names.len() + 8);
        for n in &self.names {
            let v = &self.values[n];
            if v.is_read_only() {
                s.push_constant_dynamic(n.clone(), v.clone());
            } else {
                s.push_dynamic(n.clone(), v.clone());
            }
        }
        s
    }
}

/// Where a piece of Rhai came from, to turn Rhai positions into file positions.
struct Origin {
    file: String,
    /// File line of the source's line 1.
    first_line: usize,
    /// Column offset added on the source's first line (for `[expr]` inside a command).
    first_col: usize,
    lines: Rc<Vec<String>>,
}

/// A callback: a function pointer called every `every` steps.
struct Callback {
    name: String,
    f: FnPtr,
    every: u64,
}

struct State {
    /// Every persistent function (statements empty).
    lib: AST,
    /// Top-level `import` statements run so far, replayed before each evaluation.
    imports: Vec<Stmt>,
    callbacks: Vec<Callback>,
    origins: Vec<Origin>,
    fn_origin: HashMap<String, usize>,
    /// The source lines of imported modules, by file name (filled by the resolver).
    module_sources: stdlib::ModuleSources,
    /// The origin made for each imported module's file, on its first error.
    module_origin: HashMap<String, usize>,
    /// Sources whose functions persist (for save files).
    fn_sources: Vec<String>,
    /// Cached AST that calls `__cb` after the imports (rebuilt when `version` changes).
    call_ast: Option<(u64, AST)>,
    version: u64,
}

/// What the engine's closures share: the model and the Rhai-side state.
pub struct Shared {
    /// The model.
    pub model: RefCell<Model>,
    /// This session's stop flag, set by Ctrl-C (the CLI's handler) or a live view's stop
    /// button: long commands and scripts stop at the next step boundary or Rhai operation.
    interrupt: Arc<AtomicBool>,
    globals: RefCell<Globals>,
    st: RefCell<State>,
    out: RefCell<Output>,
    deadline: Cell<Option<(Instant, f64)>>,
    /// Kind of the last command error turned into a Rhai error (so that a model error inside
    /// `command()` or `cycle()` keeps exit code 1).
    last_kind: Cell<Option<ErrorKind>>,
    /// When the running callback started (None outside callbacks): a callback is not cut
    /// short by Ctrl-C or the time limit in its first [`CALLBACK_GRACE`], so a short one
    /// always completes and the cycle stops at the step boundary after it.
    callback_since: Cell<Option<Instant>>,
    /// The callback running now (for messages; None outside callbacks).
    running_callback: RefCell<Option<String>>,
    /// Rhai operations run since the current input began (counted by the progress hook).
    ops: Cell<u64>,
    /// Where a replay stops the current input (`program failed`), and whether it got there:
    /// once reached the stop stays, as the Ctrl-C flag does.
    planned: Cell<Option<StopPoint>>,
    planned_hit: Cell<bool>,
    /// Where the current input's first interrupt was noticed, for the REPL's journal.
    seen: Cell<Option<StopPoint>>,
}

/// How long a callback runs before Ctrl-C or `--max-seconds` may stop it part-way.
const CALLBACK_GRACE: Duration = Duration::from_millis(500);

impl Shared {
    /// Print a line to the session's output.
    pub fn print(&self, text: &str) {
        match &mut *self.out.borrow_mut() {
            Output::Stdout => crate::io::progress::suspend(|| {
                use std::io::Write;
                let mut o = std::io::stdout().lock();
                let _ = writeln!(o, "{text}");
                let _ = o.flush();
            }),
            Output::Capture(s) => {
                s.push_str(text);
                s.push('\n');
            }
        }
    }

    /// The check between two steps (and before each command).
    fn interrupted(&self) -> bool {
        let step = self.model.try_borrow().ok().map(|m| m.world.step_count());
        if self.planned_hit.get() || step.is_some_and(|s| self.planned_stop(Some(s))) {
            return true;
        }
        let hit = self.interrupt_probe().hit();
        if hit {
            self.note_stop(step);
        }
        hit
    }

    /// Ctrl-C, the `--max-seconds` deadline and a replay's stop step, as a check any thread
    /// can make.
    fn interrupt_probe(&self) -> crate::exec::InterruptProbe {
        let stop_step = match self.planned.get() {
            _ if self.planned_hit.get() => Some(0),
            Some(StopPoint {
                step: Some(s),
                operations,
            }) if operations == self.ops.get() => Some(s),
            _ => None,
        };
        crate::exec::InterruptProbe {
            flag: self.interrupt.clone(),
            deadline: self.deadline.get().map(|(t, _)| t),
            stop_step,
        }
    }

    /// True once the replay's planned stop is reached: at the check between two steps when
    /// the model is at step `at_step`, or (`None`) at the check before a Rhai operation.
    fn planned_stop(&self, at_step: Option<u64>) -> bool {
        if self.planned_hit.get() {
            return true;
        }
        let Some(p) = self.planned.get() else {
            return false;
        };
        let hit = p.operations == self.ops.get()
            && match (p.step, at_step) {
                (Some(s), Some(now)) => now >= s,
                (None, None) => true,
                _ => false,
            };
        self.planned_hit.set(hit);
        hit
    }

    /// Records where the first interrupt of this input was noticed.
    fn note_stop(&self, step: Option<u64>) {
        if self.seen.get().is_none() {
            self.seen.set(Some(StopPoint {
                step,
                operations: self.ops.get(),
            }));
        }
    }

    /// What stopped the current input: Ctrl-C, the time limit or a replay's planned stop.
    fn interrupt_message(&self) -> String {
        if self.planned_hit.get() {
            return "stopped where the journal says (`program failed`)".to_string();
        }
        match self.deadline.get() {
            Some((t, s)) if Instant::now() >= t && !self.interrupt.load(Ordering::Relaxed) => {
                format!("stopped by the --max-seconds limit ({s} s)")
            }
            _ if self
                .model
                .try_borrow()
                .is_ok_and(|m| m.live.as_ref().is_some_and(|l| l.stop_requested())) =>
            {
                "interrupted (the live view's stop button)".to_string()
            }
            _ => "interrupted (Ctrl-C)".to_string(),
        }
    }
}

/// Options of a [`Session`].
#[derive(Clone, Debug, Default)]
pub struct SessionOptions {
    /// Directories searched for `import "name"` before the embedded stdlib, in order (the CLI
    /// passes `--lib`, then `BALLAST_LIB`'s directories).
    pub lib_dirs: Vec<PathBuf>,
    /// Keep printed output in memory ([`Session::take_output`]) instead of writing stdout.
    pub capture: bool,
    /// Let scripts change files (`write_text`, `append_text`, `make_dir`, `copy_file`):
    /// `--allow-files`.
    pub allow_files: bool,
    /// Let scripts start processes (`run_jobs`): `--allow-jobs`.
    pub allow_jobs: bool,
}

/// A scripting session: one model, one Rhai engine, one set of globals and functions.
pub struct Session {
    engine: Engine,
    sh: Rc<Shared>,
}

impl Session {
    /// A session with an empty model.
    pub fn new(opts: SessionOptions) -> Session {
        let resolver = LibResolver::new(opts.lib_dirs.clone());
        let sh = Rc::new(Shared {
            model: RefCell::new(Model::new()),
            interrupt: Arc::new(AtomicBool::new(false)),
            globals: RefCell::new(Globals::default()),
            st: RefCell::new(State {
                lib: AST::empty(),
                imports: Vec::new(),
                callbacks: Vec::new(),
                origins: Vec::new(),
                fn_origin: HashMap::new(),
                module_sources: resolver.sources(),
                module_origin: HashMap::new(),
                fn_sources: Vec::new(),
                call_ast: None,
                version: 0,
            }),
            out: RefCell::new(if opts.capture {
                Output::Capture(String::new())
            } else {
                Output::Stdout
            }),
            deadline: Cell::new(None),
            last_kind: Cell::new(None),
            callback_since: Cell::new(None),
            running_callback: RefCell::new(None),
            ops: Cell::new(0),
            planned: Cell::new(None),
            planned_hit: Cell::new(false),
            seen: Cell::new(None),
        });
        let mut engine = Engine::new();
        // The limits of Rhai's release build, in every build (a dev build of Rhai would allow
        // only 8 nested calls). The binary runs on a thread with a large stack for them.
        engine.set_max_expr_depths(64, 32);
        engine.set_max_call_levels(64);
        engine.set_module_resolver(resolver);
        {
            let sh2 = sh.clone();
            #[allow(deprecated)] // "volatile", not deprecated: the FISH globals need it
            engine.on_var(move |name, index, mut ctx| {
                if index > 0 {
                    return Ok(None);
                }
                if ctx.scope().contains(name) {
                    return Ok(None);
                }
                let g = sh2.globals.borrow();
                if let Some(v) = g.get(name) {
                    if v.is_shared() {
                        let v = v.clone();
                        drop(g);
                        ctx.scope_mut().push_dynamic(name, v);
                        return Ok(None);
                    }
                    return Ok(Some(v.clone()));
                }
                Ok(None)
            });
        }
        {
            let sh2 = sh.clone();
            engine.on_progress(move |ops| {
                sh2.ops.set(sh2.ops.get() + 1);
                if sh2.planned_stop(None) {
                    return Some("interrupted".into());
                }
                let in_grace = || {
                    sh2.callback_since
                        .get()
                        .is_some_and(|t| t.elapsed() < CALLBACK_GRACE)
                };
                if sh2.interrupt.load(Ordering::Relaxed) && !in_grace() {
                    sh2.note_stop(None);
                    return Some("interrupted".into());
                }
                if ops & 0x3ff == 0 {
                    if let Some((t, _)) = sh2.deadline.get() {
                        if Instant::now() >= t && !in_grace() {
                            sh2.note_stop(None);
                            return Some("deadline".into());
                        }
                    }
                }
                None
            });
        }
        {
            let sh2 = sh.clone();
            engine.on_print(move |s| sh2.print(s));
            let sh3 = sh.clone();
            engine.on_debug(move |s, _src, pos| {
                if pos.is_none() {
                    sh3.print(s)
                } else {
                    sh3.print(&format!("[line {}] {s}", pos.line().unwrap_or(0)))
                }
            });
        }
        api::register(&mut engine, &sh);
        fluid::register(&mut engine, &sh);
        pack::register(&mut engine, &sh);
        bonds::register(&mut engine, &sh);
        output::register(&mut engine, &sh);
        sys::register(
            &mut engine,
            sys::Allowed {
                files: opts.allow_files,
                jobs: opts.allow_jobs,
            },
            sh.interrupt.clone(),
        );
        Session { engine, sh }
    }

    /// The Rhai engine.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The model, borrowed.
    pub fn model(&self) -> Ref<'_, Model> {
        self.sh.model.borrow()
    }

    /// The model, mutably borrowed (release it before running anything).
    pub fn model_mut(&self) -> RefMut<'_, Model> {
        self.sh.model.borrow_mut()
    }

    /// The shared state the engine's functions see.
    pub fn shared(&self) -> &Rc<Shared> {
        &self.sh
    }

    /// A host over this session (to call the executor directly).
    pub fn host(&self) -> SessionHost<'_> {
        SessionHost {
            engine: &self.engine,
            sh: self.sh.clone(),
        }
    }

    /// Stop scripts and cycles after `seconds` of wall-clock time from now (`None`: no limit).
    pub fn set_max_seconds(&self, seconds: Option<f64>) {
        self.sh
            .deadline
            .set(seconds.map(|s| (Instant::now() + Duration::from_secs_f64(s.max(0.0)), s)));
    }

    /// This session's stop flag: setting it (from any thread: the CLI's Ctrl-C handler, a
    /// test) stops the running command or script at the next step boundary or Rhai
    /// operation, the model intact. Other sessions of the process are not affected.
    pub fn interrupt_flag(&self) -> Arc<AtomicBool> {
        self.sh.interrupt.clone()
    }

    /// Asks the running or next command or script to stop (what Ctrl-C does).
    pub fn request_interrupt(&self) {
        self.sh.interrupt.store(true, Ordering::SeqCst);
    }

    /// True while a stop is pending (set and not yet cleared).
    pub fn interrupt_pending(&self) -> bool {
        self.sh.interrupt.load(Ordering::SeqCst)
    }

    /// Clears a pending stop, and a press of the live view's stop button (the REPL does
    /// before each input).
    pub fn clear_interrupt(&self) {
        self.sh.interrupt.store(false, Ordering::SeqCst);
        if let Ok(m) = self.sh.model.try_borrow() {
            if let Some(l) = &m.live {
                l.clear_stop();
            }
        }
    }

    /// Starts an input of the REPL: the count of Rhai operations and the record of where an
    /// interrupt stopped it ([`Session::stop_seen`]) start afresh.
    pub fn begin_input(&self) {
        let mut host = self.host();
        host.plan_stop(None);
    }

    /// Where the first interrupt of the current input was noticed, if any.
    pub fn stop_seen(&self) -> Option<StopPoint> {
        self.sh.seen.get()
    }

    /// Text printed so far (captured sessions only), emptied.
    pub fn take_output(&self) -> String {
        match &mut *self.sh.out.borrow_mut() {
            Output::Capture(s) => std::mem::take(s),
            Output::Stdout => String::new(),
        }
    }

    /// Runs a command-language text (a `.dem` file, a REPL command line).
    pub fn run_commands(&mut self, file: &str, text: &str) -> ExecResult {
        let mut host = self.host();
        self.sh.last_kind.set(None);
        exec::run_source(file, text, &self.sh.model, &mut host)
    }

    /// Runs a lexed command script.
    pub fn run_script(&mut self, script: &Script) -> ExecResult {
        let mut host = self.host();
        exec::run_script(script, &self.sh.model, &mut host)
    }

    /// Runs Rhai source (a `.rhai` file, a REPL line) in the global scope; returns the value
    /// of its last statement.
    pub fn run_rhai(&mut self, file: &str, text: &str) -> ExecResult<Dynamic> {
        let host = self.host();
        let lines = Rc::new(
            text.split('\n')
                .map(|l| l.trim_end_matches('\r').to_string())
                .collect(),
        );
        host.run_block(file, 1, lines, text)
    }

    /// Runs a file: `.rhai` as Rhai, anything else as commands.
    pub fn run_file(&mut self, path: &Path) -> ExecResult {
        let name = path.to_string_lossy().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ExecError::new(
                ErrorKind::Parse,
                LangError::new(
                    &name,
                    Span::new(1, 1, 1),
                    "",
                    format!("cannot read '{name}': {e}"),
                ),
            )
        })?;
        if crate::exec::is_rhai_file(path) {
            self.run_rhai(&name, &text).map(|_| ())
        } else {
            self.run_commands(&name, &text)
        }
    }

    /// Sets a global variable (`--set NAME=VALUE`).
    pub fn set_global(&self, name: &str, value: Dynamic) {
        self.sh.globals.borrow_mut().set(name, value.into_shared());
    }

    /// The value of a global variable.
    pub fn global(&self, name: &str) -> Option<Dynamic> {
        self.sh
            .globals
            .borrow()
            .get(name)
            .map(|v| v.flatten_clone())
    }

    /// Each global's name and the Rhai type name of its value (`Ball`, `vec3`, `i64`), in
    /// definition order; no value is copied.
    pub fn global_types(&self) -> Vec<(String, String)> {
        let g = self.sh.globals.borrow();
        g.names
            .iter()
            .filter_map(|n| {
                g.get(n).map(|v| {
                    (
                        n.clone(),
                        self.engine.map_type_name(v.type_name()).to_string(),
                    )
                })
            })
            .collect()
    }

    /// Names of the global variables, in definition order.
    pub fn global_names(&self) -> Vec<String> {
        self.sh.globals.borrow().names.clone()
    }

    /// Names of the script functions defined so far.
    pub fn function_names(&self) -> Vec<String> {
        let st = self.sh.st.borrow();
        let mut v: Vec<String> = st
            .lib
            .iter_functions()
            .map(|f| f.name.to_string())
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Names (and call intervals) of the callbacks, in call order.
    pub fn callbacks(&self) -> Vec<(String, u64)> {
        self.sh
            .st
            .borrow()
            .callbacks
            .iter()
            .map(|c| (c.name.clone(), c.every))
            .collect()
    }

    /// Sources whose functions persist, in the order they ran (for save files).
    pub fn function_sources(&self) -> Vec<String> {
        self.sh.st.borrow().fn_sources.clone()
    }

    /// A value as Rhai's `to_debug` shows it (vectors, handles, arrays of them).
    pub fn display(&self, v: &Dynamic) -> String {
        let mut scope = Scope::new();
        scope.push_dynamic("__v", v.flatten_clone());
        self.engine
            .eval_with_scope::<String>(&mut scope, "to_debug(__v)")
            .unwrap_or_else(|_| v.to_string())
    }

    /// Evaluates a Rhai expression in the global scope (what `[expr]` does).
    pub fn eval(&self, expr: &str) -> Result<Dynamic, HostError> {
        self.host().eval_expr(expr)
    }
}

/// The executor's [`Host`] over a session: cheap, re-entrant (a callback can run a command
/// that runs a callback).
pub struct SessionHost<'e> {
    engine: &'e Engine,
    sh: Rc<Shared>,
}

impl<'e> SessionHost<'e> {
    /// A host from inside a registered function.
    pub(crate) fn new(engine: &'e Engine, sh: Rc<Shared>) -> Self {
        SessionHost { engine, sh }
    }

    fn add_origin(
        &self,
        file: &str,
        first_line: usize,
        first_col: usize,
        lines: Rc<Vec<String>>,
    ) -> usize {
        let mut st = self.sh.st.borrow_mut();
        st.origins.push(Origin {
            file: file.to_string(),
            first_line,
            first_col,
            lines,
        });
        st.origins.len() - 1
    }

    /// An AST of the replayed imports, then `stmts`, over the persistent functions.
    fn program(&self, stmts: impl IntoIterator<Item = Stmt>) -> AST {
        let st = self.sh.st.borrow();
        AST::new(
            st.imports.iter().cloned().chain(stmts),
            st.lib.shared_lib().clone(),
        )
    }

    /// Compiles and runs one block of Rhai (`source`, whose line 1 is line `first_line` of
    /// `file`), statement by statement, making its top-level variables global.
    fn run_block(
        &self,
        file: &str,
        first_line: usize,
        lines: Rc<Vec<String>>,
        source: &str,
    ) -> ExecResult<Dynamic> {
        let origin = self.add_origin(file, first_line, 0, lines);
        let Some(_depth) = exec::DepthGuard::enter() else {
            return Err(ExecError::new(
                ErrorKind::Script,
                self.error_at(
                    origin,
                    Position::new(1, 1),
                    format!(
                        "Rhai and commands call each other more than {} levels deep",
                        exec::MAX_CALL_DEPTH
                    ),
                ),
            ));
        };
        let ast = self
            .engine
            .compile(source)
            .map_err(|e| self.map_error(EvalAltResult::from(e), origin))?;
        // Persist the functions first, so the block's statements can call them.
        let has_fns = ast.iter_functions().next().is_some();
        if has_fns {
            let mut fns = ast.clone();
            fns.clear_statements();
            let mut st = self.sh.st.borrow_mut();
            for f in ast.iter_functions() {
                st.fn_origin.insert(f.name.to_string(), origin);
            }
            st.lib = st.lib.merge(&fns);
            st.fn_sources.push(source.to_string());
            st.version += 1;
        }
        let mut scope = self.sh.globals.borrow().scope();
        let mut layout: Vec<String> = Vec::new();
        let mut last = Dynamic::UNIT;
        for stmt in ast.statements() {
            if self.sh.interrupted() {
                return Err(ExecError::new(
                    ErrorKind::Interrupted,
                    self.error_at(origin, stmt.position(), self.sh.interrupt_message()),
                ));
            }
            let program = self.program([stmt.clone()]);
            let r = self
                .engine
                .eval_ast_with_scope::<Dynamic>(&mut scope, &program);
            if let Stmt::Var(x, ..) = stmt {
                if x.2.is_none() {
                    layout.push(x.0.name.to_string());
                }
            }
            self.sync(&mut scope, &layout);
            match r {
                Ok(v) => last = v,
                Err(e) => return Err(self.map_error(*e, origin)),
            }
            if matches!(stmt, Stmt::Import(..)) {
                let mut st = self.sh.st.borrow_mut();
                st.imports.push(stmt.clone());
                st.version += 1;
            }
        }
        Ok(last)
    }

    /// After a top-level statement: the block's own variables (`layout`, in slot order) go
    /// last in the scope (where the compiled slot offsets expect them), made shared and
    /// recorded as globals; everything else (pre-filled or pulled globals) goes first.
    fn sync(&self, scope: &mut Scope<'static>, layout: &[String]) {
        let entries: Vec<(String, Dynamic)> = std::mem::take(scope)
            .into_iter()
            .map(|(n, v, _)| (n, v))
            .collect();
        let mut chosen: Vec<Option<usize>> = vec![None; layout.len()];
        for (k, name) in layout.iter().enumerate() {
            chosen[k] = entries.iter().rposition(|(n, _)| n == name);
        }
        let mut slots: Vec<Option<(String, Dynamic)>> = entries.into_iter().map(Some).collect();
        let mut mine = Vec::with_capacity(layout.len());
        for i in chosen.iter().flatten() {
            if let Some(e) = slots[*i].take() {
                mine.push(e);
            }
        }
        let mut g = self.sh.globals.borrow_mut();
        for (n, v) in slots.into_iter().flatten() {
            push_entry(scope, n, v);
        }
        for (n, v) in mine {
            let v = if v.is_read_only() || v.is_shared() {
                v
            } else {
                v.into_shared()
            };
            // `Dynamic::clone` drops the read-only flag: keep constants constant.
            g.set(
                &n,
                if v.is_read_only() {
                    v.clone().into_read_only()
                } else {
                    v.clone()
                },
            );
            push_entry(scope, n, v);
        }
    }

    /// Evaluates `[expr]` text in the global scope.
    fn eval_expr(&self, src: &str) -> Result<Dynamic, HostError> {
        let ast = self
            .engine
            .compile(src)
            .map_err(|e| HostError::Script(e.to_string()))?;
        let program = {
            let st = self.sh.st.borrow();
            AST::new(
                st.imports
                    .iter()
                    .cloned()
                    .chain(ast.statements().iter().cloned()),
                st.lib.merge(&ast).shared_lib().clone(),
            )
        };
        let mut scope = self.sh.globals.borrow().scope();
        self.engine
            .eval_ast_with_scope::<Dynamic>(&mut scope, &program)
            .map_err(|e| {
                let mut e = *e;
                let pos = e.position();
                e.set_position(Position::NONE);
                let msg = rhai_message(&e);
                HostError::Script(match pos.position() {
                    Some(c) if !pos.is_none() => format!("{msg} (column {c} of the expression)"),
                    _ => msg,
                })
            })
    }

    /// Calls a function pointer with no argument in the global scope.
    fn call_fnptr(&self, f: &FnPtr) -> Result<Dynamic, Box<EvalAltResult>> {
        let ast = {
            let mut st = self.sh.st.borrow_mut();
            let version = st.version;
            match &st.call_ast {
                Some((v, ast)) if *v == version => ast.clone(),
                _ => {
                    let call = self
                        .engine
                        .compile("__cb.call()")
                        .expect("fixed source compiles");
                    let ast = AST::new(
                        st.imports
                            .iter()
                            .cloned()
                            .chain(call.statements().iter().cloned()),
                        st.lib.shared_lib().clone(),
                    );
                    st.call_ast = Some((version, ast.clone()));
                    ast
                }
            }
        };
        let mut scope = Scope::new();
        scope.push_constant("__cb", f.clone());
        self.engine.eval_ast_with_scope::<Dynamic>(&mut scope, &ast)
    }

    fn error_at(&self, origin: usize, pos: Position, message: String) -> LangError {
        let st = self.sh.st.borrow();
        let o = &st.origins[origin];
        let (line, col) = match (pos.line(), pos.position()) {
            (Some(l), c) => (l, c.unwrap_or(1)),
            (None, _) => (1, 1),
        };
        let file_line = o.first_line + line - 1;
        let col = if line == 1 { col + o.first_col } else { col };
        let text = o
            .lines
            .get(file_line.wrapping_sub(1))
            .cloned()
            .unwrap_or_default();
        // Mark the whole identifier or number at the position.
        let len = text
            .chars()
            .skip(col.saturating_sub(1))
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .count()
            .max(1);
        LangError::new(&o.file, Span::new(file_line, col, len), &text, message)
    }

    /// The origin of an imported module's file (made on first use), if `file` is one.
    fn module_origin(&self, file: &str) -> Option<usize> {
        if let Some(o) = self.sh.st.borrow().module_origin.get(file) {
            return Some(*o);
        }
        let lines = self
            .sh
            .st
            .borrow()
            .module_sources
            .borrow()
            .get(file)
            .cloned()?;
        let o = self.add_origin(file, 1, 0, lines);
        self.sh
            .st
            .borrow_mut()
            .module_origin
            .insert(file.to_string(), o);
        Some(o)
    }

    fn pos_text(&self, origin: usize, pos: Position) -> String {
        let e = self.error_at(origin, pos, String::new());
        format!("{}:{}:{}", e.file, e.line, e.col)
    }

    /// Turns a Rhai error of source `origin` into a positioned error; errors inside
    /// functions are placed in the function's own source, with the call chain as notes.
    fn map_error(&self, err: EvalAltResult, origin: usize) -> ExecError {
        let mut notes = Vec::new();
        let mut cur = err;
        let mut org = origin;
        loop {
            match cur {
                EvalAltResult::ErrorInFunctionCall(name, src, inner, pos) => {
                    let shown = if name.starts_with("anon$") {
                        "closure".to_string()
                    } else {
                        format!("function `{name}`")
                    };
                    notes.push(format!("in {shown} called at {}", self.pos_text(org, pos)));
                    // A module's function names its module as its source; the session's
                    // own functions have none and are found by name.
                    if let Some(o) = self
                        .module_origin(&src)
                        .or_else(|| self.sh.st.borrow().fn_origin.get(&name).copied())
                    {
                        org = o;
                    }
                    cur = *inner;
                }
                EvalAltResult::ErrorInModule(name, inner, pos) => {
                    notes.push(format!(
                        "in module '{name}' imported at {}",
                        self.pos_text(org, pos)
                    ));
                    // Positions inside are in the module's own source.
                    if let Some(o) = self.module_origin(&name) {
                        org = o;
                    }
                    cur = *inner;
                }
                _ => break,
            }
        }
        notes.reverse();
        let kind = match &cur {
            EvalAltResult::ErrorTerminated(..) => ErrorKind::Interrupted,
            _ => self.sh.last_kind.take().unwrap_or(ErrorKind::Script),
        };
        let pos = cur.position();
        let message = if kind == ErrorKind::Interrupted {
            self.sh.interrupt_message()
        } else {
            rhai_message_nopos(&cur)
        };
        let mut e = ExecError::new(kind, self.error_at(org, pos, message));
        e.notes = notes;
        e
    }

    /// Turns an executor error into a Rhai error (inside `command()`, `cycle()`, ...),
    /// remembering its kind for the exit code.
    pub(crate) fn to_rhai(&self, e: ExecError) -> Box<EvalAltResult> {
        self.sh.last_kind.set(Some(e.kind));
        let f = &e.error.file;
        let mut msg = if f == "<command>" && !e.error.source_line.is_empty() {
            format!(
                "{} (in `{}`, column {})",
                e.error.message,
                e.error.source_line.trim(),
                e.error.col
            )
        } else if f.starts_with('<') {
            e.error.message.clone()
        } else {
            format!(
                "{}:{}:{}: {}",
                f, e.error.line, e.error.col, e.error.message
            )
        };
        for n in &e.notes {
            msg.push_str(&format!("; {n}"));
        }
        if e.kind == ErrorKind::Interrupted {
            return EvalAltResult::ErrorTerminated(msg.into(), Position::NONE).into();
        }
        msg.into()
    }
}

fn push_entry(scope: &mut Scope<'static>, n: String, v: Dynamic) {
    if v.is_read_only() {
        scope.push_constant_dynamic(n, v);
    } else {
        scope.push_dynamic(n, v);
    }
}

/// A Rhai error's message without its position; runtime errors raised from Rust or by
/// `throw` show their value alone.
pub fn rhai_message_nopos(e: &EvalAltResult) -> String {
    match e {
        EvalAltResult::ErrorRuntime(d, _) if d.is_string() => {
            d.clone().into_string().unwrap_or_default()
        }
        EvalAltResult::ErrorRuntime(d, _) => format!("thrown: {d}"),
        EvalAltResult::ErrorParsing(p, _) => format!("syntax error: {p}"),
        EvalAltResult::ErrorTerminated(..) => "interrupted".into(),
        _ => {
            let s = e.to_string();
            let s = if e.position().is_none() {
                s.as_str()
            } else {
                let suffix = format!(" ({})", e.position());
                s.strip_suffix(suffix.as_str()).unwrap_or(&s)
            };
            lower_first(s)
        }
    }
}

fn rhai_message(e: &EvalAltResult) -> String {
    rhai_message_nopos(e)
}

fn lower_first(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_lowercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

/// A substitution value from a Rhai value.
pub fn to_value(v: &Dynamic) -> Result<Value, SubstituteError> {
    let v = v.flatten_clone();
    if let Some(i) = v.clone().try_cast::<rhai::INT>() {
        return Ok(Value::Int(i));
    }
    if let Some(f) = v.clone().try_cast::<rhai::FLOAT>() {
        return Ok(Value::Real(f));
    }
    if let Some(b) = v.clone().try_cast::<bool>() {
        return Ok(Value::Bool(b));
    }
    if v.is_string() {
        return Ok(Value::Str(v.into_string().unwrap_or_default()));
    }
    if let Some(p) = v.clone().try_cast::<Vec3R>() {
        return Ok(Value::Vec3([p.x, p.y, p.z]));
    }
    if v.is_array() {
        let a = v.clone().into_array().unwrap_or_default();
        if a.len() == 3 {
            let mut out = [0.0; 3];
            for (k, x) in a.iter().enumerate() {
                out[k] = api::as_f64(x).ok_or_else(|| {
                    SubstituteError::NotAValue(format!(
                        "an array used as a vector must hold 3 numbers, got {}",
                        x.type_name()
                    ))
                })?;
            }
            return Ok(Value::Vec3(out));
        }
        return Err(SubstituteError::NotAValue(format!(
            "an array of {} values cannot stand for a command value (a vector needs 3)",
            a.len()
        )));
    }
    Err(SubstituteError::NotAValue(format!("a `{}` cannot stand for a command value (use a number, a string, a vec3 or an array of 3 numbers)", v.type_name())))
}

impl Substitute for SessionHost<'_> {
    fn var(&mut self, name: &str) -> Result<Value, SubstituteError> {
        let g = self.sh.globals.borrow();
        match g.get(name) {
            Some(v) => to_value(v),
            None => {
                let near = crate::lang::parse::suggest(name, g.names.iter().map(String::as_str));
                Err(SubstituteError::NotFound(match near {
                    Some(n) => format!("no global variable named `{name}`; did you mean `{n}`?"),
                    None => format!("no global variable named `{name}` (define it at the top level of a `define` block)"),
                }))
            }
        }
    }

    fn expr(&mut self, src: &str) -> Result<Value, SubstituteError> {
        let v = self
            .eval_expr(src)
            .map_err(|e| SubstituteError::Failed(e.to_string()))?;
        to_value(&v)
    }
}

impl Host for SessionHost<'_> {
    fn print(&mut self, text: &str) {
        self.sh.print(text);
    }

    fn interrupted(&self) -> bool {
        self.sh.interrupted()
    }

    fn interrupt_probe(&self) -> Option<crate::exec::InterruptProbe> {
        Some(self.sh.interrupt_probe())
    }

    fn interrupt_cause(&self) -> String {
        self.sh.interrupt_message()
    }

    fn plan_stop(&mut self, stop: Option<StopPoint>) {
        self.sh.planned.set(stop);
        self.sh.planned_hit.set(false);
        self.sh.ops.set(0);
        self.sh.seen.set(None);
    }

    fn stop_seen(&self) -> Option<StopPoint> {
        self.sh.seen.get()
    }

    fn quiet_steps(&self, step: u64) -> u64 {
        let Ok(st) = self.sh.st.try_borrow() else {
            return 0;
        };
        // A bond may break in any step, and `on_bond_break` must hear of it in that step.
        if bonds::has_break_handler(&st.lib) {
            return 0;
        }
        st.callbacks
            .iter()
            .map(|c| crate::exec::quiet_until_multiple(step, c.every))
            .min()
            .unwrap_or(u64::MAX)
    }

    fn define(&mut self, script: &Script, block: &DefineBlock) -> ExecResult {
        let lines = Rc::new(script.lines.clone());
        self.run_block(&script.file, block.first_line, lines, &block.source)
            .map(|_| ())
    }

    fn script_call(&mut self, path: &str, script: &Script, at: Span) -> ExecResult {
        let text = std::fs::read_to_string(path).map_err(|e| {
            ExecError::new(
                ErrorKind::Model,
                script.error(at, format!("cannot read '{path}': {e}")),
            )
        })?;
        let lines = Rc::new(
            text.split('\n')
                .map(|l| l.trim_end_matches('\r').to_string())
                .collect(),
        );
        let here = format!("{}:{}:{}", script.file, at.line, at.col);
        self.run_block(path, 1, lines, &text)
            .map(|_| ())
            .map_err(|e| e.note(format!("in the file called at {here}")))
    }

    fn callback_add(&mut self, function: &str, every: u64) -> Result<(), HostError> {
        let exists = self
            .sh
            .st
            .borrow()
            .lib
            .iter_functions()
            .any(|f| f.name == function && f.params.is_empty());
        if !exists {
            let st = self.sh.st.borrow();
            let names: Vec<&str> = st.lib.iter_functions().map(|f| f.name).collect();
            let near = crate::lang::parse::suggest(function, names.iter().copied());
            return Err(HostError::NotFound(match near {
                Some(n) => format!("no Rhai function `{function}()` of no argument; did you mean `{n}`?"),
                None => format!("no Rhai function `{function}()` of no argument (define it in a `define` block first)"),
            }));
        }
        let f = FnPtr::new(function).map_err(|e| HostError::BadArgument(e.to_string()))?;
        add_callback(&self.sh, function.to_string(), f, every);
        Ok(())
    }

    fn callback_remove(&mut self, function: &str) -> Result<(), HostError> {
        let mut st = self.sh.st.borrow_mut();
        let before = st.callbacks.len();
        st.callbacks.retain(|c| c.name != function);
        if st.callbacks.len() == before {
            let names: Vec<String> = st.callbacks.iter().map(|c| c.name.clone()).collect();
            return Err(HostError::NotFound(if names.is_empty() {
                format!("`{function}` is not a callback (there are none)")
            } else {
                format!(
                    "`{function}` is not a callback (callbacks: {})",
                    names.join(", ")
                )
            }));
        }
        Ok(())
    }

    fn running_hook(&self) -> Option<String> {
        self.sh.running_callback.borrow().clone()
    }

    fn model_cleared(&mut self) {
        // The old model's callbacks would fire in the new one; functions and globals stay.
        self.sh.st.borrow_mut().callbacks.clear();
    }

    fn between_steps(&mut self, _model: &RefCell<Model>, step: u64) -> ExecResult {
        let due: Vec<(String, FnPtr)> = {
            let st = self.sh.st.borrow();
            // `on_bond_break(e)` once per bond broken in this step, before the callbacks.
            let breaks = bonds::break_calls(&self.sh, &st.lib, step);
            if st.callbacks.is_empty() && breaks.is_empty() {
                return Ok(());
            }
            let every = st
                .callbacks
                .iter()
                .filter(|c| step.is_multiple_of(c.every))
                .map(|c| (c.name.clone(), c.f.clone()));
            breaks.into_iter().chain(every).collect()
        };
        for (name, f) in due {
            // Nested callbacks (a callback that cycles) keep the outer start time.
            let outer = self.sh.callback_since.get();
            self.sh
                .callback_since
                .set(Some(outer.unwrap_or_else(Instant::now)));
            let outer_name = self.sh.running_callback.replace(Some(name.clone()));
            let r = self.call_fnptr(&f);
            self.sh.running_callback.replace(outer_name);
            self.sh.callback_since.set(outer);
            if let Err(e) = r {
                let origin = self.sh.st.borrow().fn_origin.get(f.fn_name()).copied();
                let mut err = match origin {
                    Some(o) => self.map_error(*e, o),
                    None => {
                        let kind = self.sh.last_kind.take().unwrap_or(ErrorKind::Script);
                        ExecError::new(
                            kind,
                            LangError::new(
                                "<callback>",
                                Span::new(1, 1, 1),
                                "",
                                rhai_message_nopos(&e),
                            ),
                        )
                    }
                };
                // The callback layer wraps the function call: drop the synthetic outer frame.
                err.notes.retain(|n| !n.contains("<callback>"));
                return Err(err.note(format!("in callback `{name}` after step {step}")));
            }
        }
        Ok(())
    }

    fn save_state(&mut self) -> Result<(crate::io::save::HostState, Vec<String>), HostError> {
        output::save_state(self)
    }

    fn restore_state(&mut self, state: &crate::io::save::HostState) -> Result<(), HostError> {
        // What fails here is the saved state itself: a source, a value or a callback.
        output::restore_state(self, state)
    }

    fn call_number(&mut self, function: &str) -> Result<f64, HostError> {
        // A script function or a registered one (`kinetic_energy`, `ball_count`, ...).
        let f = FnPtr::new(function).map_err(|e| HostError::BadArgument(e.to_string()))?;
        let v = self.call_fnptr(&f).map_err(|e| match *e {
            EvalAltResult::ErrorFunctionNotFound(..) => {
                HostError::NotFound(format!("no Rhai function `{function}()` of no argument"))
            }
            EvalAltResult::ErrorTerminated(..) => {
                HostError::Interrupted(format!("in `{function}()`: {}", rhai_message_nopos(&e)))
            }
            e => HostError::Script(format!("in `{function}()`: {}", rhai_message_nopos(&e))),
        })?;
        api::as_f64(&v).ok_or_else(|| {
            HostError::BadArgument(format!(
                "`{function}()` returned a {}, not a number",
                v.type_name()
            ))
        })
    }

    fn help(&self, topic: Option<&str>) -> Option<String> {
        match topic.map(|t| t.trim().to_lowercase()) {
            None => crate::lang::help_text(None).ok().map(|t| {
                format!(
                    "{t}\n\nScripting: `help rhai` (the Rhai API), `help globals` (how variables are shared), \
                     `help stdlib` (import \"units\" as u), `help repl`."
                )
            }),
            Some(t) if t == "rhai" || t == "script" || t == "fish" || t == "api" => Some(api_help()),
            Some(t) if t == "globals" || t == "variables" => Some(GLOBALS_HELP.to_string()),
            Some(t) if t == "stdlib" || t == "import" || t == "units" => Some(stdlib_help()),
            Some(t) if t == "repl" => Some(REPL_HELP.to_string()),
            _ => None,
        }
    }
}

/// A host error raised in Rhai (`callback()`, `remove_callback()`): an interrupt stays one.
impl From<HostError> for Box<EvalAltResult> {
    fn from(e: HostError) -> Self {
        match e {
            HostError::Interrupted(m) => {
                EvalAltResult::ErrorTerminated(m.into(), Position::NONE).into()
            }
            e => e.to_string().into(),
        }
    }
}

/// Adds (or replaces) a callback.
fn add_callback(sh: &Shared, name: String, f: FnPtr, every: u64) {
    let mut st = sh.st.borrow_mut();
    st.callbacks.retain(|c| c.name != name);
    st.callbacks.push(Callback {
        name,
        f,
        every: every.max(1),
    });
}

/// Parses `--set NAME=VALUE` values: an integer, a real, `true`/`false`, else a string.
pub fn parse_set_value(v: &str) -> Dynamic {
    if let Ok(i) = v.parse::<rhai::INT>() {
        return i.into();
    }
    if let Ok(f) = v.parse::<rhai::FLOAT>() {
        return f.into();
    }
    match v {
        "true" => true.into(),
        "false" => false.into(),
        _ => v.to_string().into(),
    }
}

/// Lexes a command text for the REPL's completion and multi-line checks.
pub fn lex_ok(text: &str) -> bool {
    lex("<repl>", text).is_ok()
}
