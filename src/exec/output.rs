//! Output commands: `plot balls|history|fluid|reference`, `history add|export|list`,
//! `export vtk|hdf5`, `model save|restore`, and the per-step work of histories and periodic
//! exports ([`after_step`]). The drawing and file formats are in [`crate::plot`] and
//! [`crate::io`]; this module reads the command, checks it, and reports.

use super::spec::{at_least, command_at, At, BallSelection, OptionError};
use super::{registry_reals, registry_text, Cx, ExecResult, Model};
use crate::io::history::Quantity;
use crate::io::save::{self, SessionState, VtkSeriesState};
use crate::io::vtk::{self, Encoding};
use crate::io::IoError;
use crate::lang::{ArgValue, Command, Span};
use crate::plot::{self, BallsOptions, ChartOptions, ColorBy, View};
use crate::view::{self, server, HtmlSeries, HtmlSpec};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn io_err(cx: &Cx, span: Span, e: IoError) -> super::ExecError {
    cx.err(span, e.to_string())
}

fn file_arg<'a>(cmd: &'a Command, name: &str) -> (&'a str, Span) {
    let a = cmd.get(name).expect("required by the registry");
    (a.value.as_str().unwrap_or(""), a.value_span)
}

fn size_of(path: &Path) -> String {
    match std::fs::metadata(path) {
        Ok(m) if m.len() >= 1 << 20 => format!("{:.1} MB", m.len() as f64 / (1u64 << 20) as f64),
        Ok(m) => format!("{:.1} kB", m.len() as f64 / 1024.0),
        Err(_) => "?".into(),
    }
}

// ------------------------------------------------------------------------------ plot

/// The picture size of `size W [H]`, pixels (200 to 20000 each).
fn pixel_size(v: &[f64]) -> Result<(u32, Option<u32>), OptionError> {
    let ok = |x: f64| x.fract() == 0.0 && (200.0..=20000.0).contains(&x);
    if v.is_empty() || v.len() > 2 || !v.iter().all(|&x| ok(x)) {
        return Err(OptionError::new(
            "size",
            "`size` takes the width [and height] in pixels, 200 to 20000",
        ));
    }
    Ok((v[0] as u32, v.get(1).map(|&h| h as u32)))
}

/// `LO HI` with LO < HI.
fn interval(key: &'static str, v: &[f64], what: &str) -> Result<(f64, f64), OptionError> {
    if v.len() != 2 || v[0].partial_cmp(&v[1]) != Some(std::cmp::Ordering::Less) {
        return Err(OptionError::new(
            key,
            format!("`{key}` takes LO HI with LO < HI ({what})"),
        ));
    }
    Ok((v[0], v[1]))
}

fn view_of(w: &str) -> Result<View, OptionError> {
    View::parse(w).map_err(|e| OptionError::new("view", e.to_string()))
}

fn color_of(w: &str) -> Result<ColorBy, OptionError> {
    ColorBy::parse(w).map_err(|e| OptionError::new("color-by", e.to_string()))
}

/// The word of `given`, or the default the registry documents for `key` of `plot VERB`.
fn word_or<'a>(given: &'a Option<String>, verb: &str, key: &str) -> &'a str {
    given
        .as_deref()
        .unwrap_or_else(|| registry_text("plot", verb, key))
}

/// The numbers of `given`, or the default the registry documents for `key` of `plot VERB`.
fn reals_or(given: &Option<Vec<f64>>, verb: &str, key: &str) -> Vec<f64> {
    given
        .clone()
        .unwrap_or_else(|| registry_reals("plot", verb, key))
}

/// `plot balls` and Rhai `plot_balls`: the options as given, checked by
/// [`PlotBallsSpec::options`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlotBallsSpec {
    /// The picture file (`.png`, `.svg`).
    pub file: String,
    /// The field that colours the balls (`stress`, `velocity`, `displacement`, ...).
    pub color_by: Option<String>,
    /// Draw the contact forces.
    pub forces: bool,
    /// Draw the bonds.
    pub bonds: bool,
    /// Draw velocity arrows.
    pub velocity: bool,
    /// The projection (`xz`, `xy`, `yz`, ...).
    pub view: Option<String>,
    /// LO HI of the slice along the axis normal to the view, m.
    pub slice: Option<Vec<f64>>,
    /// LO HI of the colour scale, in the field's SI unit.
    pub limits: Option<Vec<f64>>,
    /// Width [and height], pixels.
    pub size: Option<Vec<f64>>,
    /// The title.
    pub title: Option<String>,
}

