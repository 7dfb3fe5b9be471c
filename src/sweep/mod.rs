//! Parameter sweeps: one script run over a grid of parameters, as separate `ballast run`
//! processes, on this machine (`sweep run`) or as a Slurm job array (`sweep slurm`, `sweep task`),
//! with resume, status and a merge of every task's results (`sweep merge`).
//!
//! A sweep definition is a Rhai file whose value is a map:
//!
//! ```text
//! #{
//!     script: "width.rhai",                 // run once per task; relative to this file
//!     out: "../../out/canon2003",           // the sweep's folder; relative to this file
//!     grid: #{ w_ratio: [3.0, 7.0, 20.0] }, // lists per parameter: their product
//!     seeds: 8,                             // seed = 1..=8 (or a list), the innermost loop
//! }
//! ```
//!
//! Task `i` is one run `ballast run SCRIPT --threads 1 --set NAME=VALUE ... --set out=DIR`; its
//! script writes `DIR/results.json` (a JSON object). The numbering is the same everywhere: the
//! explicit `cases` in order, each crossed with the `grid` (first name slowest), each with every
//! seed. See docs/sweeps.md for every key.

mod merge;
mod run;
mod slurm;

pub use merge::merge;

/// Why `ballast sweep` could not read a definition or merge its results; the message is the
/// one printed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// The definition file cannot be read.
    #[error("{0}")]
    Io(String),
    /// The definition is not valid (positioned at its file, line and column).
    #[error("{0}")]
    Definition(String),
    /// The task results cannot be merged (a results file unreadable or not a JSON object, a
    /// report that failed).
    #[error("{0}")]
    Results(String),
}
pub use run::{run_local, run_task, LocalOptions};
pub use slurm::{slurm_script, SlurmOptions};

use rhai::{Dynamic, Engine, Map, Scope};
use std::fmt;
use std::path::{Component, Path, PathBuf};

/// A parameter's value: what `--set NAME=VALUE` passes and a CSV cell shows.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// An integer.
    Int(i64),
    /// A float (written so that it reads back as the same float, never as an integer).
    Float(f64),
    /// true or false.
    Bool(bool),
    /// Text.
    Str(String),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            Value::Int(i) => write!(f, "{i}"),
            // Debug keeps the ".0" of an integral float, so `--set` reads it back as a float.
            Value::Float(x) => write!(f, "{x:?}"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Str(s) => write!(f, "{s}"),
        }
    }
}

/// One task: a run of the script with its parameter values, writing into its own folder.
#[derive(Clone, Debug)]
pub struct Task {
    /// Position in the task list, from 0.
    pub index: usize,
    /// The parameters, in the sweep's column order.
    pub values: Vec<(String, Value)>,
    /// The script this task runs.
    pub script: PathBuf,
    /// The task's output folder (its script writes results.json there).
    pub dir: PathBuf,
    /// The arguments after the executable: `run ... SCRIPT --threads 1 --set ...`.
    pub args: Vec<String>,
    /// The command with its paths relative to the definition's folder: what the completion
    /// marker records, the same whatever folder the sweep is run from.
    key: String,
}

/// A loaded sweep definition: its fixed task list and where it writes.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The definition file.
    pub file: PathBuf,
    /// A short name (the Slurm job name): the `name` key or the file's stem.
    pub name: String,
    /// The sweep's folder.
    pub out: PathBuf,
    /// The parameter names, in column order (cases' keys, the grid's, then seed).
    pub names: Vec<String>,
    /// The names that are replicates (seed): left out of a combination when merging.
    pub replicate: Vec<String>,
    /// Every task, numbered from 0.
    pub tasks: Vec<Task>,
    /// The result fields of the summary tables, in this order (None: every field, sorted).
    pub fields: Option<Vec<String>>,
    /// The report script `sweep merge` runs after merging, if any.
    pub report: Option<PathBuf>,
    /// The `--set NAME=VALUE` given to the definition itself (passed on to `sweep task` on a
    /// cluster node and to the report).
    pub sets: Vec<(String, String)>,
}

/// The keys a definition map may have.
const KEYS: &[&str] = &[
    "script",
    "out",
    "grid",
    "order",
    "cases",
    "seeds",
    "set",
    "params",
    "folder",
    "args",
    "report",
    "name",
    "replicate",
    "fields",
];

/// Marker of a task whose run ended with exit code 0 and a results.json (written last, atomically).
pub const DONE: &str = "sweep.done";
/// Marker of a task whose run failed (its exit code and log path).
pub const FAILED: &str = "sweep.failed";
/// The file each task's script writes into its folder.
pub const RESULTS: &str = "results.json";
/// Each task's log (the run's stdout and stderr).
pub const LOG: &str = "run.log";

