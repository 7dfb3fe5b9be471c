//! The model in a web browser: `export html` writes one self-contained page (code and data
//! inside, no network), and the live view ([`server`]) serves the same page on the loopback
//! interface while the model cycles.
//!
//! The page draws with plain WebGL2 (sphere impostors, one quad a ball, and lines): a few
//! hundred lines of JavaScript kept in this directory and embedded in the binary, instead of a
//! 600 kB vendored library. Ball arrays travel as little-endian binary (Float32, Uint32, Uint8) in
//! base64, so 100,000 balls are about 4 MB of page and decode in milliseconds.
//!
//! Colours, the colour bar's ticks and its unit prefix are computed here with the picture
//! code's colour maps and number formatting ([`crate::plot::colormap`]), so a page and a
//! `plot balls` picture of the same state agree.

pub mod server;

use crate::core::world::Other;
use crate::core::Real;
use crate::core::World;
use crate::io::fields::{scene_box, wall_outline};
use crate::io::vtk::base64_into;
use crate::io::{IoError, IoResult};
use crate::lang::fields::FieldDef;
use crate::plot::balls::{field_scale, field_with, group_legend};
use crate::plot::colormap::{format_ticks, si_prefix, ticks, Colormap, Rgba};
use crate::plot::{BallsOptions, ColorBy};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

const PAGE: &str = include_str!("page.html");
const SCRIPT: &str = include_str!("page.js");

/// What a page shows: the typed form of `export html` (and of Rhai's `export_html`).
#[derive(Clone, Debug)]
pub struct HtmlSpec {
    /// Output file (`.html`).
    pub file: PathBuf,
    /// Field colouring the balls.
    pub color_by: ColorBy,
    /// Draw contact force chains.
    pub forces: bool,
    /// Draw walls (and the domain outline).
    pub walls: bool,
    /// Keep every frame written by this export (a time slider), not only the last.
    pub series: bool,
    /// Also write a frame every N steps while cycling (0: once, now).
    pub every: u64,
    /// Ids of the balls shown (`None`: all balls), chosen when the export starts.
    pub ids: Option<Vec<u32>>,
}

impl HtmlSpec {
    /// A spec of `file` with the defaults of `export html FILE`.
    pub fn new(file: impl Into<PathBuf>) -> HtmlSpec {
        HtmlSpec {
            file: file.into(),
            color_by: ColorBy::Stress,
            forces: false,
            walls: false,
            series: false,
            every: 0,
            ids: None,
        }
    }
}

/// A periodic `export html`: its spec and the frames written so far (JSON).
#[derive(Clone, Debug)]
pub struct HtmlSeries {
    /// What it writes.
    pub spec: HtmlSpec,
    /// Encoded frames, oldest first (one when not a series).
    pub frames: Vec<String>,
}

/// A colour bar: field name, prefixed unit, limits and ticks in that unit, colour stops.
#[derive(Clone, Debug, PartialEq)]
pub struct Bar {
    /// What the field is.
    pub name: String,
    /// Unit with SI prefix (`kPa`), as the values below are scaled.
    pub unit: String,
    /// The field's SI unit (`Pa`), as the frame's per-ball values are.
    pub si: String,
    /// Low end, in `unit`.
    pub lo: f64,
    /// High end, in `unit`.
    pub hi: f64,
    /// Tick values (in `unit`) and labels.
    pub ticks: Vec<(f64, String)>,
    /// Colours from the low end to the high end.
    pub stops: Vec<Rgba>,
}

/// One state of the model as the page draws it (single precision is plenty for drawing).
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Step number.
    pub step: u64,
    /// Model time, s.
    pub time: f64,
    /// Ball ids.
    pub ids: Vec<u32>,
    /// Centres, m (x, y, z per ball).
    pub pos: Vec<f32>,
    /// Radii, m.
    pub radius: Vec<f32>,
    /// Velocities, m/s.
    pub vel: Vec<f32>,
    /// Resultant forces of the last step, N.
    pub force: Vec<f32>,
    /// The colouring field's value per ball, in the field's SI unit (empty for group/none).
    pub value: Vec<f32>,
    /// sRGB colour per ball (r, g, b).
    pub color: Vec<u8>,
    /// Colour bar (`None` for group and uniform colouring).
    pub bar: Option<Bar>,
    /// Group legend: name and colour.
    pub legend: Vec<(String, Rgba)>,
    /// Ball-ball contacts in compression: pairs of indices into this frame's balls.
    pub chains: Vec<u32>,
    /// Normal force of each chain, N.
    pub chain_force: Vec<f32>,
    /// Wall outlines, m (closed polygons).
    pub walls: Vec<Vec<[f32; 3]>>,
    /// The box drawn (bounded domain) or fitted (the balls' extent), m: lo, hi.
    pub scene: Option<([f32; 3], [f32; 3])>,
    /// The domain is bounded (draw the box).
    pub domain: bool,
}