impl PlotBallsSpec {
    /// The drawing options, or the first refused option.
    pub fn options(&self) -> Result<BallsOptions, OptionError> {
        let mut o = BallsOptions {
            color_by: color_of(word_or(&self.color_by, "balls", "color-by"))?,
            view: view_of(word_or(&self.view, "balls", "view"))?,
            ..Default::default()
        };
        (o.width, o.height) = pixel_size(&reals_or(&self.size, "balls", "size"))?;
        o.forces = self.forces;
        o.bonds = self.bonds;
        o.velocity = self.velocity;
        if let Some(v) = &self.slice {
            o.slice = Some(interval(
                "slice",
                v,
                "m, along the axis normal to the view",
            )?);
        }
        if let Some(v) = &self.limits {
            o.range = Some(interval(
                "limits",
                v,
                "the colour scale, in the field's SI unit",
            )?);
        }
        o.title = self.title.clone();
        Ok(o)
    }
}

/// A word or string keyword's text.
fn word(cmd: &Command, name: &str) -> Option<String> {
    cmd.word(name).or(cmd.str(name)).map(str::to_string)
}

/// `plot balls [color-by F] [forces] [bonds] [velocity] [view V] [slice LO HI] [size W [H]]
/// [limits LO HI] [title T] file F`.
pub(super) fn plot_balls(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = PlotBallsSpec {
        file: file_arg(cmd, "file").0.to_string(),
        color_by: word(cmd, "color-by"),
        forces: cmd.has("forces"),
        bonds: cmd.has("bonds"),
        velocity: cmd.has("velocity"),
        view: word(cmd, "view"),
        slice: cmd.reals("slice"),
        limits: cmd.reals("limits"),
        size: cmd.reals("size"),
        title: cmd.str("title").map(str::to_string),
    };
    plot_balls_run(cx, &spec, &command_at(cmd))
}

/// Draw the picture `spec` describes and report it.
pub fn plot_balls_run(cx: &mut Cx, spec: &PlotBallsSpec, at: At) -> ExecResult {
    let mut o = spec.options().map_err(|e| cx.refused(at, e))?;
    if o.color_by == ColorBy::Displacement {
        o.reference = cx.model.borrow().output.reference.clone();
    }
    let path = PathBuf::from(&spec.file);
    let m = cx.model.borrow();
    let frame =
        plot::balls::plot_balls(&m.world, &o, &path).map_err(|e| io_err(cx, at("file"), e))?;
    drop(m);
    cx.print(format!(
        "plot: {} balls, {} contacts -> {} ({}x{} px)",
        frame.balls, frame.contacts, spec.file, frame.width, frame.height
    ));
    Ok(())
}

/// `plot reference`.
pub(super) fn plot_reference(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    plot_reference_run(cx)
}

/// `plot reference` and Rhai `plot_reference()`: the current positions become the reference
/// of `color-by displacement`.
pub fn plot_reference_run(cx: &mut Cx) -> ExecResult {
    let mut m = cx.model.borrow_mut();
    let r = crate::io::fields::reference_positions(&m.world);
    let n = r.len();
    m.output.reference = Some(r);
    drop(m);
    cx.print(format!("plot: reference positions of {n} balls recorded"));
    Ok(())
}

/// `plot history` and Rhai `plot_history`: a chart of histories.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlotHistorySpec {
    /// The picture file.
    pub file: String,
    /// The histories drawn (at least one).
    pub names: Vec<String>,
    /// Width [and height], pixels.
    pub size: Option<Vec<f64>>,
    /// The title.
    pub title: Option<String>,
    /// Steps, not time, along x.
    pub step: bool,
}

impl PlotHistorySpec {
    /// The chart options, or the first refused option.
    pub fn options(&self) -> Result<ChartOptions, OptionError> {
        if self.names.is_empty() {
            return Err(OptionError::new(
                "histories",
                "give at least one history name",
            ));
        }
        let mut o = ChartOptions::default();
        (o.width, o.height) = pixel_size(&reals_or(&self.size, "history", "size"))?;
        o.title = self.title.clone();
        o.x_time = !self.step;
        Ok(o)
    }
}

