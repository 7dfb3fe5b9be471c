//! Ball field pictures (`plot balls`): a view along an axis, optionally a slice; balls drawn
//! to scale and coloured by a field, contact force chains as lines between centres whose width
//! is proportional to the normal force, bonds as thin lines between centres (intact solid in
//! [`BOND_INTACT`], broken dashed in [`BOND_BROKEN`]), velocity arrows, walls, colour bar,
//! axes and a title with time and step.
//!
//! Drawing order is by depth (painter's algorithm): farther balls first, each contact or bond
//! line right after the nearer of its two balls, so a projection through a thick pack shows its
//! front face with the chains between the visible balls.

use super::axes::{draw_axes, draw_colorbar, draw_legend, Axis, Sizes, INK};
use super::canvas::{text_width, Align, Canvas, Raster, Rect, Svg};
use super::colormap::{si, si_range, Colormap, Rgba, Scale, WHITE};
use super::{write_picture, Format};
use crate::core::world::Other;
use crate::core::{Real, World};
use crate::io::fields::{
    ball_stress_with, coordination, displacement, mean_stress, scene_box, speed, wall_outline,
};
use crate::io::{IoError, IoResult};
use std::path::Path;

pub use crate::lang::fields::{ColorBy, FieldDef, Span, COLOR_BY_NAMES, FIELDS};

impl ColorBy {
    /// [`ColorBy::from_key`] with the error as an [`IoError`].
    pub fn parse(s: &str) -> IoResult<ColorBy> {
        ColorBy::from_key(s).map_err(|e| IoError::Invalid(e.to_string()))
    }
}

/// The projection plane: horizontal axis first, vertical second; the view looks along the
/// third axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// x right, z up, looking along +y.
    XZ,
    /// x right, y up, looking along −z (from above).
    XY,
    /// y right, z up, looking along −x.
    YZ,
}

impl View {
    /// From `xz`, `xy`, `yz` (also `zx`, `yx`, `zy` for the same planes).
    pub fn parse(s: &str) -> IoResult<View> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "xz" | "zx" => View::XZ,
            "xy" | "yx" => View::XY,
            "yz" | "zy" => View::YZ,
            _ => {
                return Err(IoError::Invalid(format!(
                    "unknown view '{s}' (expected xz, xy or yz)"
                )))
            }
        })
    }
    /// (horizontal axis, vertical axis, depth axis, sign of "nearer" along depth).
    pub fn axes(self) -> (usize, usize, usize, f64) {
        match self {
            View::XZ => (0, 2, 1, -1.0),
            View::XY => (0, 1, 2, 1.0),
            View::YZ => (1, 2, 0, 1.0),
        }
    }
    fn name(self) -> &'static str {
        match self {
            View::XZ => "xz",
            View::XY => "xy",
            View::YZ => "yz",
        }
    }
}

/// Options of a ball picture. `Default` is `plot balls` with no keyword.
#[derive(Clone, Debug)]
pub struct BallsOptions {
    /// Field colouring the balls.
    pub color_by: ColorBy,
    /// Draw contact force chains.
    pub forces: bool,
    /// Draw bonds (intact and broken, see [`crate::core::bond::BondSet::segments`]).
    pub bonds: bool,
    /// Draw velocity arrows.
    pub velocity: bool,
    /// Draw walls.
    pub walls: bool,
    /// Projection.
    pub view: View,
    /// Only balls whose centre lies in [lo, hi] along the view's depth axis, m.
    pub slice: Option<(Real, Real)>,
    /// Picture width, px.
    pub width: u32,
    /// Picture height, px (`None`: from the model's aspect ratio).
    pub height: Option<u32>,
    /// Title (`None`: from the field and view).
    pub title: Option<String>,
    /// Colour scale limits (`None`: the field's range in view; stress from 0).
    pub range: Option<(Real, Real)>,
    /// Width of the line of the largest normal force in view, px (`None`: 0.8 × the median
    /// ball radius in px, within 1.5..16 px).
    pub force_width: Option<f32>,
    /// Normal force drawn with `force_width`, N (`None`: the largest in view). Fix it to
    /// compare pictures of different states.
    pub force_max: Option<Real>,
    /// Length of the arrow of the fastest ball in view, px (`None`: 3 × the median radius).
    pub arrow_length: Option<f32>,
    /// Reference positions (ball id, position) for [`ColorBy::Displacement`].
    pub reference: Option<Vec<(u32, [f64; 3])>>,
    /// PNG only: leave out balls hidden behind nearer ones, with their arrows and the
    /// contact lines between two hidden balls (the picture is the same; 100,000 balls draw
    /// several times faster). SVG always has every ball.
    pub cull: bool,
}

impl Default for BallsOptions {
    fn default() -> Self {
        BallsOptions {
            color_by: ColorBy::Stress,
            forces: false,
            bonds: false,
            velocity: false,
            walls: true,
            view: View::XZ,
            slice: None,
            width: 1600,
            height: None,
            title: None,
            range: None,
            force_width: None,
            force_max: None,
            arrow_length: None,
            reference: None,
            cull: true,
        }
    }
}

/// Where things landed in a picture: for tests and for callers that annotate.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Picture size, px.
    pub width: u32,
    /// Picture height, px.
    pub height: u32,
    /// The plotting area, px.
    pub plot: Rect,
    /// Horizontal axis (data → px).
    pub h: Axis,
    /// Vertical axis (data → px; `p0` is the bottom).
    pub v: Axis,
    /// Pixels per metre.
    pub px_per_m: f32,
    /// The colour scale (None for group and uniform colouring).
    pub scale: Option<Scale>,
    /// Balls drawn.
    pub balls: usize,
    /// Loaded contacts in view (both balls in view, or the ball of a wall contact), whatever
    /// the picture's size.
    pub contacts: usize,
    /// Contact lines painted: `contacts` less those hidden behind nearer balls (PNG culling).
    pub contacts_drawn: usize,
    /// Line width per newton of normal force, px/N.
    pub force_px_per_n: f32,
    /// Largest normal force among the drawn contacts, N.
    pub force_max: Real,
    /// Intact bonds drawn.
    pub bonds: usize,
    /// Broken bonds drawn.
    pub bonds_broken: usize,
    /// Width of the bond lines, px.
    pub bond_width: f32,
    /// Where the colour bar is, px (low values at the bottom or left).
    pub colorbar: Option<Rect>,
    /// Length of the reference arrow, px.
    pub arrow_px: f32,
    /// Speed in the view plane that an arrow of `arrow_px` shows, m/s (0: no arrows); the
    /// colour bar's top when the balls are coloured by speed.
    pub arrow_speed: Real,
    /// The title's and subtitle's lines as drawn, with their text size, px.
    pub header: Vec<(String, f32)>,
    /// Left edge of the header lines, px.
    pub header_x: f32,
    /// Each wall name drawn and the box behind it, px.
    pub wall_labels: Vec<(String, Rect)>,
    /// Where the bond legend is, px (outside the plot).
    pub bond_legend: Option<Rect>,
    /// The domain's outline, px (None when no extent is set).
    pub domain_outline: Option<Rect>,
    /// Periodic images drawn (copies of balls that cross a periodic boundary in the view).
    pub images: usize,
}

