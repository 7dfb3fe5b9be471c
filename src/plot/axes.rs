//! Axes with ticks and labels, colour bars, legends: shared by every picture.

use super::canvas::{text_width, Align, Canvas, Rect};
use super::colormap::{format_ticks, si_prefix, ticks, Rgba, Scale};

/// Text sizes of a picture, px (scaled with its width).
#[derive(Clone, Copy, Debug)]
pub struct Sizes {
    /// Title.
    pub title: f32,
    /// Axis labels, legend.
    pub label: f32,
    /// Tick labels.
    pub tick: f32,
    /// Line width of frames and ticks.
    pub line: f32,
}

impl Sizes {
    /// Sizes for a picture `width` px wide (22 px labels at 1600 px).
    pub fn for_width(width: u32) -> Sizes {
        let k = (width as f32 / 1600.0).clamp(0.35, 4.0);
        Sizes {
            title: 28.0 * k,
            label: 22.0 * k,
            tick: 19.0 * k,
            line: (1.6 * k).max(1.0),
        }
    }
}

/// Axis frame colour.
pub const INK: Rgba = Rgba(40, 40, 40, 255);
/// Grid line colour.
pub const GRID: Rgba = Rgba(225, 225, 225, 255);

/// A linear axis: data range mapped onto pixels.
#[derive(Clone, Copy, Debug)]
pub struct Axis {
    /// Data value at the start (left or bottom).
    pub lo: f64,
    /// Data value at the end.
    pub hi: f64,
    /// Pixel of `lo`.
    pub p0: f32,
    /// Pixel of `hi`.
    pub p1: f32,
}

impl Axis {
    /// Pixel of a data value.
    #[inline]
    pub fn px(&self, v: f64) -> f32 {
        let t = if self.hi > self.lo {
            (v - self.lo) / (self.hi - self.lo)
        } else {
            0.5
        };
        self.p0 + (self.p1 - self.p0) * t as f32
    }
}

/// Draw a frame around `plot`, ticks and tick labels on the bottom (`x`) and left (`y`) axes,
/// grid lines when `grid`, and the axis labels `xlabel`/`ylabel` (each with its SI unit; the
/// values are shown with an SI prefix chosen from the range).
#[allow(clippy::too_many_arguments)]
pub fn draw_axes(
    c: &mut dyn Canvas,
    plot: Rect,
    x: &Axis,
    y: &Axis,
    xlabel: (&str, &str),
    ylabel: (&str, &str),
    s: &Sizes,
    grid: bool,
) {
    let nx = ((plot.w / (7.0 * s.tick)) as usize).clamp(2, 10);
    let ny = ((plot.h / (3.5 * s.tick)) as usize).clamp(2, 10);
    let (fx, ux) = si_prefix(x.lo.abs().max(x.hi.abs()), xlabel.1);
    let (fy, uy) = si_prefix(y.lo.abs().max(y.hi.abs()), ylabel.1);
    let tx: Vec<f64> = ticks(x.lo / fx, x.hi / fx, nx);
    let ty: Vec<f64> = ticks(y.lo / fy, y.hi / fy, ny);
    let lx = format_ticks(&tx);
    let ly = format_ticks(&ty);
    let tl = 0.45 * s.tick;
    if grid {
        for &v in &tx {
            let p = x.px(v * fx);
            c.line(p, plot.y, p, plot.y + plot.h, s.line * 0.6, GRID);
        }
        for &v in &ty {
            let p = y.px(v * fy);
            c.line(plot.x, p, plot.x + plot.w, p, s.line * 0.6, GRID);
        }
    }
    for (v, l) in tx.iter().zip(&lx) {
        let p = x.px(v * fx);
        c.line(p, plot.y + plot.h, p, plot.y + plot.h + tl, s.line, INK);
        c.text(
            (p, plot.y + plot.h + tl + 1.05 * s.tick),
            s.tick,
            Align::Middle,
            false,
            l,
            INK,
        );
    }
    let mut widest: f32 = 0.0;
    for (v, l) in ty.iter().zip(&ly) {
        let p = y.px(v * fy);
        c.line(plot.x - tl, p, plot.x, p, s.line, INK);
        c.text(
            (plot.x - tl - 0.3 * s.tick, p + 0.36 * s.tick),
            s.tick,
            Align::End,
            false,
            l,
            INK,
        );
        widest = widest.max(text_width(l, s.tick));
    }
    c.rect(plot, None, Some((INK, s.line)));
    let with_unit = |name: &str, u: &str| {
        if u.is_empty() || u == "-" {
            name.to_string()
        } else {
            format!("{name} [{u}]")
        }
    };
    // An empty name draws no axis title (the unit still scales the ticks).
    if !xlabel.0.is_empty() {
        c.text(
            (plot.x + 0.5 * plot.w, plot.y + plot.h + tl + 2.5 * s.tick),
            s.label,
            Align::Middle,
            false,
            &with_unit(xlabel.0, &ux),
            INK,
        );
    }
    c.text(
        (plot.x - tl - widest - 0.75 * s.label, plot.y + 0.5 * plot.h),
        s.label,
        Align::Middle,
        true,
        &with_unit(ylabel.0, &uy),
        INK,
    );
}