/// `plot history H... [size W [H]] [title T] [step] file F`.
pub(super) fn plot_history(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = PlotHistorySpec {
        file: file_arg(cmd, "file").0.to_string(),
        names: match cmd.get("histories").map(|a| &a.value) {
            Some(ArgValue::Strs(v)) => v.clone(),
            Some(ArgValue::Str(s)) => vec![s.clone()],
            _ => vec![],
        },
        size: cmd.reals("size"),
        title: cmd.str("title").map(str::to_string),
        step: cmd.has("step"),
    };
    plot_history_run(cx, &spec, &command_at(cmd))
}

/// Draw the chart `spec` describes and report it.
pub fn plot_history_run(cx: &mut Cx, spec: &PlotHistorySpec, at: At) -> ExecResult {
    let o = spec.options().map_err(|e| cx.refused(at, e))?;
    let refs: Vec<&str> = spec.names.iter().map(String::as_str).collect();
    let m = cx.model.borrow();
    let h = &m.output.histories;
    h.choose(&refs)
        .map_err(|e| io_err(cx, at("histories"), e))?;
    plot::chart::plot_history(h, &refs, &o, Path::new(&spec.file))
        .map_err(|e| io_err(cx, at("file"), e))?;
    drop(m);
    cx.print(format!("plot: history chart -> {}", spec.file));
    Ok(())
}

/// `plot fluid` and Rhai `plot_fluid`: a map of a fluid field.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlotFluidSpec {
    /// The picture file.
    pub file: String,
    /// `pressure` (Pa) or `porosity` (-); `None`: pressure.
    pub field: Option<String>,
    /// The projection.
    pub view: Option<String>,
    /// Width, pixels.
    pub size: Option<Vec<f64>>,
}

impl PlotFluidSpec {
    /// The drawing options, or the first refused option.
    pub fn options(&self) -> Result<plot::fluid::FluidOptions, OptionError> {
        Ok(plot::fluid::FluidOptions {
            view: view_of(word_or(&self.view, "fluid", "view"))?,
            width: pixel_size(&reals_or(&self.size, "fluid", "size"))?.0,
            field: plot::fluid::FluidField::parse(word_or(&self.field, "fluid", "field"))
                .map_err(|e| OptionError::new("field", e.to_string()))?,
            ..Default::default()
        })
    }
}

/// `plot fluid pressure|porosity [view V] [size W] file F`.
pub(super) fn plot_fluid(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = PlotFluidSpec {
        file: file_arg(cmd, "file").0.to_string(),
        field: word(cmd, "field"),
        view: word(cmd, "view"),
        size: cmd.reals("size"),
    };
    plot_fluid_run(cx, &spec, &command_at(cmd))
}

/// Draw the map `spec` describes and report it.
pub fn plot_fluid_run(cx: &mut Cx, spec: &PlotFluidSpec, at: At) -> ExecResult {
    let o = spec.options().map_err(|e| cx.refused(at, e))?;
    let m = cx.model.borrow();
    plot::fluid::plot_fluid(&m.world, &o, Path::new(&spec.file))
        .map_err(|e| io_err(cx, at("file"), e))?;
    drop(m);
    cx.print(format!(
        "plot: fluid {} map -> {}",
        word_or(&spec.field, "fluid", "field"),
        spec.file
    ));
    Ok(())
}

// ------------------------------------------------------------------------------ history

/// `history add` and Rhai `history`: record a quantity every few steps.
#[derive(Clone, Debug, PartialEq)]
pub struct HistorySpec {
    /// The history's name.
    pub name: String,
    /// The quantity (`time`, `ball.pos.z`, `wall.stress`, ... or a Rhai function's name).
    pub quantity: String,
    /// The ball of a `ball.*` quantity (its id).
    pub id: Option<i64>,
    /// The wall or measurement region of a `wall.*` or `measure.*` quantity.
    pub object: Option<String>,
    /// Steps between samples (>= 1).
    pub every: i64,
}

impl HistorySpec {
    /// The history `name` of a quantity phrase as written after `history add name H`:
    /// `QUANTITY [id N | name W]` (`ball.pos.z id 3`, `wall.stress name top`).
    pub fn from_phrase(name: &str, phrase: &str, every: i64) -> Result<HistorySpec, OptionError> {
        let mut words = phrase.split_whitespace();
        let mut spec = HistorySpec {
            name: name.to_string(),
            quantity: words.next().unwrap_or("").to_string(),
            id: None,
            object: None,
            every,
        };
        while let Some(k) = words.next() {
            let v = words.next();
            match (k.to_ascii_lowercase().as_str(), v) {
                ("id", Some(v)) => {
                    spec.id = Some(v.parse().map_err(|_| {
                        OptionError::new("id", format!("`id` must be an integer, got '{v}'"))
                    })?)
                }
                ("name", Some(v)) => {
                    spec.object = Some(v.trim_matches(|c| c == '"' || c == '\'').to_string())
                }
                _ => {
                    return Err(OptionError::new(
                        "quantity",
                        format!(
                        "history quantity '{phrase}': after the quantity come `id N` or `name W`"
                    ),
                    ))
                }
            }
        }
        Ok(spec)
    }
}