impl Frame {
    /// Pixel of a model point's (horizontal, vertical) coordinates.
    pub fn to_px(&self, h: Real, v: Real) -> (f32, f32) {
        (self.h.px(h), self.v.px(v))
    }
}

const UNIFORM: Rgba = Rgba(200, 200, 200, 255);
/// Colour of force chain lines over the stress colour map.
pub const CHAIN_RED: Rgba = Rgba(200, 30, 30, 255);
/// Colour of intact bonds (solid lines): green, apart from the blue stress map, the yellow-red
/// speed map and the red force chains.
pub const BOND_INTACT: Rgba = Rgba(0, 150, 70, 255);
/// Colour of broken bonds (dashed lines).
pub const BOND_BROKEN: Rgba = Rgba(230, 0, 160, 255);

/// A per-ball field's values with its definition.
pub(crate) struct Field {
    /// One value per ball (dense index order), in `def.unit`.
    pub values: Vec<Real>,
    /// What it is.
    pub def: &'static FieldDef,
}

/// The field `opts.color_by` names (`None` for group and uniform colouring).
pub(crate) fn field(world: &World, opts: &BallsOptions) -> IoResult<Option<Field>> {
    field_with(world, opts, None)
}

/// [`field`], given the contacts of [`World::contacts`] when the caller has them (the stress
/// field reads them; listed here otherwise).
pub(crate) fn field_with(
    world: &World,
    opts: &BallsOptions,
    contacts: Option<&[crate::core::world::ContactInfo]>,
) -> IoResult<Option<Field>> {
    let Some(def) = opts.color_by.def() else {
        return Ok(None);
    };
    let b = world.balls();
    let per = |f: &dyn Fn(usize) -> Real| (0..b.len()).map(f).collect::<Vec<Real>>();
    let values = match opts.color_by {
        ColorBy::Stress => match contacts {
            Some(c) => ball_stress_with(world, c),
            None => mean_stress(world),
        },
        ColorBy::Velocity => speed(world),
        ColorBy::VelocityAxis(a) => per(&|i| b.vel[i][a]),
        ColorBy::Spin => per(&|i| b.spin[i].norm()),
        ColorBy::Force => per(&|i| b.force[i].norm()),
        ColorBy::ForceApplied => per(&|i| b.applied(i).norm()),
        ColorBy::ForceFluid => per(&|i| world.fluid_force(i).norm()),
        ColorBy::Coordination => coordination(world).into_iter().map(Real::from).collect(),
        ColorBy::Radius => b.radius.to_vec(),
        ColorBy::Mass => b.mass.to_vec(),
        ColorBy::Density => per(&|i| b.density(i)),
        ColorBy::Damp => b.damp.to_vec(),
        ColorBy::PositionAxis(a) => per(&|i| b.pos[i][a]),
        ColorBy::Displacement => {
            let r = opts.reference.as_ref().ok_or_else(|| {
                IoError::Invalid(
                    "color-by displacement needs reference positions: run `plot reference` first"
                        .into(),
                )
            })?;
            displacement(world, r)
        }
        ColorBy::Group | ColorBy::Uniform => return Ok(None),
    };
    Ok(Some(Field { values, def }))
}

/// Which selected balls (`sel` order) are hidden behind nearer ones, on a pixel coverage mask
/// filled nearest first: a ball is hidden when every pixel of its disc (less the half-pixel
/// anti-aliased rim) is already covered by the discs of nearer balls (the same, outline
/// included: it is opaque). Their arrows go with them, and a contact line with both its balls
/// hidden is covered too. What can change is the blend of a few rim pixels.
fn hidden_balls(pos_px: &[(f32, f32)], r_px: &[f32], depth: &[Real], plot: &Rect) -> Vec<bool> {
    let (x0, y0) = (plot.x.floor() as i64, plot.y.floor() as i64);
    let (w, h) = (plot.w.ceil() as i64 + 1, plot.h.ceil() as i64 + 1);
    let mut cov = vec![false; (w * h) as usize];
    let mut idx: Vec<u32> = (0..pos_px.len() as u32).collect();
    // Nearest first (largest depth key: the painter draws ascending).
    idx.sort_unstable_by(|&a, &b| {
        depth[b as usize]
            .total_cmp(&depth[a as usize])
            .then(a.cmp(&b))
    });
    let mut hidden = vec![false; pos_px.len()];
    for &k in &idx {
        let k = k as usize;
        let ((cx, cy), r) = (pos_px[k], r_px[k]);
        let span = |c: f32, rr: f32, lo: i64, n: i64| {
            (
                ((c - rr).floor() as i64 - lo).max(0),
                ((c + rr).ceil() as i64 - lo).min(n - 1),
            )
        };
        let outer = r - 0.5;
        let (ia, ib) = span(cx, outer, x0, w);
        let (ja, jb) = span(cy, outer, y0, h);
        let mut covered = true;
        'scan: for j in ja..=jb {
            let dy = (j + y0) as f32 + 0.5 - cy;
            for i in ia..=ib {
                let dx = (i + x0) as f32 + 0.5 - cx;
                if dx * dx + dy * dy <= outer * outer && !cov[(j * w + i) as usize] {
                    covered = false;
                    break 'scan;
                }
            }
        }
        if covered {
            hidden[k] = true;
            continue;
        }
        let inner = outer;
        if inner > 0.0 {
            for j in ja..=jb {
                let dy = (j + y0) as f32 + 0.5 - cy;
                for i in ia..=ib {
                    let dx = (i + x0) as f32 + 0.5 - cx;
                    if dx * dx + dy * dy <= inner * inner {
                        cov[(j * w + i) as usize] = true;
                    }
                }
            }
        }
    }
    hidden
}

