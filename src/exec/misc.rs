//! `script call`, `program call`, `callback add|remove`, `help`.

use super::{run_script, Cx, ErrorKind, ExecError, ExecResult};
use crate::lang::{help_text, lex, Command, Script};
use std::cell::Cell;
use std::path::{Path, PathBuf};

thread_local! {
    static CALL_DEPTH: Cell<usize> = const { Cell::new(0) };
}

/// Deepest nesting of `program call` / `script call`.
pub const MAX_CALL_DEPTH: usize = 32;

/// Guards the call depth; decremented on drop.
pub struct DepthGuard;

impl DepthGuard {
    /// Enters one more level, or `None` when too deep.
    pub fn enter() -> Option<DepthGuard> {
        CALL_DEPTH.with(|d| {
            if d.get() >= MAX_CALL_DEPTH {
                None
            } else {
                d.set(d.get() + 1);
                Some(DepthGuard)
            }
        })
    }
}

impl Drop for DepthGuard {
    fn drop(&mut self) {
        CALL_DEPTH.with(|d| d.set(d.get().saturating_sub(1)));
    }
}

/// Finds a file named in a command: as given (relative to the working directory), else
/// relative to the directory of the file the command is in.
pub fn resolve_path(name: &str, from: &Script) -> PathBuf {
    let p = Path::new(name);
    if p.is_absolute() || p.exists() {
        return p.to_path_buf();
    }
    if let Some(dir) = Path::new(&from.file).parent() {
        let q = dir.join(p);
        if q.exists() {
            return q;
        }
    }
    p.to_path_buf()
}

/// True for a file that runs as Rhai (`.rhai`, any case): the rule of `ballast run`.
pub fn is_rhai_file(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("rhai"))
}

/// `script call` and `program call`: either runs a `.rhai` file as Rhai and any other file as
/// commands, as `ballast run` does, so a file runs the same whichever is used.
pub(super) fn script_call(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let a = cmd.get("file").expect("required");
    let name = a.value.as_str().unwrap_or("").to_string();
    let path = resolve_path(&name, cx.script);
    let Some(_g) = DepthGuard::enter() else {
        return Err(cx.err(
            a.value_span,
            format!("files call each other more than {MAX_CALL_DEPTH} levels deep"),
        ));
    };
    if is_rhai_file(&path) {
        return cx
            .host
            .script_call(&path.to_string_lossy(), cx.script, a.value_span);
    }
    let text = std::fs::read_to_string(&path).map_err(|e| {
        cx.err(
            a.value_span,
            format!("cannot read '{}': {e}", path.display()),
        )
    })?;
    let script =
        lex(&path.to_string_lossy(), &text).map_err(|e| ExecError::new(ErrorKind::Parse, e))?;
    let here = format!("{}:{}:{}", cx.script.file, a.span.line, a.span.col);
    run_script(&script, cx.model, cx.host)
        .map_err(|e| e.note(format!("in the file called at {here}")))
}

/// `program failed` is read by [`run_script`] before the input it announces; met anywhere else
/// (twice in a row, through `command()`), it announces nothing.
pub(super) fn program_failed(cmd: &Command, cx: &mut Cx) -> ExecResult {
    Err(cx.err(cmd.span, "`program failed` stands in a command file just before the input that failed (a REPL journal writes it)"))
}

pub(super) fn callback_add(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let f = cmd.get("function").expect("required");
    let name = f.value.as_str().unwrap_or("").to_string();
    let every = super::int_at_least(cmd, "every", 1, cx)?;
    cx.host
        .callback_add(&name, every)
        .map_err(|e| cx.host_error(f.value_span, e))
}

pub(super) fn callback_remove(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let f = cmd.get("function").expect("required");
    let name = f.value.as_str().unwrap_or("").to_string();
    cx.host
        .callback_remove(&name)
        .map_err(|e| cx.host_error(f.value_span, e))
}

pub(super) fn help(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let topic = match cmd.get("topic").map(|a| &a.value) {
        Some(crate::lang::ArgValue::Strs(v)) if !v.is_empty() => Some(v.join(" ")),
        _ => None,
    };
    let span = cmd.get("topic").map(|a| a.value_span).unwrap_or(cmd.span);
    let text = match cx.host.help(topic.as_deref()) {
        Some(t) => t,
        None => help_text(topic.as_deref())
            .map_err(|m| ExecError::new(ErrorKind::Parse, cx.script.error(span, m.to_string())))?,
    };
    cx.print(text);
    Ok(())
}