/// Number of colour stops of a bar (linear between them, as the pictures' bar).
const STOPS: usize = 16;

/// The colour bar of `scale` for a field `name` in SI `unit`, with the picture's ticks.
pub fn bar(scale: &crate::plot::colormap::Scale, name: &str, unit: &str) -> Bar {
    let (f, u) = si_prefix(scale.lo.abs().max(scale.hi.abs()), unit);
    let tv = ticks(scale.lo / f, scale.hi / f, 5);
    let labels = format_ticks(&tv);
    Bar {
        name: name.to_string(),
        unit: u,
        si: unit.to_string(),
        lo: scale.lo / f,
        hi: scale.hi / f,
        ticks: tv.into_iter().zip(labels).collect(),
        stops: (0..STOPS)
            .map(|k| scale.map.at(k as f64 / (STOPS - 1) as f64))
            .collect(),
    }
}

/// Colour of balls when nothing colours them (as `plot balls color-by none`).
const UNIFORM: Rgba = Rgba(200, 200, 200, 255);

/// A frame copied from the model, its colours still to be computed from the field's values
/// (the live view's stepping thread copies, its server thread colours and encodes).
#[derive(Clone, Debug)]
pub struct RawFrame {
    /// The frame, without `value`, `color` and `bar` when a field colours it.
    frame: Frame,
    /// The colouring field's values of the frame's balls (in its SI unit), and the field.
    field: Option<(Vec<Real>, &'static FieldDef)>,
}

impl RawFrame {
    /// Step number of the state.
    pub fn step(&self) -> u64 {
        self.frame.step
    }

    /// The frame with its colours, colour bar and values.
    pub fn finish(self) -> Frame {
        let mut f = self.frame;
        if let Some((values, def)) = self.field {
            let scale = field_scale(def, values.iter().copied(), None);
            f.color.reserve(3 * values.len());
            f.value.reserve(values.len());
            for &v in &values {
                let c = scale.color(v);
                f.color.extend([c.0, c.1, c.2]);
                f.value.push(v as f32);
            }
            f.bar = Some(bar(&scale, def.name, def.unit));
        }
        f
    }
}

impl Frame {
    /// The state of `world` as `spec` shows it; `reference` is the displacement reference
    /// (`plot reference`), needed for `color-by displacement`.
    pub fn capture(
        world: &World,
        spec: &HtmlSpec,
        reference: Option<&[(u32, [f64; 3])]>,
    ) -> IoResult<Frame> {
        Ok(Frame::copy(world, spec, reference)?.finish())
    }