/// A contact line in model coordinates: from the owner's centre to the other centre (its
/// nearest image) or the wall contact point.
struct LineM {
    a: usize,
    other: Option<usize>,
    end: crate::core::Vec3,
    f: Real,
    depth: Real,
}

/// What a picture shows, independent of its size in pixels: the contact lines among the balls
/// in view with their force scale, the bond counts and the arrow scale.
struct Scene {
    lines: Vec<LineM>,
    fmax: Real,
    bonds: usize,
    bonds_broken: usize,
    /// Speed drawn by an arrow of the reference length, m/s (0: no arrows).
    vref: Real,
}

fn scene(
    world: &World,
    opts: &BallsOptions,
    sel: &[usize],
    slot: &[u32],
    scale: Option<&Scale>,
) -> Scene {
    let b = world.balls();
    let (ha, va, da, near) = opts.view.axes();
    let mut lines = Vec::new();
    if opts.forces {
        for ct in world.contacts() {
            let a = ct.ball1;
            if slot[a] == u32::MAX || ct.force_normal <= 0.0 {
                continue;
            }
            let (other, end, depth) = match ct.other {
                Other::Ball(j) => {
                    // Both balls must be in view (in a slice, both centres inside it).
                    if slot[j] == u32::MAX {
                        continue;
                    }
                    let dist = b.radius[a] + b.radius[j] - ct.overlap;
                    (
                        Some(j),
                        b.pos[a] - ct.normal * dist,
                        (near * b.pos[a][da]).max(near * b.pos[j][da]),
                    )
                }
                Other::Wall(_) => (
                    None,
                    b.pos[a] - ct.normal * (b.radius[a] - ct.overlap),
                    near * b.pos[a][da],
                ),
            };
            lines.push(LineM {
                a,
                other,
                end,
                f: ct.force_normal,
                depth,
            });
        }
    }
    let fmax = opts
        .force_max
        .unwrap_or_else(|| lines.iter().map(|l| l.f).fold(0.0, Real::max));
    let (mut bonds, mut bonds_broken) = (0, 0);
    if opts.bonds {
        for bd in &world.bonds().list {
            if slot[bd.a as usize] != u32::MAX && slot[bd.b as usize] != u32::MAX {
                if bd.intact() {
                    bonds += 1;
                } else {
                    bonds_broken += 1;
                }
            }
        }
    }
    // Arrows show the speed in the view plane. When the balls are coloured by speed, an arrow
    // of the reference length is the colour bar's top speed, so the two scales agree.
    let vref = if !opts.velocity {
        0.0
    } else if let (ColorBy::Velocity, Some(sc)) = (opts.color_by, scale) {
        sc.hi
    } else {
        sel.iter()
            .map(|&i| (b.vel[i][ha].powi(2) + b.vel[i][va].powi(2)).sqrt())
            .fold(0.0, Real::max)
    };
    Scene {
        lines,
        fmax,
        bonds,
        bonds_broken,
        vref,
    }
}

/// Title and subtitle of a picture; `wmax` is the width of the widest force line, px.
fn header(
    world: &World,
    opts: &BallsOptions,
    scene: &Scene,
    balls: usize,
    wmax: f32,
    alen: f32,
) -> (String, String) {
    let names = ["x", "y", "z"];
    let (_, _, da, _) = opts.view.axes();
    let what = match (opts.color_by, opts.color_by.def()) {
        (_, Some(d)) => d.title,
        (ColorBy::Group, _) => "Groups",
        _ => "Balls",
    };
    let mut title = opts.title.clone().unwrap_or_else(|| {
        let mut t = what.to_string();
        if opts.forces {
            t.push_str(", contact forces");
        }
        if opts.bonds {
            t.push_str(", bonds");
        }
        if opts.velocity {
            t.push_str(", velocities");
        }
        t
    });
    title.push_str(&format!("  (view {}", opts.view.name()));
    if let Some((lo, hi)) = opts.slice {
        title.push_str(&format!(", slice {} {}", names[da], si_range(lo, hi, "m")));
    }
    title.push(')');
    let mut sub = format!(
        "t = {}, step {}, {} balls shown",
        si(world.time(), "s"),
        world.step_count(),
        balls
    );
    if opts.forces {
        if scene.lines.is_empty() {
            sub.push_str(", no loaded contacts in view");
        } else {
            let n = scene.lines.len();
            sub.push_str(&format!(
                ", {n} contact{}; line width {wmax:.0} px = {} normal force",
                if n == 1 { "" } else { "s" },
                si(scene.fmax, "N")
            ));
        }
    }
    if opts.bonds {
        sub.push_str(&format!(
            "; bonds: {} intact, {} broken",
            scene.bonds, scene.bonds_broken
        ));
    }
    if opts.velocity && scene.vref > 0.0 {
        sub.push_str(&format!(
            "; arrow {alen:.0} px = {} in the view plane",
            si(scene.vref, "m/s")
        ));
    }
    (title, sub)
}

/// `text` broken at spaces into lines no wider than `width` px at `size` px (a word longer
/// than the width gets a line of its own).
fn wrap(text: &str, size: f32, width: f32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ') {
        let cand = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if !cur.is_empty() && text_width(&cand, size) > width {
            lines.push(std::mem::replace(&mut cur, word.to_string()));
        } else {
            cur = cand;
        }
    }
    lines.push(cur);
    lines
}

/// The header's lines with their text size: the title's, then the subtitle's.
fn header_lines(title: &str, sub: &str, s: &Sizes, width: f32) -> Vec<(String, f32)> {
    let mut v: Vec<(String, f32)> = wrap(title, s.title, width)
        .into_iter()
        .map(|l| (l, s.title))
        .collect();
    v.extend(wrap(sub, s.label, width).into_iter().map(|l| (l, s.label)));
    v
}

/// Height the header takes above the plot, px.
fn header_height(lines: &[(String, f32)], s: &Sizes) -> f32 {
    let body: f32 = lines.iter().map(|(_, size)| 1.3 * size).sum();
    body + 0.6 * s.title + 1.2 * s.label
}