/// `history add name H QUANTITY [id N | name W] [every N]`.
pub(super) fn history_add(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let qa = cmd.get("quantity").expect("required");
    let spec = HistorySpec {
        name: cmd.str("name").unwrap_or("").to_string(),
        quantity: qa.value.as_str().unwrap_or("").to_string(),
        id: qa.get("id").map(|a| a.value.as_int().unwrap_or(-1)),
        object: qa
            .get("name")
            .and_then(|a| a.value.as_str())
            .map(str::to_string),
        every: cmd
            .get("every")
            .map_or(10, |a| a.value.as_int().unwrap_or(0)),
    };
    let at = |key: &str| match key {
        "id" => qa.get("id").map_or(qa.value_span, |a| a.value_span),
        "quantity" => qa.value_span,
        k => command_at(cmd)(k),
    };
    history_add_run(cx, &spec, &at)
}

/// Add the history `spec` describes (a Rhai function quantity is called once now, to check
/// it returns a number).
pub fn history_add_run(cx: &mut Cx, spec: &HistorySpec, at: At) -> ExecResult {
    let id = match spec.id {
        Some(v) if !(0..=u32::MAX as i64).contains(&v) => {
            return Err(cx.err(at("id"), format!("ball id must be >= 0, got {v}")))
        }
        v => v.map(|v| v as u32),
    };
    let every = at_least("every", spec.every, 1).map_err(|e| cx.refused(at, e))?;
    let text = &spec.quantity;
    let q = Quantity::parse(text, id, spec.object.as_deref())
        .map_err(|e| io_err(cx, at("quantity"), e))?;
    let mut script_value = None;
    if let Quantity::Script(f) = &q {
        match cx.host.call_number(f) {
            Ok(v) => script_value = Some(v),
            Err(e) => {
                return Err(cx.err(
                    at("quantity"),
                    format!(
                        "history quantity '{text}' is not a built-in quantity, and calling it as a Rhai function failed: {e} \
                         (see `help history add` for the quantities)"
                    ),
                ))
            }
        }
    }
    let mut m = cx.model.borrow_mut();
    let Model { world, output, .. } = &mut *m;
    let r = output
        .histories
        .add(&spec.name, q, every, world, &mut |_| script_value.map(Ok));
    drop(m);
    r.map_err(|e| io_err(cx, at("name"), e))?;
    Ok(())
}

/// `history export FILE` (CSV).
pub(super) fn history_export(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let (file, span) = file_arg(cmd, "file");
    let m = cx.model.borrow();
    if m.output.histories.list.is_empty() {
        return Err(cx.err(
            cmd.span,
            "there are no histories to export (`history add` records one)",
        ));
    }
    m.output
        .histories
        .export_csv(Path::new(file), &[])
        .map_err(|e| io_err(cx, span, e))?;
    let n = m.output.histories.list.len();
    drop(m);
    cx.print(format!("history: {n} series -> {file}"));
    Ok(())
}

/// `history list`.
pub(super) fn history_list(_cmd: &Command, cx: &mut Cx) -> ExecResult {
    let s = cx.model.borrow().output.histories.list_text();
    cx.print(s.trim_end());
    Ok(())
}

// ------------------------------------------------------------------------------ export

/// `export vtk` and Rhai `export_vtk`: ParaView files of the balls and walls.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VtkSpec {
    /// The file prefix (`PREFIX.pvd`, `PREFIX_balls_N.vtu`, ...).
    pub prefix: String,
    /// Also write every this many steps while cycling (0: now only).
    pub every: i64,
    /// ASCII rather than base64 data.
    pub ascii: bool,
}

/// `export vtk PREFIX [every N] [ascii]`: write now; with `every N > 0` also every N steps.
pub(super) fn export_vtk(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = VtkSpec {
        prefix: file_arg(cmd, "prefix").0.to_string(),
        every: cmd
            .get("every")
            .map_or(0, |a| a.value.as_int().unwrap_or(-1)),
        ascii: cmd.has("ascii"),
    };
    export_vtk_run(cx, &spec, &command_at(cmd))
}