/// `FILE:LINE:COL: error: ...` at the first whole-word occurrence of `word` in `text`
/// (line 1 column 1 when it does not occur).
fn error_at(file: &str, text: &str, word: &str, message: impl Into<String>) -> String {
    let mut at = None;
    if !word.is_empty() {
        'lines: for (i, line) in text.split('\n').enumerate() {
            let mut from = 0;
            while let Some(k) = line[from..].find(word) {
                let s = from + k;
                let e = s + word.len();
                let ident = |c: char| c.is_alphanumeric() || c == '_';
                let before = line[..s].chars().next_back().is_some_and(ident);
                let after = line[e..].chars().next().is_some_and(ident);
                if !before && !after {
                    at = Some((i, line[..s].chars().count() + 1, word.chars().count()));
                    break 'lines;
                }
                from = e;
            }
        }
    }
    let (line, col, len) = at.unwrap_or((0, 1, 1));
    let src = text
        .split('\n')
        .nth(line)
        .unwrap_or("")
        .trim_end_matches('\r');
    crate::lang::LangError::new(
        file,
        crate::lang::Span::new(line + 1, col, len),
        src,
        message,
    )
    .to_string()
}

/// A path made lexically shorter: `a/b/../c` -> `a/c` (so listed folders read plainly).
fn normalize(p: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            c => out.push(c.as_os_str()),
        }
    }
    if out.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        out
    }
}

/// "an array", "a string", ...: a value's type for an error message.
fn kind(d: &Dynamic) -> String {
    match d.type_name() {
        "i64" | "i32" => "an integer".into(),
        "f64" | "f32" => "a float".into(),
        "()" => "nothing (unit)".into(),
        t if t.contains("Map") || t == "map" => "a map".into(),
        t if t.starts_with(['a', 'e', 'i', 'o', 'u']) => format!("an {t}"),
        t => format!("a {t}"),
    }
}

fn is_identifier(n: &str) -> bool {
    n.chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
        && n.chars().all(|c| c.is_alphanumeric() || c == '_')
}

fn value_of(d: &Dynamic) -> Option<Value> {
    if let Ok(i) = d.as_int() {
        Some(Value::Int(i))
    } else if let Ok(x) = d.as_float() {
        Some(Value::Float(x))
    } else if let Ok(b) = d.as_bool() {
        Some(Value::Bool(b))
    } else if d.is_string() {
        Some(Value::Str(d.to_string()))
    } else {
        None
    }
}