/// Pixel offsets at which a ball at (h, v) of radius r (m) is drawn again on the other side of
/// the periodic axes of the view it crosses (its periodic images), the original first.
fn image_offsets(
    world: &World,
    axes: (usize, usize),
    h: Real,
    v: Real,
    r: Real,
    ppm: f32,
) -> Vec<(f32, f32)> {
    let d = world.domain();
    let shift = |k: usize, x: Real| -> Vec<Real> {
        if !(d.bounded && d.periodic(k)) {
            return vec![0.0];
        }
        let len = d.hi[k] - d.lo[k];
        let mut s = vec![0.0];
        if x - r < d.lo[k] {
            s.push(len);
        }
        if x + r > d.hi[k] {
            s.push(-len);
        }
        s
    };
    let (sh, sv) = (shift(axes.0, h), shift(axes.1, v));
    let mut out = Vec::with_capacity(sh.len() * sv.len());
    for &a in &sh {
        for &b in &sv {
            // The vertical pixel axis points down.
            out.push((a as f32 * ppm, -(b as f32) * ppm));
        }
    }
    out
}

/// The domain's rectangle in the view, px (None when no extent is set).
fn domain_rect(world: &World, frame: &Frame, ha: usize, va: usize) -> Option<Rect> {
    let d = world.domain();
    if !d.bounded {
        return None;
    }
    let (x0, y1) = frame.to_px(d.lo[ha], d.lo[va]);
    let (x1, y0) = frame.to_px(d.hi[ha], d.hi[va]);
    Some(Rect {
        x: x0,
        y: y0,
        w: x1 - x0,
        h: y1 - y0,
    })
}

fn intersect(a: Rect, b: Rect) -> Rect {
    let (x0, y0) = (a.x.max(b.x), a.y.max(b.y));
    let (x1, y1) = ((a.x + a.w).min(b.x + b.w), (a.y + a.h).min(b.y + b.h));
    Rect {
        x: x0,
        y: y0,
        w: (x1 - x0).max(0.0),
        h: (y1 - y0).max(0.0),
    }
}