/// Write the files `spec` describes (and keep the series when `every > 0`).
pub fn export_vtk_run(cx: &mut Cx, spec: &VtkSpec, at: At) -> ExecResult {
    let prefix = spec.prefix.as_str();
    if prefix.is_empty() {
        return Err(cx.err(at("prefix"), "empty file prefix"));
    }
    let every = at_least("every", spec.every, 0).map_err(|e| cx.refused(at, e))?;
    let ascii = spec.ascii;
    let mut m = cx.model.borrow_mut();
    let Model { world, output, .. } = &mut *m;
    let k = match output.vtk.iter().position(|s| s.prefix == prefix) {
        Some(k) => k,
        None => {
            output.vtk.push(VtkSeriesState {
                prefix: prefix.to_string(),
                every,
                written: vec![],
                ascii,
            });
            output.vtk.len() - 1
        }
    };
    output.vtk[k].every = every;
    output.vtk[k].ascii = ascii;
    let enc = if ascii {
        Encoding::Ascii
    } else {
        Encoding::Base64
    };
    let files = vtk::export(world, &mut output.vtk[k], enc);
    drop(m);
    let files = files.map_err(|e| io_err(cx, at("prefix"), e))?;
    let every_text = if every > 0 {
        format!(", then every {every} steps")
    } else {
        String::new()
    };
    cx.print(format!(
        "export: {} files ({}){every_text}",
        files.len(),
        prefix.to_string() + ".pvd"
    ));
    Ok(())
}

/// `export hdf5` and Rhai `export_hdf5`: an HDF5 snapshot of the balls.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Hdf5Spec {
    /// The file.
    pub file: String,
    /// Add a snapshot to the file rather than replace it.
    pub append: bool,
    /// Also append every this many steps while cycling (0: now only).
    pub every: i64,
}

/// `export hdf5 FILE [append] [every N]`.
pub(super) fn export_hdf5(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let spec = Hdf5Spec {
        file: file_arg(cmd, "file").0.to_string(),
        append: cmd.has("append"),
        every: cmd
            .get("every")
            .map_or(0, |a| a.value.as_int().unwrap_or(-1)),
    };
    export_hdf5_run(cx, &spec, &command_at(cmd))
}

/// Write the snapshot `spec` describes (and keep appending when `every > 0`).
pub fn export_hdf5_run(cx: &mut Cx, spec: &Hdf5Spec, at: At) -> ExecResult {
    let file = spec.file.as_str();
    let every = at_least("every", spec.every, 0).map_err(|e| cx.refused(at, e))?;
    #[cfg(feature = "hdf5")]
    {
        let append = spec.append || every > 0;
        let mut m = cx.model.borrow_mut();
        let Model { world, output, .. } = &mut *m;
        let r = crate::io::hdf5::export(world, Path::new(file), append);
        if r.is_ok() && every > 0 {
            output.hdf5.retain(|(f, _)| f != file);
            output.hdf5.push((file.to_string(), every));
        }
        drop(m);
        let n = r.map_err(|e| io_err(cx, at("file"), e))?;
        cx.print(format!("export: HDF5 snapshot {n} -> {file}"));
        Ok(())
    }
    #[cfg(not(feature = "hdf5"))]
    {
        let _ = every;
        Err(cx.err(
            at("file"),
            format!("cannot write '{file}': this ballast was built without HDF5 (build with `cargo build --features hdf5`, which needs libhdf5)"),
        ))
    }
}

/// The spec of `export html FILE` with every option at the registry's default.
pub fn html_spec(file: impl Into<PathBuf>) -> HtmlSpec {
    let mut spec = HtmlSpec::new(file);
    spec.color_by = ColorBy::parse(registry_text("export", "html", "color-by"))
        .expect("export html's default field is a field");
    spec
}

/// `export html FILE [color-by F] [forces] [walls] [series] [every N] [range ...]`.
pub(super) fn export_html(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let mut spec = html_spec(file_arg(cmd, "file").0);
    if let Some(a) = cmd.get("color-by") {
        let w = a.value.as_word().or(a.value.as_str()).unwrap_or("");
        spec.color_by = ColorBy::parse(w).map_err(|e| io_err(cx, a.value_span, e))?;
    }
    spec.forces = cmd.has("forces");
    spec.walls = cmd.has("walls");
    spec.series = cmd.has("series");
    spec.every = super::int_at_least(cmd, "every", 0, cx)?;
    let at = |key: &str| match key {
        "balls" => cmd.span,
        k => command_at(cmd)(k),
    };
    export_html_run(cx, spec, &BallSelection::of(cmd), &at)
}

