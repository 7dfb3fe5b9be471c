//! Line charts. History charts (`plot history H... file F`): one panel per unit, stacked over
//! a shared time (or step) axis, each with its own y axis, units and legend. x–y charts
//! ([`plot_xy`], Rhai's `plot_xy`): lines with markers and optional error bars.

use super::axes::{draw_axes, draw_legend, Axis, Sizes, INK};
use super::canvas::{Align, Canvas, Raster, Rect, Svg};
use super::colormap::{Colormap, Rgba, WHITE};
use super::{write_picture, Format};
use crate::io::history::{Histories, History, Quantity};
use crate::io::{IoError, IoResult};
use std::path::Path;

/// Options of a history chart.
#[derive(Clone, Debug)]
pub struct ChartOptions {
    /// Picture width, px.
    pub width: u32,
    /// Picture height, px (`None`: 900 px for one panel, 500 px more for each further one).
    pub height: Option<u32>,
    /// Title (`None`: the history names).
    pub title: Option<String>,
    /// Horizontal axis: model time (true) or step (false).
    pub x_time: bool,
    /// Logarithmic y axes (`None`: for panels of the unbalanced-force ratio only).
    pub log_y: Option<bool>,
}

impl Default for ChartOptions {
    fn default() -> Self {
        ChartOptions {
            width: 1600,
            height: None,
            title: None,
            x_time: true,
            log_y: None,
        }
    }
}

struct Panel<'a> {
    unit: String,
    series: Vec<(&'a History, Rgba)>,
    log: bool,
}

