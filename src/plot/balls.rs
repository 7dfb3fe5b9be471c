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
use crate::io::fields::{displacement, mean_stress, scene_box, speed, wall_outline};
use crate::io::{IoError, IoResult};
use std::path::Path;

/// What colours the balls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorBy {
    /// Mean stress, Pa (darker = more compressed).
    Stress,
    /// Speed, m/s.
    Velocity,
    /// Radius, m.
    Radius,
    /// Displacement from the reference positions, m.
    Displacement,
    /// Group (one colour per group, with a legend).
    Group,
    /// One neutral colour.
    Uniform,
}

impl ColorBy {
    /// From a keyword: stress, velocity, radius, displacement, group, none.
    pub fn parse(s: &str) -> IoResult<ColorBy> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "stress" => ColorBy::Stress,
            "velocity" | "speed" => ColorBy::Velocity,
            "radius" => ColorBy::Radius,
            "displacement" => ColorBy::Displacement,
            "group" => ColorBy::Group,
            "none" | "uniform" => ColorBy::Uniform,
            _ => {
                return Err(IoError::Invalid(format!(
                    "unknown color-by '{s}' (expected stress, velocity, radius, displacement, group or none)"
                )))
            }
        })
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
    /// Contact lines drawn.
    pub contacts: usize,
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

/// A per-ball field with its name, SI unit and colour map.
pub(crate) struct Field {
    /// One value per ball (dense index order), in `unit`.
    pub values: Vec<Real>,
    /// What it is, for the colour bar.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Colour map.
    pub map: Colormap,
}

/// The field `opts.color_by` names (`None` for group and uniform colouring).
pub(crate) fn field(world: &World, opts: &BallsOptions) -> IoResult<Option<Field>> {
    Ok(Some(match opts.color_by {
        ColorBy::Stress => Field {
            values: mean_stress(world),
            name: "mean stress",
            unit: "Pa",
            map: Colormap::Stress,
        },
        ColorBy::Velocity => Field {
            values: speed(world),
            name: "speed",
            unit: "m/s",
            map: Colormap::Speed,
        },
        ColorBy::Radius => Field {
            values: world.balls.radius.clone(),
            name: "radius",
            unit: "m",
            map: Colormap::Viridis,
        },
        ColorBy::Displacement => {
            let r = opts.reference.as_ref().ok_or_else(|| {
                IoError::Invalid(
                    "color-by displacement needs reference positions: run `plot reference` first"
                        .into(),
                )
            })?;
            Field {
                values: displacement(world, r),
                name: "displacement",
                unit: "m",
                map: Colormap::Displacement,
            }
        }
        ColorBy::Group | ColorBy::Uniform => return Ok(None),
    }))
}

/// Draw the picture on any canvas of the frame's size; see [`layout`] for the frame.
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