/// Draw the picture on any canvas of the frame's size; see [`layout`] for the frame.
#[allow(clippy::too_many_arguments)]
fn draw(
    world: &World,
    opts: &BallsOptions,
    c: &mut dyn Canvas,
    frame: &mut Frame,
    sel: &[usize],
    slot: &[u32],
    scene: &Scene,
    field: Option<&Field>,
    cull: bool,
) {
    let s = Sizes::for_width(frame.width);
    let b = world.balls();
    let (ha, va, da, near) = opts.view.axes();
    let plot = frame.plot;
    c.rect(plot, Some(WHITE), None);
    // On a periodic axis nothing is drawn beyond the domain: what crosses the boundary shows
    // again on the other side, as its periodic image.
    let dom = domain_rect(world, frame, ha, va);
    let mut inner = plot;
    if let Some(d) = dom {
        let p = world.domain();
        if p.periodic(ha) {
            inner = intersect(
                inner,
                Rect {
                    x: d.x,
                    y: inner.y,
                    w: d.w,
                    h: inner.h,
                },
            );
        }
        if p.periodic(va) {
            inner = intersect(
                inner,
                Rect {
                    x: inner.x,
                    y: d.y,
                    w: inner.w,
                    h: d.h,
                },
            );
        }
    }
    c.clip(Some(inner));

    // Colours.
    let scale = frame.scale;
    let color_of = |i: usize| -> Rgba {
        match (opts.color_by, field, scale) {
            (ColorBy::Group, _, _) => Colormap::category(b.group[i] as usize),
            (_, Some(f), Some(sc)) => sc.color(f.values[i]),
            _ => UNIFORM,
        }
    };
    let chain_color = if opts.color_by == ColorBy::Stress {
        CHAIN_RED
    } else {
        Rgba(20, 20, 20, 235)
    };

    let radii_px: Vec<f32> = sel
        .iter()
        .map(|&i| b.radius[i] as f32 * frame.px_per_m)
        .collect();
    let median_r = median_radius_px(&radii_px);
    let offsets: Vec<Vec<(f32, f32)>> = sel
        .iter()
        .map(|&i| {
            image_offsets(
                world,
                (ha, va),
                b.pos[i][ha],
                b.pos[i][va],
                b.radius[i],
                frame.px_per_m,
            )
        })
        .collect();
    frame.images = offsets.iter().map(|o| o.len() - 1).sum();

    // Raster pictures leave out what nearer balls hide (most of a thick pack seen through);
    // a ball with periodic images is always drawn.
    let mut hidden = if cull {
        let pos_px: Vec<(f32, f32)> = sel
            .iter()
            .map(|&i| frame.to_px(b.pos[i][ha], b.pos[i][va]))
            .collect();
        let depth: Vec<Real> = sel.iter().map(|&i| near * b.pos[i][da]).collect();
        hidden_balls(&pos_px, &radii_px, &depth, &plot)
    } else {
        vec![false; sel.len()]
    };
    for (h, o) in hidden.iter_mut().zip(&offsets) {
        *h &= o.len() == 1;
    }
    let is_hidden = |i: usize| slot[i] != u32::MAX && hidden[slot[i] as usize];

    let wmax = opts
        .force_width
        .unwrap_or((0.8 * median_r).clamp(1.5, 16.0));
    frame.force_max = scene.fmax;
    frame.force_px_per_n = if scene.fmax > 0.0 {
        wmax / scene.fmax as f32
    } else {
        0.0
    };
    frame.contacts = scene.lines.len();

    // Bonds among the selected balls (broken ones too: they show where the model cracked).
    struct BondLine {
        a: (f32, f32),
        b: (f32, f32),
        broken: bool,
        depth: Real,
    }
    let mut bond_lines: Vec<BondLine> = Vec::new();
    if opts.bonds {
        // `segments` is in the order of `list`, which gives the dense indices. Unlike contact
        // lines, a bond between two hidden balls is drawn: it runs centre to centre, so it
        // can show outside the two discs (between balls pulled apart, or beside the point
        // where two discs touch); nearer balls drawn later still cover the rest of it.
        let segs = world.bonds().segments(b, world.domain());
        for (bd, sg) in world.bonds().list.iter().zip(&segs) {
            let (i, j) = (bd.a as usize, bd.b as usize);
            if slot[i] == u32::MAX || slot[j] == u32::MAX {
                continue;
            }
            bond_lines.push(BondLine {
                a: frame.to_px(sg.from[ha], sg.from[va]),
                b: frame.to_px(sg.to[ha], sg.to[va]),
                broken: sg.broken.is_some(),
                depth: (near * b.pos[i][da]).max(near * b.pos[j][da]),
            });
        }
    }
    let bond_w = (0.1 * median_r).clamp(1.2, 3.5);
    frame.bond_width = bond_w;
    frame.bonds = scene.bonds;
    frame.bonds_broken = scene.bonds_broken;

    let alen = arrow_length(opts, median_r);
    frame.arrow_px = alen;
    frame.arrow_speed = scene.vref;

    // Painter's order: (depth, kind, index); kind 0 ball, 1 its arrow, 2 contact line, 3 bond.
    let mut order: Vec<(Real, u8, u32)> = Vec::with_capacity(
        sel.len() * if opts.velocity { 2 } else { 1 } + scene.lines.len() + bond_lines.len(),
    );
    for (k, &i) in sel.iter().enumerate() {
        if hidden[k] {
            continue;
        }
        let d = near * b.pos[i][da];
        order.push((d, 0, k as u32));
        if opts.velocity {
            order.push((d, 1, k as u32));
        }
    }
    for (k, l) in scene.lines.iter().enumerate() {
        let covered = match l.other {
            Some(j) => is_hidden(l.a) && is_hidden(j),
            None => is_hidden(l.a),
        };
        if !covered {
            order.push((l.depth, 2, k as u32));
            frame.contacts_drawn += 1;
        }
    }
    for (k, l) in bond_lines.iter().enumerate() {
        order.push((l.depth, 3, k as u32));
    }
    order.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));

    for &(_, kind, k) in &order {
        let k = k as usize;
        match kind {
            0 => {
                let i = sel[k];
                let (x, y) = frame.to_px(b.pos[i][ha], b.pos[i][va]);
                let r = radii_px[k];
                let fill = color_of(i);
                let ring = fill.mix(Rgba(0, 0, 0, 255), 0.45);
                let outline = if r >= 3.0 {
                    Some((ring, (0.07 * r).clamp(0.6, 2.0)))
                } else {
                    None
                };
                for &(dx, dy) in &offsets[k] {
                    c.disc(x + dx, y + dy, r, fill, outline);
                }
            }
            1 => {
                let i = sel[k];
                let (vh, vv) = (b.vel[i][ha], b.vel[i][va]);
                let v = (vh * vh + vv * vv).sqrt();
                if scene.vref <= 0.0 || v <= 0.0 {
                    continue;
                }
                let len = alen * (v / scene.vref) as f32;
                if len < 1.5 {
                    continue;
                }
                let (x, y) = frame.to_px(b.pos[i][ha], b.pos[i][va]);
                let (ux, uy) = ((vh / v) as f32, -(vv / v) as f32);
                arrow(
                    c,
                    (x, y),
                    (ux, uy),
                    len,
                    (0.1 * median_r).clamp(1.0, 3.0),
                    INK,
                );
            }
            2 => {
                let l = &scene.lines[k];
                let w = frame.force_px_per_n * l.f as f32;
                if w >= 0.05 {
                    let p = frame.to_px(b.pos[l.a][ha], b.pos[l.a][va]);
                    let q = frame.to_px(l.end[ha], l.end[va]);
                    // A line to a periodic image is drawn from both sides of the boundary.
                    let back =
                        image_offsets(world, (ha, va), l.end[ha], l.end[va], 0.0, frame.px_per_m);
                    c.line(p.0, p.1, q.0, q.1, w, chain_color);
                    for &(dx, dy) in back.iter().skip(1) {
                        c.line(p.0 + dx, p.1 + dy, q.0 + dx, q.1 + dy, w, chain_color);
                    }
                }
            }
            _ => {
                let l = &bond_lines[k];
                if l.broken {
                    dashed(c, l.a, l.b, bond_w, BOND_BROKEN);
                } else {
                    c.line(l.a.0, l.a.1, l.b.0, l.b.1, bond_w, BOND_INTACT);
                }
            }
        }
    }
    c.clip(Some(plot));

    // The domain's outline, where it is in view.
    if let Some(d) = dom {
        c.rect(d, None, Some((Rgba(110, 110, 110, 255), s.line)));
        frame.domain_outline = Some(d);
    }

    // Walls (over the balls: they bound the view), their names on a light box so that balls
    // never hide them.
    let mut labels: Vec<(String, f32, f32, bool)> = Vec::new();
    let ts = 0.85 * s.tick;
    if opts.walls {
        for w in 0..world.walls().len() {
            let wall = &world.walls()[w];
            if wall.normal[da].abs() > 0.99 {
                continue; // seen face-on: it would cover the whole view
            }
            let poly: Vec<(f32, f32)> = wall_outline(world, w)
                .iter()
                .map(|p| frame.to_px(p[ha], p[va]))
                .collect();
            let area = polygon_area(&poly);
            let wc = Rgba(70, 70, 70, 255);
            if area.abs() < 4.0 {
                // Edge-on: the two farthest-apart corners, clipped to the plot.
                let (p, q) = farthest_pair(&poly);
                let Some((p, q)) = clip_segment(p, q, &plot) else {
                    continue;
                };
                c.line(p.0, p.1, q.0, q.1, 2.5 * s.line, wc);
                // The name beside the segment's middle, inside the plot.
                let (mx, my) = (0.5 * (p.0 + q.0), 0.5 * (p.1 + q.1));
                let vertical = (q.1 - p.1).abs() > (q.0 - p.0).abs();
                let (lx, ly) = if vertical {
                    let x = if mx - plot.x < 0.5 * plot.w {
                        mx + 1.3 * ts
                    } else {
                        mx - 0.5 * ts
                    };
                    (x, my)
                } else {
                    let y = if my - plot.y > 0.5 * plot.h {
                        my - 0.5 * ts
                    } else {
                        my + 1.3 * ts
                    };
                    (mx, y)
                };
                labels.push((wall.name.clone(), lx, ly, vertical));
            } else {
                c.polygon(
                    &poly,
                    Some(Rgba(120, 120, 120, 40)),
                    Some((wc, 1.5 * s.line)),
                );
                let n = poly.len() as f32;
                let (cx, cy) = poly
                    .iter()
                    .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
                labels.push((wall.name.clone(), cx, cy + 0.36 * ts, false));
            }
        }
    }
    for (name, lx, ly, vertical) in labels {
        let tw = text_width(&name, ts);
        let (pad, asc, desc) = (0.25 * ts, 0.85 * ts, 0.3 * ts);
        let r = if vertical {
            Rect {
                x: lx - asc - pad,
                y: ly - 0.5 * tw - pad,
                w: asc + desc + 2.0 * pad,
                h: tw + 2.0 * pad,
            }
        } else {
            Rect {
                x: lx - 0.5 * tw - pad,
                y: ly - asc - pad,
                w: tw + 2.0 * pad,
                h: asc + desc + 2.0 * pad,
            }
        };
        c.rect(
            r,
            Some(Rgba(255, 255, 255, 235)),
            Some((Rgba(150, 150, 150, 255), 0.6 * s.line)),
        );
        c.text(
            (lx, ly),
            ts,
            Align::Middle,
            vertical,
            &name,
            Rgba(60, 60, 60, 255),
        );
        frame.wall_labels.push((name, r));
    }
    c.clip(None);

    // Frame, axes, colour bar, legends, title.
    let names = ["x", "y", "z"];
    draw_axes(
        c,
        plot,
        &frame.h,
        &frame.v,
        (names[ha], "m"),
        (names[va], "m"),
        &s,
        false,
    );
    let legend_x = plot.x + plot.w + 1.2 * s.label;
    match (field, frame.scale) {
        (Some(f), Some(sc)) => {
            let r = colorbar_rect(frame, &s);
            frame.colorbar = Some(r);
            let name = if sc.map == Colormap::StressSigned {
                "mean stress (tension < 0)"
            } else {
                f.def.name
            };
            draw_colorbar(c, r, &sc, name, f.def.unit, &s);
        }
        _ if opts.color_by == ColorBy::Group => {
            let items = group_legend(world, sel.iter().map(|&i| b.group[i]));
            draw_legend(c, legend_x, plot.y, &items, false, &s);
        }
        _ => {}
    }
    if opts.bonds {
        // Under the axes, outside the plot, so that it covers no ball.
        let below = frame.colorbar.map_or(0.0, |r| {
            if r.y > plot.y + plot.h {
                r.y + r.h + 2.6 * s.label - (plot.y + plot.h)
            } else {
                0.0
            }
        });
        let y = plot.y + plot.h + below.max(4.4 * s.label);
        frame.bond_legend = Some(bond_legend(c, plot.x, y, frame, &s));
    }
    let (title, sub) = header(world, opts, scene, frame.balls, wmax, alen);
    let x0 = header_x(&s);
    frame.header = header_lines(&title, &sub, &s, frame.width as f32 - x0 - 0.5 * s.label);
    frame.header_x = x0;
    let mut y = 0.3 * s.title;
    for (line, size) in &frame.header {
        y += 1.3 * size;
        let col = if *size == s.title {
            INK
        } else {
            Rgba(80, 80, 80, 255)
        };
        c.text((x0, y), *size, Align::Start, false, line, col);
    }
}