fn draw(c: &mut dyn Canvas, hist: &[&History], opts: &ChartOptions, width: u32, height: u32) {
    let s = Sizes::for_width(width);
    // Panels by unit, in the order the histories were named.
    let mut panels: Vec<Panel> = Vec::new();
    for (k, h) in hist.iter().enumerate() {
        let col = Colormap::category(k);
        match panels.iter_mut().find(|p| p.unit == h.unit()) {
            Some(p) => p.series.push((h, col)),
            None => panels.push(Panel {
                unit: h.unit().to_string(),
                series: vec![(h, col)],
                log: false,
            }),
        }
    }
    for p in &mut panels {
        let all_positive = p
            .series
            .iter()
            .all(|(h, _)| h.values.iter().filter(|v| v.is_finite()).all(|&v| v > 0.0));
        let auto = p
            .series
            .iter()
            .all(|(h, _)| h.quantity == Quantity::Unbalanced);
        p.log = opts.log_y.unwrap_or(auto) && all_positive;
    }
    let xs = |h: &History| -> Vec<f64> {
        if opts.x_time {
            h.times.clone()
        } else {
            h.steps.iter().map(|&s| s as f64).collect()
        }
    };
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    for h in hist {
        for x in xs(h) {
            x0 = x0.min(x);
            x1 = x1.max(x);
        }
    }
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        (x0, x1) = if x0.is_finite() {
            (x0 - 0.5, x0 + 0.5)
        } else {
            (0.0, 1.0)
        };
    }
    let (left, right, top, bottom) = (7.5 * s.label, 2.0 * s.label, 3.2 * s.title, 4.6 * s.label);
    let gap = 3.2 * s.label;
    let n = panels.len().max(1) as f32;
    let ph = ((height as f32 - top - bottom - gap * (n - 1.0)) / n).max(40.0);
    let pw = width as f32 - left - right;
    let title = opts.title.clone().unwrap_or_else(|| {
        let names: Vec<&str> = hist.iter().map(|h| h.name.as_str()).collect();
        format!("History: {}", names.join(", "))
    });
    c.text(
        (left, 1.3 * s.title),
        s.title,
        Align::Start,
        false,
        &title,
        INK,
    );
    for (k, p) in panels.iter().enumerate() {
        let plot = Rect {
            x: left,
            y: top + k as f32 * (ph + gap),
            w: pw,
            h: ph,
        };
        c.rect(plot, Some(WHITE), None);
        let tf = |v: f64| if p.log { v.log10() } else { v };
        let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (h, _) in &p.series {
            for &v in &h.values {
                if v.is_finite() && (!p.log || v > 0.0) {
                    y0 = y0.min(tf(v));
                    y1 = y1.max(tf(v));
                }
            }
        }
        if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
            (y0, y1) = if y0.is_finite() {
                (
                    y0 - 0.5 * y0.abs().max(1e-30),
                    y1 + 0.5 * y1.abs().max(1e-30),
                )
            } else {
                (0.0, 1.0)
            };
        }
        let pad = 0.05 * (y1 - y0);
        let (y0, y1) = (y0 - pad, y1 + pad);
        let xa = Axis {
            lo: x0,
            hi: x1,
            p0: plot.x,
            p1: plot.x + plot.w,
        };
        let ya = Axis {
            lo: y0,
            hi: y1,
            p0: plot.y + plot.h,
            p1: plot.y,
        };
        c.clip(Some(plot));
        for (h, col) in &p.series {
            let x = xs(h);
            let mut run: Vec<(f32, f32)> = Vec::new();
            for (xv, &v) in x.iter().zip(&h.values) {
                if v.is_finite() && (!p.log || v > 0.0) {
                    run.push((xa.px(*xv), ya.px(tf(v))));
                } else {
                    c.polyline(&run, 2.2 * s.line, *col);
                    run.clear();
                }
            }
            if run.len() == 1 {
                c.disc(run[0].0, run[0].1, 2.0 * s.line, *col, None);
            }
            c.polyline(&run, 2.2 * s.line, *col);
        }
        c.clip(None);
        let xname = if opts.x_time {
            ("time", "s")
        } else {
            ("step", "-")
        };
        let last = k + 1 == panels.len();
        let yname = if p.log {
            format!("log10 {}", panel_name(p))
        } else {
            panel_name(p)
        };
        let yunit = if p.log { "" } else { p.unit.as_str() };
        if last {
            draw_axes(c, plot, &xa, &ya, xname, (&yname, yunit), &s, true);
        } else {
            // Ticks on x, but the axis name only under the last panel.
            draw_axes(c, plot, &xa, &ya, ("", xname.1), (&yname, yunit), &s, true);
        }
        let items: Vec<(String, Rgba)> = p
            .series
            .iter()
            .map(|(h, col)| (legend_name(h), *col))
            .collect();
        let lw = items
            .iter()
            .map(|(n, _)| super::canvas::text_width(n, s.label))
            .fold(0.0, f32::max)
            + 3.6 * s.label;
        draw_legend(
            c,
            plot.x + plot.w - lw - 0.5 * s.label,
            plot.y + 0.5 * s.label,
            &items,
            true,
            &s,
        );
    }
}

fn panel_name(p: &Panel) -> String {
    if p.series.len() == 1 {
        p.series[0].0.name.clone()
    } else {
        match p.unit.as_str() {
            "Pa" => "stress".into(),
            "m" => "position".into(),
            "m/s" => "velocity".into(),
            "N" => "force".into(),
            "s" => "time".into(),
            "J" => "energy".into(),
            _ => "value".into(),
        }
    }
}

fn legend_name(h: &History) -> String {
    format!("{} ({})", h.name, h.quantity.describe())
}