fn draw(
    world: &World,
    opts: &BallsOptions,
    c: &mut dyn Canvas,
    frame: &mut Frame,
    sel: &[usize],
    field: Option<&Field>,
    cull: bool,
) {
    let s = Sizes::for_width(frame.width);
    let b = &world.balls;
    let (ha, va, da, near) = opts.view.axes();
    let plot = frame.plot;
    c.rect(plot, Some(WHITE), None);
    c.clip(Some(plot));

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
    let median_r = {
        let mut r = radii_px.clone();
        r.sort_by(f32::total_cmp);
        r.get(r.len() / 2).copied().unwrap_or(4.0)
    };

    // Raster pictures leave out what nearer balls hide (most of a thick pack seen through).
    let hidden = if cull {
        let pos_px: Vec<(f32, f32)> = sel
            .iter()
            .map(|&i| frame.to_px(b.pos[i][ha], b.pos[i][va]))
            .collect();
        let depth: Vec<Real> = sel.iter().map(|&i| near * b.pos[i][da]).collect();
        hidden_balls(&pos_px, &radii_px, &depth, &plot)
    } else {
        vec![false; sel.len()]
    };

    // Contacts among the selected balls: slot in `sel` of each ball (u32::MAX: not selected).
    let mut slot = vec![u32::MAX; b.len()];
    for (k, &i) in sel.iter().enumerate() {
        slot[i] = k as u32;
    }
    let is_hidden = |i: usize| slot[i] != u32::MAX && hidden[slot[i] as usize];
    struct Line {
        a: (f32, f32),
        b: (f32, f32),
        f: Real,
        depth: Real,
    }
    let mut lines: Vec<Line> = Vec::new();
    if opts.forces {
        for ct in world.contacts() {
            let a = ct.ball1;
            if slot[a] == u32::MAX {
                continue;
            }
            let (end, depth) = match ct.other {
                Other::Ball(j) => {
                    if slot[j] == u32::MAX || (is_hidden(a) && is_hidden(j)) {
                        continue;
                    }
                    let dist = b.radius[a] + b.radius[j] - ct.overlap;
                    (
                        b.pos[a] - ct.normal * dist,
                        (near * b.pos[a][da]).max(near * b.pos[j][da]),
                    )
                }
                Other::Wall(_) => {
                    if is_hidden(a) {
                        continue;
                    }
                    (
                        b.pos[a] - ct.normal * (b.radius[a] - ct.overlap),
                        near * b.pos[a][da],
                    )
                }
            };
            if ct.force_normal <= 0.0 {
                continue;
            }
            lines.push(Line {
                a: frame.to_px(b.pos[a][ha], b.pos[a][va]),
                b: frame.to_px(end[ha], end[va]),
                f: ct.force_normal,
                depth,
            });
        }
    }
    let fmax = opts
        .force_max
        .unwrap_or_else(|| lines.iter().map(|l| l.f).fold(0.0, Real::max));
    let wmax = opts
        .force_width
        .unwrap_or((0.8 * median_r).clamp(1.5, 16.0));
    frame.force_max = fmax;
    frame.force_px_per_n = if fmax > 0.0 { wmax / fmax as f32 } else { 0.0 };
    frame.contacts = lines.len();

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
        let segs = world.bonds.segments(b, &world.domain);
        for (bd, sg) in world.bonds.list.iter().zip(&segs) {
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
    frame.bonds_broken = bond_lines.iter().filter(|l| l.broken).count();
    frame.bonds = bond_lines.len() - frame.bonds_broken;

    // Velocity arrows.
    let vmax = if opts.velocity {
        sel.iter()
            .map(|&i| (b.vel[i][ha].powi(2) + b.vel[i][va].powi(2)).sqrt())
            .fold(0.0, Real::max)
    } else {
        0.0
    };
    let alen = opts
        .arrow_length
        .unwrap_or((3.0 * median_r).clamp(10.0, 80.0));

    // Painter's order: (depth, kind, index); kind 0 ball, 1 its arrow, 2 contact line, 3 bond.
    let mut order: Vec<(Real, u8, u32)> = Vec::with_capacity(
        sel.len() * if opts.velocity { 2 } else { 1 } + lines.len() + bond_lines.len(),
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
    for (k, l) in lines.iter().enumerate() {
        order.push((l.depth, 2, k as u32));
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
                c.disc(x, y, r, fill, outline);
            }
            1 => {
                let i = sel[k];
                let (vh, vv) = (b.vel[i][ha], b.vel[i][va]);
                let v = (vh * vh + vv * vv).sqrt();
                if vmax <= 0.0 || v <= 0.0 {
                    continue;
                }
                let len = alen * (v / vmax) as f32;
                if len < 1.5 {
                    continue;
                }
                let (x, y) = frame.to_px(b.pos[i][ha], b.pos[i][va]);
                let (ux, uy) = ((vh / v) as f32, -(vv / v) as f32);
                arrow(c, x, y, ux, uy, len, (0.1 * median_r).clamp(1.0, 3.0), INK);
            }
            2 => {
                let l = &lines[k];
                let w = frame.force_px_per_n * l.f as f32;
                if w >= 0.05 {
                    c.line(l.a.0, l.a.1, l.b.0, l.b.1, w, chain_color);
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

    // Walls (over the balls: they bound the view).
    if opts.walls {
        for w in 0..world.walls.len() {
            let wall = &world.walls[w];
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
                let ts = 0.85 * s.tick;
                let (lx, ly) = if vertical {
                    let x = if mx - plot.x < 0.5 * plot.w {
                        mx + 1.1 * ts
                    } else {
                        mx - 0.5 * ts
                    };
                    (x, my)
                } else {
                    let y = if my - plot.y > 0.5 * plot.h {
                        my - 0.5 * ts
                    } else {
                        my + 1.2 * ts
                    };
                    (mx, y)
                };
                c.text(
                    lx,
                    ly,
                    ts,
                    Align::Middle,
                    vertical,
                    &wall.name,
                    Rgba(90, 90, 90, 255),
                );
            } else {
                c.polygon(
                    &poly,
                    Some(Rgba(120, 120, 120, 40)),
                    Some((wc, 1.5 * s.line)),
                );
            }
        }
    }
    if opts.bonds {
        bond_legend(c, plot.x + 0.6 * s.label, plot.y + 0.6 * s.label, frame, &s);
    }
    c.clip(None);

    // Frame, axes, colour bar, title.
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
            draw_colorbar(c, r, &sc, f.name, f.unit, &s);
        }
        _ if opts.color_by == ColorBy::Group => {
            let mut present: Vec<u16> = sel.iter().map(|&i| b.group[i]).collect();
            present.sort_unstable();
            present.dedup();
            let items: Vec<(String, Rgba)> = present
                .iter()
                .map(|&g| {
                    (
                        world
                            .groups
                            .get(g as usize)
                            .cloned()
                            .unwrap_or_else(|| g.to_string()),
                        Colormap::category(g as usize),
                    )
                })
                .collect();
            draw_legend(c, legend_x, plot.y, &items, false, &s);
        }
        _ => {}
    }
    let what = match opts.color_by {
        ColorBy::Stress => "Mean stress",
        ColorBy::Velocity => "Speed",
        ColorBy::Radius => "Radius",
        ColorBy::Displacement => "Displacement",
        ColorBy::Group => "Groups",
        ColorBy::Uniform => "Balls",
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
        si(world.time, "s"),
        world.step,
        frame.balls
    );
    if opts.forces {
        sub.push_str(&format!(
            ", {} contacts; line width {:.0} px = {} normal force",
            frame.contacts,
            wmax,
            si(fmax, "N")
        ));
    }
    if opts.bonds {
        sub.push_str(&format!(
            "; bonds: {} intact, {} broken",
            frame.bonds, frame.bonds_broken
        ));
    }
    if opts.velocity && vmax > 0.0 {
        sub.push_str(&format!("; longest arrow {}", si(vmax, "m/s")));
    }
    c.text(
        plot.x,
        1.25 * s.title,
        s.title,
        Align::Start,
        false,
        &title,
        INK,
    );
    c.text(
        plot.x,
        1.25 * s.title + 1.3 * s.label,
        s.label,
        Align::Start,
        false,
        &sub,
        Rgba(80, 80, 80, 255),
    );
}

fn arrow(c: &mut dyn Canvas, x: f32, y: f32, ux: f32, uy: f32, len: f32, w: f32, col: Rgba) {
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

/// The bond legend in the plot's corner at (x, y): a solid and a dashed sample with counts.
fn bond_legend(c: &mut dyn Canvas, x: f32, y: f32, frame: &Frame, s: &Sizes) {
    let items = [
        (format!("intact bond ({})", frame.bonds), false, BOND_INTACT),
        (
            format!("broken bond ({})", frame.bonds_broken),
            true,
            BOND_BROKEN,
        ),
    ];
    let row = 1.35 * s.label;
    let sample = 3.0 * s.label;
    let w = items
        .iter()
        .map(|(n, _, _)| text_width(n, s.label))
        .fold(0.0, f32::max)
        + sample
        + 1.4 * s.label;
    let h = row * items.len() as f32 + 0.5 * s.label;
    c.rect(
        Rect { x, y, w, h },
        Some(Rgba(255, 255, 255, 230)),
        Some((Rgba(160, 160, 160, 255), s.line * 0.7)),
    );
    for (k, (name, broken, col)) in items.iter().enumerate() {
        let cy = y + 0.25 * s.label + row * (k as f32 + 0.5);
        let (p, q) = ((x + 0.4 * s.label, cy), (x + 0.4 * s.label + sample, cy));
        if *broken {
            dashed(c, p, q, frame.bond_width, *col);
        } else {
            c.line(p.0, p.1, q.0, q.1, frame.bond_width, *col);
        }
        c.text(
            q.0 + 0.6 * s.label,
            cy + 0.36 * s.label,
            s.label,
            Align::Start,
            false,
            name,
            INK,
        );
    }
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
    (t0 <= t1).then(|| {
        (
            (p.0 + t0 * dx, p.1 + t0 * dy),
            (p.0 + t1 * dx, p.1 + t1 * dy),
        )
    })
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

/// Pick the balls in view and lay out the picture.
fn layout(
    world: &World,
    opts: &BallsOptions,
    field: Option<&Field>,
) -> IoResult<(Frame, Vec<usize>)> {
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
    let b = &world.balls;
    let (ha, va, da, _) = opts.view.axes();
    let sel: Vec<usize> = (0..b.len())
        .filter(|&i| match opts.slice {
            Some((lo, hi)) => b.pos[i][da] >= lo && b.pos[i][da] <= hi,
            None => true,
        })
        .collect();
    // Extent: the balls in view, else the scene box.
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
    let pad = 0.03 * (h1 - h0).max(v1 - v0).max(1e-12);
    let (h0, h1, v0, v1) = (h0 - pad, h1 + pad, v0 - pad, v1 + pad);
    let s = Sizes::for_width(opts.width);
    let has_bar = field.is_some() || opts.color_by == ColorBy::Group;
    let (left, right, top, bottom) = (
        5.8 * s.label,
        if has_bar {
            8.5 * s.label
        } else {
            2.0 * s.label
        },
        3.9 * s.title,
        4.2 * s.label,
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
    let scale = field.map(|f| {
        field_scale(
            f,
            opts.color_by,
            sel.iter().map(|&i| f.values[i]),
            opts.range,
        )
    });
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
        force_px_per_n: 0.0,
        force_max: 0.0,
        bonds: 0,
        bonds_broken: 0,
        bond_width: 0.0,
        colorbar: None,
    };
    Ok((frame, sel))
}

/// The colour scale of `field` over `values` (those of the balls in view): `range` when
/// given, else the finite values' range (from 0 unless colouring by radius), widened when flat.
pub(crate) fn field_scale(
    field: &Field,
    color_by: ColorBy,
    values: impl Iterator<Item = Real>,
    range: Option<(Real, Real)>,
) -> Scale {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    let (mut lo, mut hi) = match range {
        Some(r) => r,
        None if !lo.is_finite() => (0.0, 1.0),
        None => match color_by {
            ColorBy::Radius => (lo, hi),
            _ => (lo.min(0.0), hi),
        },
    };
    if !(hi > lo) {
        (lo, hi) = if lo == 0.0 {
            (0.0, 1.0)
        } else {
            (lo - lo.abs() * 0.5, hi + hi.abs() * 0.5)
        };
    }
    Scale {
        lo,
        hi,
        map: field.map,
    }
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
    let (mut frame, sel) = layout(world, opts, f.as_ref())?;
    match format {
        Format::Png => {
            let mut c = Raster::new(frame.width, frame.height, Rgba(250, 250, 250, 255))
                .ok_or_else(|| IoError::Invalid("picture too large".into()))?;
            let t0 = std::time::Instant::now();
            draw(world, opts, &mut c, &mut frame, &sel, f.as_ref(), opts.cull);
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
            draw(world, opts, &mut c, &mut frame, &sel, f.as_ref(), false);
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