/// `{name}` in `template` replaced by the task's values (`{index}` by its number).
fn fill(template: &str, values: &[(String, Value)], index: usize) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = template;
    while let Some(s) = rest.find('{') {
        out.push_str(&rest[..s]);
        let e = rest[s..]
            .find('}')
            .ok_or_else(|| format!("'{template}': a '{{' without its '}}'"))?
            + s;
        let name = &rest[s + 1..e];
        if name == "index" {
            out.push_str(&index.to_string());
        } else {
            let v = values.iter().find(|(n, _)| n == name).ok_or_else(|| {
                format!("'{template}': {{{name}}} is not a parameter of the sweep")
            })?;
            out.push_str(&v.1.to_string());
        }
        rest = &rest[e + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// The default folder of a task: `name=value` joined by `,` (characters other than letters,
/// digits and `._-` become `_`).
fn default_folder(values: &[(String, Value)]) -> String {
    let clean = |s: String| {
        s.chars()
            .map(|c| {
                if c.is_alphanumeric() || "._-".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect::<String>()
    };
    values
        .iter()
        .map(|(n, v)| format!("{n}={}", clean(v.to_string())))
        .collect::<Vec<_>>()
        .join(",")
}

impl Sweep {
    /// Loads a definition: evaluates the file (with `sets` as variables) and builds the task
    /// list. Every error names the file, line and column and is found before anything runs.
    pub fn load(file: &Path, sets: &[(String, String)]) -> Result<Sweep, SweepError> {
        let name = file.to_string_lossy().to_string();
        let text = std::fs::read_to_string(file).map_err(|e| {
            SweepError::Io(format!(
                "error: cannot read the sweep definition '{name}': {e}"
            ))
        })?;
        Sweep::from_definition(file, &name, &text, sets).map_err(SweepError::Definition)
    }

    /// [`Sweep::load`] of the text `text` of `file` (shown as `name`); `Err` is the
    /// positioned message.
    fn from_definition(
        file: &Path,
        name: &str,
        text: &str,
        sets: &[(String, String)],
    ) -> Result<Sweep, String> {
        let name = name.to_string();
        let dir = file.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut engine = Engine::new();
        engine.set_max_expr_depths(64, 32);
        engine.set_max_call_levels(64);
        engine.set_max_operations(50_000_000);
        engine.set_module_resolver(rhai::module_resolvers::FileModuleResolver::new_with_path(
            if dir.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                dir.clone()
            },
        ));
        let mut scope = Scope::new();
        // Lets a definition tell `ballast sweep` from a plain `ballast run` of it.
        scope.push("sweep_definition", true);
        for (n, v) in sets {
            scope.push_dynamic(n.clone(), crate::script::parse_set_value(v));
        }
        let lines: Vec<&str> = text.split('\n').collect();
        let value = engine
            .eval_with_scope::<Dynamic>(&mut scope, text)
            .map_err(|e| {
                let pos = e.position();
                let line = pos.line().unwrap_or(1);
                let src = lines
                    .get(line - 1)
                    .copied()
                    .unwrap_or("")
                    .trim_end_matches('\r');
                crate::lang::LangError::new(
                    &name,
                    crate::lang::Span::new(line, pos.position().unwrap_or(1), 1),
                    src,
                    crate::script::rhai_message_nopos(&e),
                )
                .to_string()
            })?;
        let at = |word: &str, msg: String| error_at(&name, text, word, msg);
        let m: Map = value.clone().try_cast::<Map>().ok_or_else(|| {
            at(
                "",
                format!(
                    "a sweep definition must end with a map #{{script, out, grid, ...}}, not {}",
                    kind(&value)
                ),
            )
        })?;
        for k in m.keys() {
            if !KEYS.contains(&k.as_str()) {
                return Err(at(
                    k,
                    format!(
                        "unknown key '{k}' in the sweep definition (expected one of: {})",
                        KEYS.join(", ")
                    ),
                ));
            }
        }
        let string = |k: &str| -> Result<Option<String>, String> {
            match m.get(k) {
                None => Ok(None),
                Some(v) if v.is_string() => Ok(Some(v.to_string())),
                Some(v) => Err(at(k, format!("'{k}' must be a string, not {}", kind(v)))),
            }
        };
        let script_t = string("script")?.ok_or_else(|| {
            at(
                "",
                "the sweep definition needs `script`, the script each task runs".into(),
            )
        })?;
        let out_t = string("out")?.ok_or_else(|| {
            at(
                "",
                "the sweep definition needs `out`, the sweep's folder".into(),
            )
        })?;
        let out = normalize(&dir.join(&out_t));

        // The parameter schema: names the script understands.
        let schema: Option<Vec<String>> = match m.get("params") {
            None => None,
            Some(p) => Some(
                p.clone()
                    .try_cast::<Map>()
                    .ok_or_else(|| {
                        at(
                            "params",
                            "'params' must be a map of parameter names to their descriptions"
                                .into(),
                        )
                    })?
                    .keys()
                    .map(|k| k.to_string())
                    .collect(),
            ),
        };
        // Values of one parameter, checked.
        let check_value = |key: &str, n: &str, d: &Dynamic| -> Result<Value, String> {
            value_of(d).ok_or_else(|| {
                at(
                    n,
                    format!(
                        "{key}: the value of '{n}' must be a number, a string or a bool, not {}",
                        kind(d)
                    ),
                )
            })
        };
        let check_name = |key: &str, n: &str| -> Result<(), String> {
            if !is_identifier(n) {
                return Err(at(n, format!("{key}: '{n}' is not a valid parameter name (letters, digits and _, not starting with a digit)")));
            }
            if n == "out" {
                return Err(at(n, format!("{key}: 'out' is set by the sweep (each task's folder); choose another name")));
            }
            if let Some(s) = &schema {
                if !s.iter().any(|x| x == n) {
                    return Err(at(n, format!("{key}: unknown parameter '{n}' (the definition's `params` declares: {})", s.join(", "))));
                }
            }
            Ok(())
        };

        // Explicit cases.
        let mut case_names: Vec<String> = Vec::new();
        let mut cases: Vec<Vec<(String, Value)>> = Vec::new();
        if let Some(c) = m.get("cases") {
            let list = c.clone().try_cast::<rhai::Array>().ok_or_else(|| {
                at(
                    "cases",
                    "'cases' must be an array of maps #{name: value}".into(),
                )
            })?;
            if list.is_empty() {
                return Err(at(
                    "cases",
                    "'cases' is empty: the sweep has no task".into(),
                ));
            }
            for (k, d) in list.iter().enumerate() {
                let cm = d.clone().try_cast::<Map>().ok_or_else(|| {
                    at(
                        "cases",
                        format!("case {k} must be a map #{{name: value}}, not {}", kind(d)),
                    )
                })?;
                let names: Vec<String> = cm.keys().map(|s| s.to_string()).collect();
                if k == 0 {
                    case_names = names.clone();
                } else if names != case_names {
                    return Err(at("cases", format!("case {k} has the parameters [{}], case 0 has [{}]: every case sets the same names", names.join(", "), case_names.join(", "))));
                }
                let mut vals = Vec::new();
                for (n, v) in cm.iter() {
                    check_name("cases", n)?;
                    vals.push((n.to_string(), check_value("cases", n, v)?));
                }
                cases.push(vals);
            }
        } else {
            cases.push(Vec::new());
        }

        // The grid: a product of lists, in `order` (default: the names sorted).
        let mut grid: Vec<(String, Vec<Value>)> = Vec::new();
        if let Some(g) = m.get("grid") {
            let gm = g.clone().try_cast::<Map>().ok_or_else(|| {
                at(
                    "grid",
                    "'grid' must be a map of parameter names to lists of values".into(),
                )
            })?;
            let mut names: Vec<String> = gm.keys().map(|s| s.to_string()).collect();
            if let Some(o) = m.get("order") {
                let o: Vec<String> = o
                    .clone()
                    .try_cast::<rhai::Array>()
                    .ok_or_else(|| {
                        at(
                            "order",
                            "'order' must be an array of the grid's names".into(),
                        )
                    })?
                    .iter()
                    .map(|x| x.to_string())
                    .collect();
                let mut a = o.clone();
                a.sort();
                if a != names {
                    return Err(at(
                        "order",
                        format!(
                            "'order' [{}] must list each name of the grid [{}] once",
                            o.join(", "),
                            names.join(", ")
                        ),
                    ));
                }
                names = o;
            }
            for n in names {
                check_name("grid", &n)?;
                if case_names.contains(&n) {
                    return Err(at(&n, format!("grid: '{n}' is also set by `cases`")));
                }
                let d = &gm[n.as_str()];
                let list = match d.clone().try_cast::<rhai::Array>() {
                    Some(l) => l,
                    None => vec![d.clone()],
                };
                if list.is_empty() {
                    return Err(at(
                        &n,
                        format!("grid: the list of '{n}' is empty, so the grid has no task"),
                    ));
                }
                let vals = list
                    .iter()
                    .map(|v| check_value("grid", &n, v))
                    .collect::<Result<Vec<_>, _>>()?;
                grid.push((n, vals));
            }
        }

        // Seeds: `seeds: N` is 1..=N, or an explicit list; the innermost loop.
        let mut seeds: Vec<Value> = Vec::new();
        if let Some(s) = m.get("seeds") {
            if case_names
                .iter()
                .chain(grid.iter().map(|g| &g.0))
                .any(|n| n == "seed")
            {
                return Err(at("seeds", "'seeds' and a parameter named 'seed' in `cases` or `grid`: give the seeds once".into()));
            }
            check_name("seeds", "seed")?;
            if let Ok(n) = s.as_int() {
                if n < 1 {
                    return Err(at(
                        "seeds",
                        format!("'seeds' is {n}: the sweep needs at least one seed"),
                    ));
                }
                seeds = (1..=n).map(Value::Int).collect();
            } else if let Some(list) = s.clone().try_cast::<rhai::Array>() {
                if list.is_empty() {
                    return Err(at(
                        "seeds",
                        "'seeds' is an empty list: the sweep has no task".into(),
                    ));
                }
                for v in &list {
                    seeds.push(Value::Int(v.as_int().map_err(|_| {
                        at(
                            "seeds",
                            format!("'seeds' must hold integers, not {}", kind(v)),
                        )
                    })?));
                }
            } else {
                return Err(at(
                    "seeds",
                    format!(
                        "'seeds' must be a count or a list of integers, not {}",
                        kind(s)
                    ),
                ));
            }
        }

        // Fixed values for every task.
        let mut fixed: Vec<(String, Value)> = Vec::new();
        if let Some(s) = m.get("set") {
            let sm = s
                .clone()
                .try_cast::<Map>()
                .ok_or_else(|| at("set", "'set' must be a map of names to values".into()))?;
            for (n, v) in sm.iter() {
                check_name("set", n)?;
                if case_names
                    .iter()
                    .chain(grid.iter().map(|g| &g.0))
                    .any(|x| x == n.as_str())
                    || (n == "seed" && !seeds.is_empty())
                {
                    return Err(at(n, format!("set: '{n}' is also a swept parameter")));
                }
                fixed.push((n.to_string(), check_value("set", n, v)?));
            }
        }
        let extra_args: Vec<String> = match m.get("args") {
            None => Vec::new(),
            Some(a) => a
                .clone()
                .try_cast::<rhai::Array>()
                .ok_or_else(|| {
                    at(
                        "args",
                        "'args' must be an array of strings (options for `ballast run`)".into(),
                    )
                })?
                .iter()
                .map(|x| x.to_string())
                .collect(),
        };
        let fields: Option<Vec<String>> = match m.get("fields") {
            None => None,
            Some(a) => Some(
                a.clone()
                    .try_cast::<rhai::Array>()
                    .ok_or_else(|| at("fields", "'fields' must be an array of result names (the columns of the summary)".into()))?
                    .iter()
                    .map(|x| x.to_string())
                    .collect(),
            ),
        };
        let folder_t = string("folder")?;
        let report = string("report")?.map(|r| normalize(&dir.join(r)));
        if let Some(r) = &report {
            if !r.is_file() {
                return Err(at(
                    "report",
                    format!("the report script '{}' does not exist", r.display()),
                ));
            }
        }
        let sweep_name = string("name")?.unwrap_or_else(|| {
            file.file_stem()
                .map(|s| s.to_string_lossy().to_string())
                .unwrap_or_else(|| "sweep".into())
        });
        let mut names: Vec<String> = case_names.clone();
        names.extend(grid.iter().map(|g| g.0.clone()));
        if !seeds.is_empty() {
            names.push("seed".into());
        }
        let replicate: Vec<String> = match m.get("replicate") {
            None => names.iter().filter(|n| *n == "seed").cloned().collect(),
            Some(r) => {
                let r: Vec<String> = r
                    .clone()
                    .try_cast::<rhai::Array>()
                    .ok_or_else(|| {
                        at(
                            "replicate",
                            "'replicate' must be an array of parameter names".into(),
                        )
                    })?
                    .iter()
                    .map(|x| x.to_string())
                    .collect();
                for n in &r {
                    if !names.contains(n) {
                        return Err(at(
                            "replicate",
                            format!("replicate: '{n}' is not a swept parameter"),
                        ));
                    }
                }
                r
            }
        };

        // A parameter the script never mentions is most likely a typo (without a schema).
        if schema.is_none() {
            for n in names.iter().chain(fixed.iter().map(|f| &f.0)) {
                let placeholder = format!("{{{n}}}");
                if script_t.contains(&placeholder) {
                    continue;
                }
                let s = normalize(&dir.join(&script_t));
                if let Ok(st) = std::fs::read_to_string(&s) {
                    let word = |c: char| c.is_alphanumeric() || c == '_';
                    if !st.split(|c: char| !word(c)).any(|w| w == n) {
                        return Err(at(n, format!("parameter '{n}' is not used by the script '{}' (declare the script's parameters in `params` to allow it)", s.display())));
                    }
                }
            }
        }

        // The task list: cases x grid x seeds, the last varying fastest.
        let mut combos: Vec<Vec<(String, Value)>> = Vec::new();
        for c in &cases {
            let mut partial = vec![c.clone()];
            for (n, vals) in &grid {
                partial = partial
                    .iter()
                    .flat_map(|p| {
                        vals.iter()
                            .map(move |v| [p.clone(), vec![(n.clone(), v.clone())]].concat())
                    })
                    .collect();
            }
            combos.extend(partial);
        }
        if !seeds.is_empty() {
            combos = combos
                .iter()
                .flat_map(|p| {
                    seeds
                        .iter()
                        .map(move |s| [p.clone(), vec![("seed".to_string(), s.clone())]].concat())
                })
                .collect();
        }
        if combos.len() == 1 && combos[0].is_empty() {
            return Err(at(
                "",
                "the sweep has no parameter: give `grid`, `cases` or `seeds`".into(),
            ));
        }
        let mut tasks = Vec::with_capacity(combos.len());
        let mut seen = std::collections::BTreeMap::new();
        for (index, values) in combos.into_iter().enumerate() {
            let script_rel = fill(&script_t, &values, index)
                .map_err(|e| at("script", format!("script: {e}")))?;
            let script = normalize(&dir.join(&script_rel));
            if !script.is_file() {
                return Err(at(
                    "script",
                    format!(
                        "task {index}: the script '{}' does not exist",
                        script.display()
                    ),
                ));
            }
            let folder = match &folder_t {
                Some(t) => {
                    fill(t, &values, index).map_err(|e| at("folder", format!("folder: {e}")))?
                }
                None => default_folder(&values),
            };
            let dir_t = normalize(&out.join(&folder));
            if let Some(j) = seen.insert(dir_t.clone(), index) {
                return Err(at("folder", format!("tasks {j} and {index} would both write to '{}': make `folder` name every swept parameter", dir_t.display())));
            }
            // A task writes its results.json from Rhai: it may change files.
            let command = |script: &Path, out: &Path| {
                let mut args = vec!["run".to_string(), "--allow-files".to_string()];
                args.extend(extra_args.iter().cloned());
                args.push(script.to_string_lossy().into_owned());
                args.extend(["--threads".to_string(), "1".to_string()]);
                for (n, v) in values.iter().chain(fixed.iter()) {
                    args.push("--set".into());
                    args.push(format!("{n}={v}"));
                }
                args.push("--set".into());
                args.push(format!("out={}", out.display()));
                args
            };
            let args = command(&script, &dir_t);
            // The key names the task, not the permissions it runs with.
            let key = command(
                &normalize(Path::new(&script_rel)),
                &normalize(&Path::new(&out_t).join(&folder)),
            )
            .into_iter()
            .filter(|a| a != "--allow-files")
            .collect::<Vec<_>>()
            .join(" ");
            tasks.push(Task {
                index,
                values,
                script,
                dir: dir_t,
                args,
                key,
            });
        }
        Ok(Sweep {
            file: file.to_path_buf(),
            name: sweep_name,
            out,
            names,
            replicate,
            tasks,
            fields,
            report,
            sets: sets.to_vec(),
        })
    }

    /// The task list, one line per task: index, folder, command line.
    pub fn listing(&self) -> String {
        let w = self.tasks.len().saturating_sub(1).to_string().len();
        let mut s = format!(
            "{}: {} tasks, writing under {}\n",
            self.file.display(),
            self.tasks.len(),
            self.out.display()
        );
        for t in &self.tasks {
            let vals: Vec<String> = t.values.iter().map(|(n, v)| format!("{n}={v}")).collect();
            s += &format!("{:>w$}  {}  {}\n", t.index, vals.join(" "), t.dir.display());
        }
        s
    }
}

/// A task's state, from the markers in its folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Its run ended well and its results are complete (and were made by the same command).
    Done,
    /// Its last run failed.
    Failed,
    /// Never run, interrupted, or run with other arguments.
    Missing,
}

/// The marker's first line: the task's command, so results of a changed definition do not
/// pass for complete.
fn marker_key(t: &Task) -> String {
    t.key.clone()
}

/// A task's state from its folder.
pub fn state(t: &Task) -> State {
    let first = |f: &str| {
        std::fs::read_to_string(t.dir.join(f))
            .ok()
            .map(|s| s.lines().next().unwrap_or("").to_string())
    };
    if first(DONE).is_some_and(|k| k == marker_key(t)) && t.dir.join(RESULTS).is_file() {
        State::Done
    } else if first(FAILED).is_some_and(|k| k == marker_key(t)) {
        State::Failed
    } else {
        State::Missing
    }
}

/// Counts of done, failed and missing tasks, and the failed ones' log paths.
pub fn status(s: &Sweep) -> (usize, usize, usize, Vec<(usize, PathBuf)>) {
    let (mut d, mut f, mut m) = (0, 0, 0);
    let mut failed = Vec::new();
    for t in &s.tasks {
        match state(t) {
            State::Done => d += 1,
            State::Failed => {
                f += 1;
                failed.push((t.index, t.dir.join(LOG)));
            }
            State::Missing => m += 1,
        }
    }
    (d, f, m, failed)
}

/// A JSON string literal.
pub(crate) fn json_str(s: &str) -> String {
    let mut o = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => o += "\\\"",
            '\\' => o += "\\\\",
            '\n' => o += "\\n",
            '\r' => o += "\\r",
            '\t' => o += "\\t",
            c if (c as u32) < 0x20 => o += &format!("\\u{:04x}", c as u32),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// The usage of `ballast sweep`.
pub const USAGE: &str = "\
usage:
  ballast sweep list FILE [--set NAME=VALUE]...            the numbered task list
  ballast sweep run FILE [--workers N] [--retry-failed]    run the tasks here, N at a time (default: the cores)
  ballast sweep slurm FILE [--partition P] [--time T] [--max-running K] [--max-array-size M]
                     [--account A] [--sbatch-option OPT]... [--submit]
                                                          write (and submit) an sbatch job array
  ballast sweep task FILE [--task I] [--chunk C]           run one task (default: SLURM_ARRAY_TASK_ID)
  ballast sweep status FILE                                done / failed / missing (and the Slurm job's)
  ballast sweep merge FILE                                 merge results.json of every task: CSV and Markdown
Every subcommand takes --set NAME=VALUE, a variable of the definition.";

/// Options after `sweep SUB FILE`.
#[derive(Default)]
struct Args {
    file: Option<PathBuf>,
    sets: Vec<(String, String)>,
    flags: Vec<(String, Option<String>)>,
}

fn parse_args(args: &[String], valued: &[&str], bare: &[&str]) -> Result<Args, String> {
    let mut a = Args::default();
    let mut i = 0;
    while i < args.len() {
        let arg = &args[i];
        let (flag, inline) = match arg.split_once('=') {
            Some((f, v)) if f.starts_with("--") => (f.to_string(), Some(v.to_string())),
            _ => (arg.clone(), None),
        };
        if flag == "--set" || valued.contains(&flag.as_str()) {
            let v = match inline {
                Some(v) => v,
                None => {
                    i += 1;
                    args.get(i)
                        .cloned()
                        .ok_or_else(|| format!("{flag} needs a value"))?
                }
            };
            if flag == "--set" {
                let (n, val) = v
                    .split_once('=')
                    .ok_or_else(|| format!("--set: expected NAME=VALUE, got '{v}'"))?;
                if !is_identifier(n.trim()) {
                    return Err(format!("--set: '{}' is not a variable name", n.trim()));
                }
                a.sets.push((n.trim().to_string(), val.to_string()));
            } else {
                a.flags.push((flag, Some(v)));
            }
        } else if bare.contains(&flag.as_str()) && inline.is_none() {
            a.flags.push((flag, None));
        } else if flag.starts_with("--") {
            return Err(format!("unknown option '{flag}'"));
        } else if a.file.is_none() {
            a.file = Some(PathBuf::from(arg));
        } else {
            return Err(format!(
                "one sweep definition at a time (got '{}' and '{arg}')",
                a.file.as_ref().unwrap().display()
            ));
        }
        i += 1;
    }
    Ok(a)
}

impl Args {
    fn get(&self, f: &str) -> Option<&str> {
        self.flags
            .iter()
            .rev()
            .find(|(n, _)| n == f)
            .and_then(|(_, v)| v.as_deref())
    }
    fn has(&self, f: &str) -> bool {
        self.flags.iter().any(|(n, _)| n == f)
    }
    fn all(&self, f: &str) -> Vec<String> {
        self.flags
            .iter()
            .filter(|(n, _)| n == f)
            .filter_map(|(_, v)| v.clone())
            .collect()
    }
    fn number(&self, f: &str) -> Result<Option<usize>, String> {
        match self.get(f) {
            None => Ok(None),
            Some(v) => v
                .parse::<usize>()
                .map(Some)
                .map_err(|_| format!("{f}: expected a whole number, got '{v}'")),
        }
    }
}

/// `ballast sweep ...`: returns the exit code (0 done; 1 a task failed or was interrupted;
/// 2 a usage or definition error).
pub fn main(args: &[String]) -> i32 {
    let sub = args.first().map(String::as_str).unwrap_or("");
    let (valued, bare): (&[&str], &[&str]) = match sub {
        "list" | "status" | "merge" => (&[], &[]),
        "run" => (&["--workers"], &["--retry-failed"]),
        "task" => (&["--task", "--chunk"], &[]),
        "slurm" => (
            &[
                "--partition",
                "--time",
                "--max-running",
                "--max-array-size",
                "--account",
                "--sbatch-option",
                "--cpus-per-task",
            ],
            &["--submit"],
        ),
        _ => {
            eprintln!(
                "error: {}\n{USAGE}",
                if sub.is_empty() {
                    "`ballast sweep` needs a subcommand".to_string()
                } else {
                    format!("unknown sweep subcommand '{sub}'")
                }
            );
            return 2;
        }
    };
    let a = match parse_args(&args[1..], valued, bare) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}\n{USAGE}");
            return 2;
        }
    };
    // Option values are checked before the definition is read.
    for f in [
        "--workers",
        "--task",
        "--chunk",
        "--max-running",
        "--max-array-size",
        "--cpus-per-task",
    ] {
        if let Err(e) = a.number(f) {
            eprintln!("error: {e}\n{USAGE}");
            return 2;
        }
    }
    let Some(file) = a.file.clone() else {
        eprintln!("error: `ballast sweep {sub}` needs a sweep definition file\n{USAGE}");
        return 2;
    };
    let sweep = match Sweep::load(&file, &a.sets) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return 2;
        }
    };
    let usage = |e: String| {
        eprintln!("error: {e}\n{USAGE}");
        2
    };
    match sub {
        "list" => {
            print!("{}", sweep.listing());
            0
        }
        "status" => slurm::print_status(&sweep),
        "merge" => match merge(&sweep) {
            Ok(code) => code,
            Err(e) => {
                eprintln!("error: {e}");
                1
            }
        },
        "run" => {
            let workers = match a.number("--workers") {
                Ok(w) => w.unwrap_or_else(|| {
                    std::thread::available_parallelism()
                        .map(|n| n.get())
                        .unwrap_or(1)
                }),
                Err(e) => return usage(e),
            };
            if workers == 0 {
                return usage("--workers: at least 1".into());
            }
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            crate::cli::stop_on_ctrl_c(&stop);
            run_local(
                &sweep,
                &LocalOptions {
                    workers,
                    retry_failed: a.has("--retry-failed"),
                    stop,
                },
            )
        }
        "task" => {
            let (task, chunk) = match (a.number("--task"), a.number("--chunk")) {
                (Ok(t), Ok(c)) => (t, c.unwrap_or(1).max(1)),
                (Err(e), _) | (_, Err(e)) => return usage(e),
            };
            let range = match task {
                Some(i) => i..i.saturating_add(1),
                None => match std::env::var("SLURM_ARRAY_TASK_ID").ok().and_then(|v| v.trim().parse::<usize>().ok()) {
                    Some(e) => e.saturating_mul(chunk)..e.saturating_add(1).saturating_mul(chunk).min(sweep.tasks.len()),
                    None => return usage("`sweep task` needs --task I, or SLURM_ARRAY_TASK_ID (set by Slurm in a job array)".into()),
                },
            };
            if range.start >= sweep.tasks.len() {
                eprintln!(
                    "error: task {} is past the end of the list ({} tasks, 0 to {})",
                    range.start,
                    sweep.tasks.len(),
                    sweep.tasks.len() - 1
                );
                return 2;
            }
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            crate::cli::stop_on_ctrl_c(&stop);
            let mut code = 0;
            for i in range {
                let t = &sweep.tasks[i];
                if state(t) == State::Done {
                    // A resubmitted array does again only what is not done.
                    println!("task {i}: already done ({})", t.dir.display());
                    continue;
                }
                code = code.max(run_task(t, &stop));
            }
            code
        }
        "slurm" => {
            let o = SlurmOptions {
                partition: a.get("--partition").map(str::to_string),
                time: a.get("--time").map(str::to_string),
                account: a.get("--account").map(str::to_string),
                max_running: match a.number("--max-running") {
                    Ok(v) => v,
                    Err(e) => return usage(e),
                },
                max_array_size: match a.number("--max-array-size") {
                    Ok(v) => v,
                    Err(e) => return usage(e),
                },
                cpus_per_task: match a.number("--cpus-per-task") {
                    Ok(v) => v,
                    Err(e) => return usage(e),
                },
                extra: a.all("--sbatch-option"),
                submit: a.has("--submit"),
            };
            slurm::main(&sweep, &o)
        }
        _ => unreachable!("subcommands are matched above"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_back_as_the_same_kind() {
        for v in [
            Value::Float(3.0),
            Value::Float(1e-7),
            Value::Float(0.1),
            Value::Int(-4),
            Value::Bool(true),
        ] {
            let d = crate::script::parse_set_value(&v.to_string());
            assert_eq!(value_of(&d), Some(v.clone()), "{v}");
        }
    }

    #[test]
    fn folders_and_paths() {
        assert_eq!(
            normalize(Path::new("scripts/canon2003/../../out/x")),
            PathBuf::from("out/x")
        );
        assert_eq!(normalize(Path::new("../a/./b")), PathBuf::from("../a/b"));
        let v = vec![
            ("w".to_string(), Value::Float(3.0)),
            ("seed".to_string(), Value::Int(2)),
            ("c".to_string(), Value::Str("a b".into())),
        ];
        assert_eq!(default_folder(&v), "w=3.0,seed=2,c=a_b");
        assert_eq!(
            fill("W{w}/seed{seed}-{index}", &v, 7).unwrap(),
            "W3.0/seed2-7"
        );
        assert!(fill("{nope}", &v, 0)
            .unwrap_err()
            .contains("{nope} is not a parameter"));
    }
}