/// Render a chart of the named histories (all when empty).
pub fn render_history(
    histories: &Histories,
    names: &[&str],
    opts: &ChartOptions,
    format: Format,
) -> IoResult<Vec<u8>> {
    let chosen = histories.choose(names)?;
    if chosen.is_empty() {
        return Err(IoError::Invalid(
            "plot history: there are no histories (`history add` records one)".into(),
        ));
    }
    if opts.width < 200 || opts.width > 20000 {
        return Err(IoError::Invalid(format!(
            "picture width {} px: expected 200 to 20000",
            opts.width
        )));
    }
    let mut units: Vec<&str> = chosen.iter().map(|h| h.unit()).collect();
    units.dedup();
    let panels = {
        let mut u: Vec<&str> = Vec::new();
        for h in &chosen {
            if !u.contains(&h.unit()) {
                u.push(h.unit());
            }
        }
        u.len() as u32
    };
    let k = opts.width as f32 / 1600.0;
    let height = opts
        .height
        .unwrap_or(((900.0 + 500.0 * (panels.saturating_sub(1)) as f32) * k) as u32)
        .clamp(100, 20000);
    match format {
        Format::Png => {
            let mut c = Raster::new(opts.width, height, Rgba(250, 250, 250, 255))
                .ok_or_else(|| IoError::Invalid("picture too large".into()))?;
            draw(&mut c, &chosen, opts, opts.width, height);
            c.png().map_err(IoError::Invalid)
        }
        Format::Svg => {
            let mut c = Svg::new(opts.width, height, Rgba(250, 250, 250, 255));
            draw(&mut c, &chosen, opts, opts.width, height);
            Ok(c.finish().into_bytes())
        }
    }
}

/// `plot history H... file F`.
pub fn plot_history(
    histories: &Histories,
    names: &[&str],
    opts: &ChartOptions,
    path: &Path,
) -> IoResult<()> {
    let format = Format::from_path(path)?;
    let bytes = render_history(histories, names, opts, format)?;
    write_picture(path, &bytes)
}

/// One line of an x–y chart, with optional error bars.
#[derive(Clone, Debug, Default)]
pub struct XySeries {
    /// Legend entry.
    pub name: String,
    /// Abscissae, in the unit of the x axis.
    pub x: Vec<f64>,
    /// Ordinates, in the unit of the y axis (as many as `x`).
    pub y: Vec<f64>,
    /// Bottom of each point's error bar, in the unit of the y axis (empty: no bars).
    pub lo: Vec<f64>,
    /// Top of each point's error bar, in the unit of the y axis (empty: no bars).
    pub hi: Vec<f64>,
}

/// An x–y line chart with markers (Rhai's `plot_xy`), e.g. force against slot width.
#[derive(Clone, Debug)]
pub struct XyChart {
    /// Title above the plot.
    pub title: String,
    /// Name of the x quantity.
    pub xlabel: String,
    /// Unit of the x quantity (`-`: none).
    pub xunit: String,
    /// Name of the y quantity.
    pub ylabel: String,
    /// Unit of the y quantity (`-`: none).
    pub yunit: String,
    /// Bottom of the y axis, in its unit (`None`: from the data).
    pub ymin: Option<f64>,
    /// Picture width, px.
    pub width: u32,
    /// Picture height, px.
    pub height: u32,
    /// The lines, each in its own colour.
    pub series: Vec<XySeries>,
}

impl Default for XyChart {
    fn default() -> Self {
        XyChart {
            title: String::new(),
            xlabel: "x".into(),
            xunit: "-".into(),
            ylabel: "y".into(),
            yunit: "-".into(),
            ymin: None,
            width: 1600,
            height: 1000,
            series: Vec::new(),
        }
    }
}