/// Left edge of the title and subtitle, px.
fn header_x(s: &Sizes) -> f32 {
    1.2 * s.label
}

/// Median ball radius in px (4 when there is no ball).
fn median_radius_px(radii_px: &[f32]) -> f32 {
    let mut r = radii_px.to_vec();
    r.sort_by(f32::total_cmp);
    r.get(r.len() / 2).copied().unwrap_or(4.0)
}

/// Length of the reference arrow, px.
fn arrow_length(opts: &BallsOptions, median_r: f32) -> f32 {
    opts.arrow_length
        .unwrap_or((3.0 * median_r).clamp(10.0, 80.0))
}
/// An arrow from `(x, y)` along the unit vector `(ux, uy)`, `len` px long, `w` px wide.
fn arrow(
    c: &mut dyn Canvas,
    (x, y): (f32, f32),
    (ux, uy): (f32, f32),
    len: f32,
    w: f32,
    col: Rgba,
) {
    let head = (0.35 * len).min(5.0 * w).max(2.5 * w);
    let (tx, ty) = (x + ux * len, y + uy * len);
    let (bx, by) = (tx - ux * head, ty - uy * head);
    c.line(x, y, bx, by, w, col);
    let (nx, ny) = (-uy * head * 0.45, ux * head * 0.45);
    c.polygon(
        &[(tx, ty), (bx + nx, by + ny), (bx - nx, by - ny)],
        Some(col),
        None,
    );
}

/// Dash length and gap of broken bonds for line width `w`, px.
fn dash_pattern(w: f32) -> (f32, f32) {
    let dash = (3.0 * w).max(6.0);
    (dash, 0.7 * dash)
}

/// A dashed line from `p` to `q` (both back ends: the dashes are separate segments), starting
/// with a dash.
fn dashed(c: &mut dyn Canvas, p: (f32, f32), q: (f32, f32), w: f32, col: Rgba) {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let len = (dx * dx + dy * dy).sqrt();
    if len <= 0.0 {
        return;
    }
    let (dash, gap) = dash_pattern(w);
    let (ux, uy) = (dx / len, dy / len);
    let mut t = 0.0;
    while t < len {
        let e = (t + dash).min(len);
        c.line(
            p.0 + ux * t,
            p.1 + uy * t,
            p.0 + ux * e,
            p.1 + uy * e,
            w,
            col,
        );
        t = e + gap;
    }
}

/// The bond legend with its top-left corner at (x, y): a solid and a dashed sample with
/// counts, side by side. Returns where it is.
fn bond_legend(c: &mut dyn Canvas, x: f32, y: f32, frame: &Frame, s: &Sizes) -> Rect {
    let items = [
        (format!("intact bond ({})", frame.bonds), false, BOND_INTACT),
        (
            format!("broken bond ({})", frame.bonds_broken),
            true,
            BOND_BROKEN,
        ),
    ];
    let sample = 3.0 * s.label;
    let item_w: Vec<f32> = items
        .iter()
        .map(|(n, _, _)| 0.4 * s.label + sample + 0.6 * s.label + text_width(n, s.label))
        .collect();
    let w = item_w.iter().sum::<f32>() + 1.0 * s.label;
    let h = 1.8 * s.label;
    let r = Rect { x, y, w, h };
    c.rect(
        r,
        Some(Rgba(255, 255, 255, 230)),
        Some((Rgba(160, 160, 160, 255), s.line * 0.7)),
    );
    let cy = y + 0.5 * h;
    let mut x0 = x;
    for ((name, broken, col), iw) in items.iter().zip(&item_w) {
        let (p, q) = ((x0 + 0.4 * s.label, cy), (x0 + 0.4 * s.label + sample, cy));
        if *broken {
            dashed(c, p, q, frame.bond_width, *col);
        } else {
            c.line(p.0, p.1, q.0, q.1, frame.bond_width, *col);
        }
        c.text(
            (q.0 + 0.6 * s.label, cy + 0.36 * s.label),
            s.label,
            Align::Start,
            false,
            name,
            INK,
        );
        x0 += iw + 0.5 * s.label;
    }
    r
}