/// A colour bar in `r` for `scale`, ticks on the right (vertical) or below (horizontal), and
/// its label `name [unit]` (SI prefix from the range).
pub fn draw_colorbar(
    c: &mut dyn Canvas,
    r: Rect,
    scale: &Scale,
    name: &str,
    unit: &str,
    s: &Sizes,
) {
    let vertical = r.h >= r.w;
    let n = 64;
    for k in 0..n {
        let t0 = k as f32 / n as f32;
        let t1 = (k + 1) as f32 / n as f32;
        let col = scale.map.at((k as f64 + 0.5) / n as f64);
        let cell = if vertical {
            Rect {
                x: r.x,
                y: r.y + r.h * (1.0 - t1),
                w: r.w,
                h: r.h * (t1 - t0) + 0.6,
            }
        } else {
            Rect {
                x: r.x + r.w * t0,
                y: r.y,
                w: r.w * (t1 - t0) + 0.6,
                h: r.h,
            }
        };
        c.rect(cell, Some(col), None);
    }
    c.rect(r, None, Some((INK, s.line)));
    let (f, u) = si_prefix(scale.lo.abs().max(scale.hi.abs()), unit);
    let tv = ticks(scale.lo / f, scale.hi / f, 5);
    let labels = format_ticks(&tv);
    let axis = if vertical {
        Axis {
            lo: scale.lo,
            hi: scale.hi,
            p0: r.y + r.h,
            p1: r.y,
        }
    } else {
        Axis {
            lo: scale.lo,
            hi: scale.hi,
            p0: r.x,
            p1: r.x + r.w,
        }
    };
    let tl = 0.4 * s.tick;
    let mut widest: f32 = 0.0;
    for (v, l) in tv.iter().zip(&labels) {
        let p = axis.px(v * f);
        if vertical {
            c.line(r.x + r.w, p, r.x + r.w + tl, p, s.line, INK);
            c.text(
                (r.x + r.w + tl + 0.25 * s.tick, p + 0.36 * s.tick),
                s.tick,
                Align::Start,
                false,
                l,
                INK,
            );
            widest = widest.max(text_width(l, s.tick));
        } else {
            c.line(p, r.y + r.h, p, r.y + r.h + tl, s.line, INK);
            c.text(
                (p, r.y + r.h + tl + 1.0 * s.tick),
                s.tick,
                Align::Middle,
                false,
                l,
                INK,
            );
        }
    }
    let label = if u.is_empty() || u == "-" {
        name.to_string()
    } else {
        format!("{name} [{u}]")
    };
    if vertical {
        c.text(
            (
                r.x + r.w + tl + widest + 0.6 * s.tick + 0.8 * s.label,
                r.y + 0.5 * r.h,
            ),
            s.label,
            Align::Middle,
            true,
            &label,
            INK,
        );
    } else {
        c.text(
            (r.x + 0.5 * r.w, r.y + r.h + tl + 2.3 * s.tick),
            s.label,
            Align::Middle,
            false,
            &label,
            INK,
        );
    }
}

/// A legend box of coloured swatches (line or disc) and names, top-left at (x, y). Returns
/// its height.
pub fn draw_legend(
    c: &mut dyn Canvas,
    x: f32,
    y: f32,
    items: &[(String, Rgba)],
    lines: bool,
    s: &Sizes,
) -> f32 {
    if items.is_empty() {
        return 0.0;
    }
    let row = 1.35 * s.label;
    let w = items
        .iter()
        .map(|(n, _)| text_width(n, s.label))
        .fold(0.0, f32::max)
        + 3.2 * s.label;
    let h = row * items.len() as f32 + 0.5 * s.label;
    c.rect(
        Rect { x, y, w, h },
        Some(Rgba(255, 255, 255, 230)),
        Some((Rgba(160, 160, 160, 255), s.line * 0.7)),
    );
    for (k, (name, col)) in items.iter().enumerate() {
        let cy = y + 0.25 * s.label + row * (k as f32 + 0.5);
        if lines {
            c.line(
                x + 0.4 * s.label,
                cy,
                x + 2.0 * s.label,
                cy,
                2.2 * s.line,
                *col,
            );
        } else {
            c.disc(
                x + 1.2 * s.label,
                cy,
                0.45 * s.label,
                *col,
                Some((INK, 1.0)),
            );
        }
        c.text(
            (x + 2.5 * s.label, cy + 0.36 * s.label),
            s.label,
            Align::Start,
            false,
            name,
            INK,
        );
    }
    h
}