    /// What [`Frame::capture`] reads from the model, the colours left to [`RawFrame::finish`].
    pub fn copy(
        world: &World,
        spec: &HtmlSpec,
        reference: Option<&[(u32, [f64; 3])]>,
    ) -> IoResult<RawFrame> {
        let b = world.balls();
        let sel: Vec<usize> = match &spec.ids {
            None => (0..b.len()).collect(),
            Some(ids) => {
                let mut v: Vec<usize> = ids.iter().filter_map(|&id| b.index(id)).collect();
                v.sort_unstable();
                v
            }
        };
        let opts = BallsOptions {
            color_by: spec.color_by,
            reference: reference.map(<[_]>::to_vec),
            ..BallsOptions::default()
        };
        // One list of contacts for the stress field and the force chains.
        let contacts = (spec.color_by == ColorBy::Stress || spec.forces).then(|| world.contacts());
        let fld = field_with(world, &opts, contacts.as_deref())?;
        let mut f = Frame {
            step: world.step_count(),
            time: world.time(),
            domain: world.domain().bounded,
            ..Frame::default()
        };
        let v3 = |v: &crate::core::Vec3| [v.x as f32, v.y as f32, v.z as f32];
        let n = sel.len();
        f.ids.reserve(n);
        f.pos.reserve(3 * n);
        f.radius.reserve(n);
        f.vel.reserve(3 * n);
        f.force.reserve(3 * n);
        for &i in &sel {
            f.ids.push(b.id[i]);
            f.pos.extend(v3(&b.pos[i]));
            f.radius.push(b.radius[i] as f32);
            f.vel.extend(v3(&b.vel[i]));
            f.force.extend(v3(&b.force[i]));
        }
        let field = match fld {
            Some(fd) => Some((sel.iter().map(|&i| fd.values[i]).collect(), fd.def)),
            None => {
                let mut present = Vec::new();
                for &i in &sel {
                    let c = if spec.color_by == ColorBy::Group {
                        present.push(b.group[i]);
                        Colormap::category(b.group[i] as usize)
                    } else {
                        UNIFORM
                    };
                    f.color.extend([c.0, c.1, c.2]);
                }
                f.legend = group_legend(world, present.into_iter());
                None
            }
        };
        if let Some(contacts) = contacts.as_deref().filter(|_| spec.forces) {
            // Frame index of each dense index (u32::MAX: not shown).
            let mut at = vec![u32::MAX; b.len()];
            for (k, &i) in sel.iter().enumerate() {
                at[i] = k as u32;
            }
            for c in contacts {
                if let Other::Ball(j) = c.other {
                    let (p, q) = (at[c.ball1], at[j]);
                    if p != u32::MAX && q != u32::MAX && c.force_normal > 0.0 {
                        f.chains.extend([p, q]);
                        f.chain_force.push(c.force_normal as f32);
                    }
                }
            }
        }
        if spec.walls {
            f.walls = (0..world.walls().len())
                .map(|w| wall_outline(world, w).iter().map(v3).collect())
                .collect();
        }
        f.scene = scene_box(world).map(|(lo, hi)| (v3(&lo), v3(&hi)));
        Ok(RawFrame { frame: f, field })
    }

    /// The frame as a JSON object (arrays in base64), appended to `out`.
    pub fn json_into(&self, out: &mut String) {
        let _ = write!(
            out,
            "{{\"step\":{},\"time\":{},\"n\":{}",
            self.step,
            num(self.time),
            self.ids.len()
        );
        b64_field(out, "ids", self.ids.iter().flat_map(|v| v.to_le_bytes()));
        b64_field(out, "pos", self.pos.iter().flat_map(|v| v.to_le_bytes()));
        b64_field(
            out,
            "radius",
            self.radius.iter().flat_map(|v| v.to_le_bytes()),
        );
        b64_field(out, "vel", self.vel.iter().flat_map(|v| v.to_le_bytes()));
        b64_field(
            out,
            "force",
            self.force.iter().flat_map(|v| v.to_le_bytes()),
        );
        b64_field(
            out,
            "value",
            self.value.iter().flat_map(|v| v.to_le_bytes()),
        );
        b64_field(out, "color", self.color.iter().copied());
        b64_field(
            out,
            "chains",
            self.chains.iter().flat_map(|v| v.to_le_bytes()),
        );
        b64_field(
            out,
            "chainForce",
            self.chain_force.iter().flat_map(|v| v.to_le_bytes()),
        );
        out.push_str(",\"bar\":");
        match &self.bar {
            None => out.push_str("null"),
            Some(b) => {
                let _ = write!(
                    out,
                    "{{\"name\":{},\"unit\":{},\"si\":{},\"lo\":{},\"hi\":{},\"ticks\":[",
                    json_str(&b.name),
                    json_str(&b.unit),
                    json_str(&b.si),
                    num(b.lo),
                    num(b.hi)
                );
                for (k, (v, l)) in b.ticks.iter().enumerate() {
                    let _ = write!(
                        out,
                        "{}[{},{}]",
                        if k > 0 { "," } else { "" },
                        num(*v),
                        json_str(l)
                    );
                }
                out.push_str("],\"stops\":[");
                for (k, c) in b.stops.iter().enumerate() {
                    let _ = write!(out, "{}\"{}\"", if k > 0 { "," } else { "" }, c.css());
                }
                out.push_str("]}");
            }
        }
        out.push_str(",\"legend\":[");
        for (k, (name, c)) in self.legend.iter().enumerate() {
            let _ = write!(
                out,
                "{}[{},\"{}\"]",
                if k > 0 { "," } else { "" },
                json_str(name),
                c.css()
            );
        }
        out.push_str("],\"walls\":[");
        for (k, w) in self.walls.iter().enumerate() {
            out.push_str(if k > 0 { ",[" } else { "[" });
            let pts: Vec<String> = w.iter().flatten().map(|&x| num(x as f64)).collect();
            out.push_str(&pts.join(","));
            out.push(']');
        }
        out.push(']');
        match self.scene {
            Some((lo, hi)) => {
                let _ = write!(
                    out,
                    ",\"box\":[{},{},{},{},{},{}]",
                    num(lo[0] as f64),
                    num(lo[1] as f64),
                    num(lo[2] as f64),
                    num(hi[0] as f64),
                    num(hi[1] as f64),
                    num(hi[2] as f64)
                );
            }
            None => out.push_str(",\"box\":null"),
        }
        let _ = write!(out, ",\"domain\":{}}}", self.domain);
    }