fn polygon_area(p: &[(f32, f32)]) -> f32 {
    let n = p.len();
    (0..n)
        .map(|k| p[k].0 * p[(k + 1) % n].1 - p[(k + 1) % n].0 * p[k].1)
        .sum::<f32>()
        * 0.5
}

fn farthest_pair(p: &[(f32, f32)]) -> ((f32, f32), (f32, f32)) {
    let mut best = (p[0], p[0], 0.0f32);
    for a in p {
        for b in p {
            let d = (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2);
            if d > best.2 {
                best = (*a, *b, d);
            }
        }
    }
    (best.0, best.1)
}

/// The part of segment pq inside `r` (Liang–Barsky).
fn clip_segment(p: (f32, f32), q: (f32, f32), r: &Rect) -> Option<((f32, f32), (f32, f32))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (pk, qk) in [
        (-dx, p.0 - r.x),
        (dx, r.x + r.w - p.0),
        (-dy, p.1 - r.y),
        (dy, r.y + r.h - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let t = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (p.0 + t0 * dx, p.1 + t0 * dy),
        (p.0 + t1 * dx, p.1 + t1 * dy),
    ))
}

fn colorbar_rect(frame: &Frame, s: &Sizes) -> Rect {
    let p = frame.plot;
    if p.h >= 10.0 * s.label {
        let h = (p.h * 0.8).min(30.0 * s.label);
        Rect {
            x: p.x + p.w + 1.6 * s.label,
            y: p.y + 0.5 * (p.h - h),
            w: 1.3 * s.label,
            h,
        }
    } else {
        // A flat model: the bar goes under the plot.
        let w = (p.w * 0.5).min(30.0 * s.label);
        Rect {
            x: p.x + p.w - w,
            y: p.y + p.h + 4.4 * s.label,
            w,
            h: 0.9 * s.label,
        }
    }
}

/// Pick the balls in view, gather what they show and lay out the picture.
fn layout(
    world: &World,
    opts: &BallsOptions,
    field: Option<&Field>,
) -> IoResult<(Frame, Vec<usize>, Vec<u32>, Scene)> {
    if opts.width < 200 || opts.width > 20000 {
        return Err(IoError::Invalid(format!(
            "picture width {} px: expected 200 to 20000",
            opts.width
        )));
    }
    if let Some(h) = opts.height {
        if !(100..=20000).contains(&h) {
            return Err(IoError::Invalid(format!(
                "picture height {h} px: expected 100 to 20000"
            )));
        }
    }
    if let Some((lo, hi)) = opts.slice {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(IoError::Invalid(format!(
                "slice {lo} {hi}: expected LO < HI"
            )));
        }
    }
    let b = world.balls();
    let (ha, va, da, _) = opts.view.axes();
    let sel: Vec<usize> = (0..b.len())
        .filter(|&i| match opts.slice {
            Some((lo, hi)) => b.pos[i][da] >= lo && b.pos[i][da] <= hi,
            None => true,
        })
        .collect();
    // Slot in `sel` of each ball (u32::MAX: not in view).
    let mut slot = vec![u32::MAX; b.len()];
    for (k, &i) in sel.iter().enumerate() {
        slot[i] = k as u32;
    }
    // Extent: the balls in view, else the scene box; a periodic axis shows the domain exactly
    // (what crosses it is drawn again on the other side).
    let (mut h0, mut h1, mut v0, mut v1) = (
        Real::INFINITY,
        Real::NEG_INFINITY,
        Real::INFINITY,
        Real::NEG_INFINITY,
    );
    for &i in &sel {
        let r = b.radius[i];
        h0 = h0.min(b.pos[i][ha] - r);
        h1 = h1.max(b.pos[i][ha] + r);
        v0 = v0.min(b.pos[i][va] - r);
        v1 = v1.max(b.pos[i][va] + r);
    }
    if sel.is_empty() {
        let (lo, hi) = scene_box(world).unwrap_or((
            crate::core::Vec3::repeat(-0.5),
            crate::core::Vec3::repeat(0.5),
        ));
        (h0, h1, v0, v1) = (lo[ha], hi[ha], lo[va], hi[va]);
    }
    let d = world.domain();
    if d.bounded && d.periodic(ha) {
        (h0, h1) = (d.lo[ha], d.hi[ha]);
    }
    if d.bounded && d.periodic(va) {
        (v0, v1) = (d.lo[va], d.hi[va]);
    }
    let pad = 0.03 * (h1 - h0).max(v1 - v0).max(1e-12);
    let (h0, h1, v0, v1) = (h0 - pad, h1 + pad, v0 - pad, v1 + pad);
    let s = Sizes::for_width(opts.width);
    let has_bar = field.is_some() || opts.color_by == ColorBy::Group;
    let scale = field.map(|f| field_scale(f.def, sel.iter().map(|&i| f.values[i]), opts.range));
    let scene = scene(world, opts, &sel, &slot, scale.as_ref());
    // The header as it will be drawn, with the widest possible force-line and arrow labels, so
    // that the space above the plot holds every line.
    let (title, sub) = header(
        world,
        opts,
        &scene,
        sel.len(),
        opts.force_width.unwrap_or(16.0),
        opts.arrow_length.unwrap_or(80.0),
    );
    let lines = header_lines(
        &title,
        &sub,
        &s,
        opts.width as f32 - header_x(&s) - 0.5 * s.label,
    );
    let legend = if opts.bonds { 2.6 * s.label } else { 0.0 };
    let (left, right, top, bottom) = (
        5.8 * s.label,
        if has_bar {
            8.5 * s.label
        } else {
            2.0 * s.label
        },
        header_height(&lines, &s),
        4.2 * s.label + legend,
    );
    let w = opts.width as f32;
    let avail_w = (w - left - right).max(50.0);
    let (dh, dv) = ((h1 - h0) as f32, (v1 - v0) as f32);
    let (height, ppm) = match opts.height {
        Some(hpx) => {
            let avail_h = (hpx as f32 - top - bottom).max(50.0);
            (hpx, (avail_w / dh).min(avail_h / dv))
        }
        None => {
            let mut ppm = avail_w / dh;
            let max_plot_h = 2.0 * w - top - bottom;
            if dv * ppm > max_plot_h {
                ppm = max_plot_h / dv;
            }
            let flat_extra = if dv * ppm < 10.0 * s.label && has_bar {
                5.5 * s.label
            } else {
                0.0
            };
            ((dv * ppm + top + bottom + flat_extra).ceil() as u32, ppm)
        }
    };
    let (pw, ph) = (dh * ppm, dv * ppm);
    let plot = Rect {
        x: left + 0.5 * (avail_w - pw),
        y: top,
        w: pw,
        h: ph,
    };
    let frame = Frame {
        width: opts.width,
        height,
        plot,
        h: Axis {
            lo: h0,
            hi: h1,
            p0: plot.x,
            p1: plot.x + pw,
        },
        v: Axis {
            lo: v0,
            hi: v1,
            p0: plot.y + ph,
            p1: plot.y,
        },
        px_per_m: ppm,
        scale,
        balls: sel.len(),
        contacts: 0,
        contacts_drawn: 0,
        force_px_per_n: 0.0,
        force_max: 0.0,
        bonds: 0,
        bonds_broken: 0,
        bond_width: 0.0,
        colorbar: None,
        arrow_px: 0.0,
        arrow_speed: 0.0,
        header: Vec::new(),
        header_x: 0.0,
        wall_labels: Vec::new(),
        bond_legend: None,
        domain_outline: None,
        images: 0,
    };
    Ok((frame, sel, slot, scene))
}

