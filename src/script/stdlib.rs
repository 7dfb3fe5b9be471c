//! `import "name" as m;`: the module resolver. It looks for `name.rhai` first in the user's
//! library directories (`--lib DIR`, in order, then the directories of `BALLAST_LIB`,
//! separated by `:`), then among the modules of `stdlib/`, which are embedded in the binary
//! so they work from any directory. Modules are compiled once per session.
//!
//! To ship a new stdlib module: add `stdlib/NAME.rhai` and a line in [`STDLIB`].

use rhai::{Engine, EvalAltResult, Module, ModuleResolver, Position, Scope, Shared};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::PathBuf;
use std::rc::Rc;

/// The source lines of each module read so far, by the file name its functions report
/// (the module's path, or `stdlib/NAME.rhai`): errors inside a module show its own lines.
pub type ModuleSources = Rc<RefCell<HashMap<String, Rc<Vec<String>>>>>;

/// The embedded standard library: (module name, source).
pub static STDLIB: &[(&str, &str)] = &[
    ("units", include_str!("../../stdlib/units.rhai")),
    ("packing", include_str!("../../stdlib/packing.rhai")),
    ("servo", include_str!("../../stdlib/servo.rhai")),
    ("measure", include_str!("../../stdlib/measure.rhai")),
    ("flowback", include_str!("../../stdlib/flowback.rhai")),
];

/// Names of the embedded modules.
pub fn stdlib_module_names() -> Vec<&'static str> {
    STDLIB.iter().map(|(n, _)| *n).collect()
}

/// The source of an embedded module.
pub fn stdlib_source(name: &str) -> Option<&'static str> {
    STDLIB.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

/// `help stdlib`.
pub fn stdlib_help() -> String {
    let mut s = String::from(
        "The standard library: `import \"NAME\" as m;` then `m::f(...)`.\n\
         Search order: each `--lib DIR`, the directories of $BALLAST_LIB (':'-separated), then the\n\
         modules built into ballast:\n",
    );
    for (name, src) in STDLIB {
        let first: Vec<&str> = src
            .lines()
            .take_while(|l| l.starts_with("//"))
            .map(|l| l.trim_start_matches("//"))
            .collect();
        s.push_str(&format!("\n{name}:\n"));
        for l in first {
            s.push_str(&format!("  {l}\n"));
        }
    }
    s
}

/// Resolves `import` paths: user directories first, then the embedded stdlib.
pub struct LibResolver {
    dirs: Vec<PathBuf>,
    cache: RefCell<HashMap<String, Shared<Module>>>,
    sources: ModuleSources,
}

impl LibResolver {
    /// A resolver searching `dirs` (the CLI passes `--lib DIR`s, then `BALLAST_LIB`'s), then
    /// the stdlib.
    pub fn new(dirs: Vec<PathBuf>) -> Self {
        LibResolver {
            dirs,
            cache: RefCell::new(HashMap::new()),
            sources: ModuleSources::default(),
        }
    }

    /// The source lines of the modules this resolver has read, shared with the caller.
    pub fn sources(&self) -> ModuleSources {
        self.sources.clone()
    }

    /// The directories searched before the stdlib.
    pub fn dirs(&self) -> &[PathBuf] {
        &self.dirs
    }

    fn source_of(&self, path: &str) -> Option<(String, String)> {
        let file = if path.ends_with(".rhai") {
            path.to_string()
        } else {
            format!("{path}.rhai")
        };
        for d in &self.dirs {
            let p = d.join(&file);
            if let Ok(text) = std::fs::read_to_string(&p) {
                return Some((p.to_string_lossy().into_owned(), text));
            }
        }
        let p = std::path::Path::new(&file);
        if p.is_absolute() {
            if let Ok(text) = std::fs::read_to_string(p) {
                return Some((file.clone(), text));
            }
        }
        let name = path.trim_end_matches(".rhai");
        stdlib_source(name).map(|s| (format!("stdlib/{name}.rhai"), s.to_string()))
    }
}

impl ModuleResolver for LibResolver {
    fn resolve(
        &self,
        engine: &Engine,
        _source: Option<&str>,
        path: &str,
        pos: Position,
    ) -> Result<Shared<Module>, Box<EvalAltResult>> {
        if let Some(m) = self.cache.borrow().get(path) {
            return Ok(m.clone());
        }
        let Some((file, text)) = self.source_of(path) else {
            let mut known = stdlib_module_names().join(", ");
            if !self.dirs.is_empty() {
                known.push_str(&format!(
                    "; searched {}",
                    self.dirs
                        .iter()
                        .map(|d| d.display().to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            let msg = format!("no module \"{path}\" (built-in modules: {known})");
            return Err(EvalAltResult::ErrorRuntime(msg.into(), pos).into());
        };
        self.sources.borrow_mut().insert(
            file.clone(),
            Rc::new(text.lines().map(str::to_string).collect()),
        );
        let mut ast = engine.compile(&text).map_err(|e| {
            Box::new(EvalAltResult::ErrorInModule(
                file.clone(),
                EvalAltResult::from(e).into(),
                pos,
            ))
        })?;
        // The module's functions report this name as their source (`ErrorInFunctionCall`).
        ast.set_source(file.clone());
        let m = Module::eval_ast_as_new(Scope::new(), &ast, engine)
            .map_err(|e| Box::new(EvalAltResult::ErrorInModule(file.clone(), e, pos)))?;
        let m: Shared<Module> = m.into();
        self.cache.borrow_mut().insert(path.to_string(), m.clone());
        Ok(m)
    }
}