    /// [`Frame::json_into`] as a new string.
    pub fn json(&self) -> String {
        let mut s = String::with_capacity(self.ids.len() * 60 + 512);
        self.json_into(&mut s);
        s
    }
}

fn b64_field(out: &mut String, name: &str, bytes: impl Iterator<Item = u8>) {
    let v: Vec<u8> = bytes.collect();
    let _ = write!(out, ",\"{name}\":\"");
    base64_into(&v, out);
    out.push('"');
}

/// A JSON number (non-finite values as `null`).
fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        "null".into()
    }
}

/// A JSON string literal; `<` is escaped so the text can sit inside a `<script>` element.
pub fn json_str(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '<' => o.push_str("\\u003c"),
            c if (c as u32) < 0x20 => {
                let _ = write!(o, "\\u{:04x}", c as u32);
            }
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// The page: the template with the data (`{"live":..,"title":..,"frames":[...]}`) inside.
/// `frames` are [`Frame::json`] texts (any `<` in them is already escaped).
pub fn page(title: &str, frames: &[String], live: bool) -> String {
    let mut data = String::with_capacity(frames.iter().map(String::len).sum::<usize>() + 256);
    let _ = write!(
        data,
        "{{\"live\":{live},\"title\":{},\"frames\":[",
        json_str(title)
    );
    for (k, f) in frames.iter().enumerate() {
        if k > 0 {
            data.push(',');
        }
        data.push_str(f);
    }
    data.push_str("]}");
    let title_html = title
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    // The script's text cannot close its element: it holds no "</".
    PAGE.replacen("{{SCRIPT}}", SCRIPT, 1)
        .replace("{{TITLE}}", &title_html)
        .replacen("{{DATA}}", &data, 1)
}

/// The title of a page of `file`.
pub fn title_of(file: &Path) -> String {
    let name = file
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    format!("ballast: {name}")
}

/// Write `series`' page (atomically, creating the directory).
pub fn write(series: &HtmlSeries) -> IoResult<u64> {
    let text = page(&title_of(&series.spec.file), &series.frames, false);
    let path = &series.spec.file;
    if let Some(dir) = path.parent() {
        if !dir.as_os_str().is_empty() && !dir.exists() {
            std::fs::create_dir_all(dir).map_err(|e| IoError::os(dir, e))?;
        }
    }
    crate::io::write_atomic(path, text.as_bytes())?;
    Ok(text.len() as u64)
}

/// Capture a frame of `world` into `series` (replacing the last unless it is a series) and
/// rewrite its file. Returns the file's size, bytes.
pub fn add_frame(
    world: &World,
    series: &mut HtmlSeries,
    reference: Option<&[(u32, [f64; 3])]>,
) -> IoResult<u64> {
    let f = Frame::capture(world, &series.spec, reference)?.json();
    if !series.spec.series {
        series.frames.clear();
    }
    series.frames.push(f);
    write(series)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_strings_cannot_close_the_script_element() {
        assert_eq!(
            json_str("a</script>\"\n"),
            "\"a\\u003c/script>\\\"\\u000a\""
        );
        assert!(
            !SCRIPT.contains("</"),
            "page.js must not contain '</' (it is inlined in a <script> element)"
        );
    }

    #[test]
    fn bar_uses_the_pictures_prefix_and_ticks() {
        let s = crate::plot::colormap::Scale {
            lo: 0.0,
            hi: 2.5e4,
            map: Colormap::Stress,
        };
        let b = bar(&s, "mean stress", "Pa");
        assert_eq!(b.unit, "kPa");
        assert_eq!((b.lo, b.hi), (0.0, 25.0));
        assert_eq!(b.ticks.first().map(|t| t.1.as_str()), Some("0"));
        assert_eq!(b.ticks.last().map(|t| t.0), Some(25.0));
        assert_eq!(b.stops[0], Colormap::Stress.at(0.0));
        assert_eq!(b.stops[STOPS - 1], Colormap::Stress.at(1.0));
    }
}