/// Write the page `spec` describes, of the balls `balls` selects (chosen now), and, with
/// `every > 0`, keep writing it while cycling (a `series` gains a frame each time; otherwise
/// the file shows the latest state). Exporting to a file again replaces its spec; a `series`
/// exported again keeps its frames and adds one. A refusal leaves the model's exports as
/// they were.
pub fn export_html_run(
    cx: &mut Cx,
    mut spec: HtmlSpec,
    balls: &BallSelection,
    at: At,
) -> ExecResult {
    let span = at("file");
    if *balls != BallSelection::All {
        let m = cx.model.borrow();
        let sel = balls.indices(&m.world, cx, at)?;
        spec.ids = Some(sel.iter().map(|&i| m.world.balls().id[i]).collect());
    }
    let file = spec.file.display().to_string();
    let ext = spec
        .file
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("html" | "htm")) {
        return Err(cx.err(
            span,
            format!("'{file}': an HTML view is written to a .html file"),
        ));
    }
    let mut m = cx.model.borrow_mut();
    let Model {
        world,
        output,
        html,
        ..
    } = &mut *m;
    let k = html.iter().position(|s| s.spec.file == spec.file);
    let frames = match k {
        Some(k) if spec.series && html[k].spec.series => html[k].frames.clone(),
        _ => Vec::new(),
    };
    let mut series = HtmlSeries { spec, frames };
    let size = view::add_frame(world, &mut series, output.reference.as_deref())
        .map_err(|e| io_err(cx, span, e))?;
    let (n, frames, every) = (series.frames.len(), world.balls().len(), series.spec.every);
    let n_balls = series.spec.ids.as_ref().map_or(frames, Vec::len);
    let keep = series.spec.series || every > 0;
    match (k, keep) {
        (Some(k), true) => html[k] = series,
        (Some(k), false) => {
            html.remove(k);
        }
        (None, true) => html.push(series),
        (None, false) => {}
    }
    drop(m);
    let every_text = if every > 0 {
        format!(", then every {every} steps")
    } else {
        String::new()
    };
    let size = if size >= 1 << 20 {
        format!("{:.1} MB", size as f64 / (1u64 << 20) as f64)
    } else {
        format!("{:.1} kB", size as f64 / 1024.0)
    };
    cx.print(format!(
        "export: {n_balls} balls, {n} frame{} -> {file} ({size}){every_text}",
        if n == 1 { "" } else { "s" }
    ));
    Ok(())
}

/// `view start [port P] [every N] [interval T] [color-by F] [forces]`.
pub(super) fn view_start(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let mut o = server::LiveOptions {
        port: super::registry_default(cmd, &["port"], cx)? as u16,
        interval: super::registry_default(cmd, &["interval"], cx)?,
        ..Default::default()
    };
    o.spec.color_by = ColorBy::parse(registry_text("view", "start", "color-by"))
        .expect("view start's default field is a field");
    if let Some(a) = cmd.get("port") {
        let v = a.value.as_int().unwrap_or(-1);
        if !(0..=65535).contains(&v) {
            return Err(cx.err(
                a.value_span,
                format!("`port` is a TCP port, 0 to 65535 (0: any free port), got {v}"),
            ));
        }
        o.port = v as u16;
    }
    o.every = super::int_at_least(cmd, "every", 1, cx)?;
    if let Some(a) = cmd.get("interval") {
        let v = a.value.as_real().unwrap_or(-1.0);
        if !(v.is_finite() && v >= 0.0) {
            return Err(cx.err(
                a.value_span,
                format!("`interval` is the least time between snapshots, s, >= 0; got {v}"),
            ));
        }
        o.interval = v;
    }
    if let Some(a) = cmd.get("color-by") {
        let w = a.value.as_word().or(a.value.as_str()).unwrap_or("");
        o.spec.color_by = ColorBy::parse(w).map_err(|e| io_err(cx, a.value_span, e))?;
    }
    o.spec.forces = cmd.has("forces");
    o.spec.walls = true;
    let Some(probe) = cx.host.interrupt_probe() else {
        return Err(cx.err(
            cmd.span,
            "this session cannot be interrupted, so the live view's stop button could not work",
        ));
    };
    let url = start_live(cx.model, o, probe.flag).map_err(|e| cx.err(cmd.span, e.to_string()))?;
    cx.print(format!(
        "view: {url} (127.0.0.1 only; from another machine: ssh -L PORT:127.0.0.1:PORT this-host)"
    ));
    Ok(())
}