fn draw_xy(c: &mut dyn Canvas, chart: &XyChart) {
    let (width, height, series) = (chart.width, chart.height, &chart.series);
    let s = Sizes::for_width(width);
    let (left, right, top, bottom) = (7.5 * s.label, 2.0 * s.label, 3.2 * s.title, 4.6 * s.label);
    let plot = Rect {
        x: left,
        y: top,
        w: width as f32 - left - right,
        h: height as f32 - top - bottom,
    };
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for se in series {
        for (k, (&x, &y)) in se.x.iter().zip(&se.y).enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(se.lo.get(k).copied().unwrap_or(y).min(y));
            y1 = y1.max(se.hi.get(k).copied().unwrap_or(y).max(y));
        }
    }
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        (x0, x1) = if x0.is_finite() {
            (x0 - 0.5, x0 + 0.5)
        } else {
            (0.0, 1.0)
        };
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        (y0, y1) = if y0.is_finite() {
            (
                y0 - 0.5 * y0.abs().max(1e-30),
                y1 + 0.5 * y1.abs().max(1e-30),
            )
        } else {
            (0.0, 1.0)
        };
    }
    let (px, py) = (0.04 * (x1 - x0), 0.06 * (y1 - y0));
    let xa = Axis {
        lo: x0 - px,
        hi: x1 + px,
        p0: plot.x,
        p1: plot.x + plot.w,
    };
    let ya = Axis {
        lo: chart.ymin.unwrap_or(y0 - py),
        hi: y1 + py,
        p0: plot.y + plot.h,
        p1: plot.y,
    };
    c.rect(plot, Some(WHITE), None);
    c.text(
        (left, 1.3 * s.title),
        s.title,
        Align::Start,
        false,
        &chart.title,
        INK,
    );
    c.clip(Some(plot));
    let mut items = Vec::new();
    for (k, se) in series.iter().enumerate() {
        let col = Colormap::category(k);
        let pts: Vec<(f32, f32)> =
            se.x.iter()
                .zip(&se.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| (xa.px(x), ya.px(y)))
                .collect();
        for (j, (&x, _)) in se.x.iter().zip(&se.y).enumerate() {
            if let (Some(&l), Some(&h)) = (se.lo.get(j), se.hi.get(j)) {
                if l.is_finite() && h.is_finite() {
                    let p = xa.px(x);
                    c.line(p, ya.px(l), p, ya.px(h), 1.6 * s.line, col);
                    c.line(
                        p - 0.3 * s.label,
                        ya.px(l),
                        p + 0.3 * s.label,
                        ya.px(l),
                        1.6 * s.line,
                        col,
                    );
                    c.line(
                        p - 0.3 * s.label,
                        ya.px(h),
                        p + 0.3 * s.label,
                        ya.px(h),
                        1.6 * s.line,
                        col,
                    );
                }
            }
        }
        c.polyline(&pts, 2.2 * s.line, col);
        for &(a, b) in &pts {
            c.disc(a, b, 0.32 * s.label, col, Some((INK, 1.0)));
        }
        items.push((se.name.clone(), col));
    }
    c.clip(None);
    draw_axes(
        c,
        plot,
        &xa,
        &ya,
        (&chart.xlabel, &chart.xunit),
        (&chart.ylabel, &chart.yunit),
        &s,
        true,
    );
    let lw = items
        .iter()
        .map(|(n, _)| super::canvas::text_width(n, s.label))
        .fold(0.0, f32::max)
        + 3.6 * s.label;
    draw_legend(
        c,
        plot.x + plot.w - lw - 0.5 * s.label,
        plot.y + 0.5 * s.label,
        &items,
        true,
        &s,
    );
}

/// Render an x–y chart. Its size is clamped to 200–8000 × 150–8000 px.
pub fn render_xy(chart: &XyChart, format: Format) -> IoResult<Vec<u8>> {
    if let Some(se) = chart.series.iter().find(|se| se.x.len() != se.y.len()) {
        return Err(IoError::Invalid(format!(
            "series '{}' has {} x and {} y values",
            se.name,
            se.x.len(),
            se.y.len()
        )));
    }
    let chart = XyChart {
        width: chart.width.clamp(200, 8000),
        height: chart.height.clamp(150, 8000),
        ..chart.clone()
    };
    match format {
        Format::Png => {
            let mut c = Raster::new(chart.width, chart.height, Rgba(250, 250, 250, 255))
                .ok_or_else(|| IoError::Invalid("picture too large".into()))?;
            draw_xy(&mut c, &chart);
            c.png().map_err(IoError::Invalid)
        }
        Format::Svg => {
            let mut c = Svg::new(chart.width, chart.height, Rgba(250, 250, 250, 255));
            draw_xy(&mut c, &chart);
            Ok(c.finish().into_bytes())
        }
    }
}

/// Write an x–y chart to `path` (PNG or SVG by extension; folders created).
pub fn plot_xy(chart: &XyChart, path: &Path) -> IoResult<()> {
    let format = Format::from_path(path)?;
    let bytes = render_xy(chart, format)?;
    write_picture(path, &bytes)
}