/// The colour scale of the field `def` over `values` (those of the balls in view): `range` when given,
/// else the finite values' range as the field's [`Span`] says, widened when flat. Stress
/// is one-signed from 0 (white: no load) while every ball is compressed; with tension somewhere
/// it is symmetric about 0 on a two-sided map, so an unloaded ball stays white either way.
pub(crate) fn field_scale(
    def: &FieldDef,
    values: impl Iterator<Item = Real>,
    range: Option<(Real, Real)>,
) -> Scale {
    let color_by = def.color_by;
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (mut lo, mut hi) = match range {
        Some(r) => r,
        None if !lo.is_finite() => (0.0, 1.0),
        None => match def.span {
            Span::Data => (lo, hi),
            Span::Symmetric => {
                let m = lo.abs().max(hi.abs());
                (-m, m)
            }
            Span::FromZero if color_by == ColorBy::Stress && lo < 0.0 => {
                let m = lo.abs().max(hi.abs());
                (-m, m)
            }
            Span::FromZero => (lo.min(0.0), hi),
        },
    };
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        (lo, hi) = if lo == 0.0 {
            (0.0, 1.0)
        } else {
            (lo - lo.abs() * 0.5, hi + hi.abs() * 0.5)
        };
    }
    let map = if color_by == ColorBy::Stress && lo < 0.0 {
        Colormap::StressSigned
    } else {
        def.map
    };
    Scale { lo, hi, map }
}

/// The legend of colour by group: each group present in `groups` once, in index order, with
/// its name and colour (shared by the pictures and the web page).
pub(crate) fn group_legend(
    world: &World,
    groups: impl Iterator<Item = u16>,
) -> Vec<(String, Rgba)> {
    let mut present: Vec<u16> = groups.collect();
    present.sort_unstable();
    present.dedup();
    present
        .iter()
        .map(|&g| {
            let name = world.groups().get(g as usize).cloned();
            (
                name.unwrap_or_else(|| g.to_string()),
                Colormap::category(g as usize),
            )
        })
        .collect()
}

/// Render a ball picture in `format`: the file's bytes and the frame.
pub fn render_balls(
    world: &World,
    opts: &BallsOptions,
    format: Format,
) -> IoResult<(Vec<u8>, Frame)> {
    if let Some((lo, hi)) = opts.range {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(IoError::Invalid(format!(
                "range {lo} {hi}: expected LO < HI"
            )));
        }
    }
    let f = field(world, opts)?;
    let (mut frame, sel, slot, scene) = layout(world, opts, f.as_ref())?;
    match format {
        Format::Png => {
            let mut c = Raster::new(frame.width, frame.height, Rgba(250, 250, 250, 255))
                .ok_or_else(|| IoError::Invalid("picture too large".into()))?;
            let t0 = std::time::Instant::now();
            draw(
                world,
                opts,
                &mut c,
                &mut frame,
                &sel,
                &slot,
                &scene,
                f.as_ref(),
                opts.cull,
            );
            let t1 = std::time::Instant::now();
            let png = c.png().map_err(IoError::Invalid)?;
            if std::env::var("BALLAST_PLOT_TIMING").is_ok() {
                eprintln!(
                    "draw {:.3} s, png {:.3} s",
                    (t1 - t0).as_secs_f64(),
                    t1.elapsed().as_secs_f64()
                );
            }
            Ok((png, frame))
        }
        Format::Svg => {
            let mut c = Svg::new(frame.width, frame.height, Rgba(250, 250, 250, 255));
            draw(
                world,
                opts,
                &mut c,
                &mut frame,
                &sel,
                &slot,
                &scene,
                f.as_ref(),
                false,
            );
            Ok((c.finish().into_bytes(), frame))
        }
    }
}

/// `plot balls ... file F`: render and write (PNG or SVG by extension, atomically).
pub fn plot_balls(world: &World, opts: &BallsOptions, path: &Path) -> IoResult<Frame> {
    let format = Format::from_path(path)?;
    let (bytes, frame) = render_balls(world, opts, format)?;
    write_picture(path, &bytes)?;
    Ok(frame)
}

#[cfg(test)]
mod tests {
    #[test]
    fn masses_take_their_prefix_on_the_gram() {
        use crate::plot::colormap::si_prefix;
        let (f, u) = si_prefix(1.1e-5, "kg");
        assert_eq!(u, "mg");
        assert!((1.1e-5 / f - 11.0).abs() < 1e-9);
        assert_eq!(si_prefix(2.0, "kg").1, "kg");
        assert_eq!(si_prefix(3e-3, "kg").1, "g");
        assert_eq!(si_prefix(3e-4, "kg").1, "mg", "0.3 g reads 300 mg");
        assert_eq!(si_prefix(5.0, "rad/s"), (1.0, "rad/s".to_string()));
    }
}