/// `view stop`.
pub(super) fn view_stop(cmd: &Command, cx: &mut Cx) -> ExecResult {
    let live = cx.model.borrow_mut().live.take();
    match live {
        Some(l) => {
            let (url, stats) = (l.url(), l.stats());
            drop(l);
            cx.print(format!("view: stopped serving {url}\nview cost: {stats}"));
            Ok(())
        }
        None => Err(cx.err(
            cmd.span,
            "no live view is running (`view start` starts one)",
        )),
    }
}

/// Start the live view of `model` (replacing a running one) and offer its first snapshot;
/// its stop button sets `interrupt`. Returns the page's address.
pub fn start_live(
    model: &RefCell<Model>,
    opts: server::LiveOptions,
    interrupt: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<String, server::LiveError> {
    {
        let m = model.borrow();
        if opts.spec.color_by == ColorBy::Displacement && m.output.reference.is_none() {
            return Err(server::LiveError::NoReference);
        }
    }
    // The old server goes first, so that its port is free again.
    let old = model.borrow_mut().live.take();
    drop(old);
    let live = server::Live::start(opts, interrupt)?;
    let url = live.url();
    model.borrow_mut().live = Some(std::sync::Arc::new(live));
    live_tick(model, true, false);
    Ok(url)
}

/// Offer the live view a snapshot when one is due (`force`: now); `running` says a cycle is
/// under way. Never waits for the server. Costs one branch without a live view.
pub fn live_tick(model: &RefCell<Model>, force: bool, running: bool) {
    let m = model.borrow();
    if let Some(live) = &m.live {
        let r = m.output.reference.as_deref();
        live.tick(&m.world, &m.output.histories, r, force, running);
    }
}

// ------------------------------------------------------------------------------ save/restore

fn is_h5(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref(),
        Some("h5" | "hdf5")
    )
}

/// `model save FILE`: the world, histories, exports, Rhai globals, functions and callbacks.
pub(super) fn model_save(cmd: &Command, cx: &mut Cx) -> ExecResult {
    model_save_run(cx, file_arg(cmd, "file").0, &command_at(cmd))
}

/// Save the session to `file` (Rhai `save`): `.h5`/`.hdf5` as HDF5, else ballast's format.
pub fn model_save_run(cx: &mut Cx, file: &str, at: At) -> ExecResult {
    let span = at("file");
    let path = PathBuf::from(file);
    let (host, warnings) = cx.host.save_state().map_err(|e| cx.host_error(span, e))?;
    let m = cx.model.borrow();
    let session = SessionState {
        output: m.output.clone(),
        host,
        extra: vec![],
    };
    let r = if is_h5(&path) {
        save_h5(&path, &m.world, &session)
    } else {
        save::save(&path, &m.world, &session)
    };
    let (step, time) = (m.world.step_count(), m.world.time());
    drop(m);
    r.map_err(|e| io_err(cx, span, e))?;
    for w in warnings {
        cx.print(format!("note: {w}"));
    }
    cx.print(format!(
        "saved step {step}, t = {time:.6e} s -> {file} ({})",
        size_of(&path)
    ));
    Ok(())
}

#[cfg(feature = "hdf5")]
fn save_h5(path: &Path, w: &crate::core::World, s: &SessionState) -> Result<(), IoError> {
    crate::io::hdf5::save(path, w, s)
}
#[cfg(not(feature = "hdf5"))]
fn save_h5(path: &Path, _w: &crate::core::World, _s: &SessionState) -> Result<(), IoError> {
    Err(IoError::Invalid(format!(
        "{}: .h5 saves need HDF5 (build with `--features hdf5`); use another extension for the default format",
        path.display()
    )))
}

fn load_any(path: &Path) -> Result<save::SaveFile, IoError> {
    if is_h5(path) {
        #[cfg(feature = "hdf5")]
        return crate::io::hdf5::load(path);
        #[cfg(not(feature = "hdf5"))]
        return Err(IoError::Invalid(format!(
            "{}: .h5 saves need HDF5 (build with `--features hdf5`)",
            path.display()
        )));
    }
    save::load(path)
}

/// `model restore FILE`.
pub(super) fn model_restore(cmd: &Command, cx: &mut Cx) -> ExecResult {
    model_restore_run(cx, file_arg(cmd, "file").0, &command_at(cmd))
}

/// Restore the session saved in `file` (Rhai `restore`): all or nothing: a file that cannot
/// be read leaves the model, the histories and the Rhai state as they were.
pub fn model_restore_run(cx: &mut Cx, file: &str, at: At) -> ExecResult {
    let span = at("file");
    let path = PathBuf::from(file);
    let f = load_any(&path).map_err(|e| io_err(cx, span, e))?;
    cx.host.restore_state(&f.session.host).map_err(|e| {
        cx.err(
            span,
            format!("{file}: damaged save: the Rhai state cannot be restored: {e}"),
        )
    })?;
    let mut m = cx.model.borrow_mut();
    let threads = m.world.threads();
    let mut world = f.world;
    if threads > 0 {
        let _ = world.set_threads(threads);
    }
    let (step, time, n) = (world.step_count(), world.time(), world.balls().len());
    m.world = world;
    m.output = f.session.output;
    drop(m);
    cx.print(format!(
        "restored step {step}, t = {time:.6e} s, {n} balls <- {file} (written by ballast {})",
        f.ballast_version
    ));
    Ok(())
}

// ------------------------------------------------------------------------------ per step

/// Steps after step `step` with no history, VTK, HDF5 or HTML output due (`u64::MAX`: none
/// ever).
pub fn quiet_steps(m: &Model, step: u64) -> u64 {
    let o = &m.output;
    let everies = o.histories.list.iter().map(|h| h.every);
    let html = m.html.iter().map(|s| s.spec.every);
    let series = o
        .vtk
        .iter()
        .map(|s| s.every)
        .chain(o.hdf5.iter().map(|(_, e)| *e))
        .chain(html)
        .filter(|&e| e > 0);
    everies
        .chain(series)
        .map(|e| super::quiet_until_multiple(step, e))
        .min()
        .unwrap_or(u64::MAX)
}

/// After each step of `cycle`/`solve` (after the callbacks): sample the histories due, write
/// the periodic exports due. Rhai history functions are called first, with the model not
/// borrowed.
pub fn after_step(cx: &mut Cx, span: Span) -> ExecResult {
    let scripts = {
        let m = cx.model.borrow();
        let step = m.world.step_count();
        let o = &m.output;
        let due = o.histories.due(step)
            || o.vtk
                .iter()
                .any(|s| s.every > 0 && step.is_multiple_of(s.every))
            || o.hdf5
                .iter()
                .any(|(_, e)| *e > 0 && step.is_multiple_of(*e))
            || m.html
                .iter()
                .any(|s| s.spec.every > 0 && step.is_multiple_of(s.spec.every));
        if !due {
            return Ok(());
        }
        o.histories.scripts_due(step)
    };
    let mut vals: HashMap<String, f64> = HashMap::new();
    for f in scripts {
        let v = cx
            .host
            .call_number(&f)
            .map_err(|e| cx.err(span, format!("history function {f}(): {e}")))?;
        vals.insert(f, v);
    }
    let mut m = cx.model.borrow_mut();
    let Model {
        world,
        output,
        html,
        ..
    } = &mut *m;
    let step = world.step_count();
    let r = output.histories.sample(world, &mut |q| match q {
        Quantity::Script(f) => vals.get(f).map(|v| Ok(*v)),
        _ => None,
    });
    let mut r = r.map(|_| ());
    for s in output.vtk.iter_mut() {
        if r.is_ok() && s.every > 0 && step % s.every == 0 {
            let enc = if s.ascii {
                Encoding::Ascii
            } else {
                Encoding::Base64
            };
            r = vtk::export(world, s, enc).map(|_| ());
        }
    }
    for s in html.iter_mut() {
        if r.is_ok() && s.spec.every > 0 && step % s.spec.every == 0 {
            r = view::add_frame(world, s, output.reference.as_deref()).map(|_| ());
        }
    }
    #[cfg(feature = "hdf5")]
    for (f, e) in output.hdf5.iter() {
        if r.is_ok() && *e > 0 && step % e == 0 {
            r = crate::io::hdf5::export(world, Path::new(f), true).map(|_| ());
        }
    }
    drop(m);
    r.map_err(|e| io_err(cx, span, e))
}
