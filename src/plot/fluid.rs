//! Fluid-grid maps (`plot fluid pressure|porosity file F`): the grid's cells seen along an
//! axis, each column of cells along the view direction averaged into one coloured rectangle,
//! with the balls' outlines over it, axes, colour bar and title.

use super::axes::{draw_axes, draw_colorbar, Axis, Sizes, INK};
use super::canvas::{Align, Canvas, Raster, Rect, Svg};
use super::colormap::{si, Colormap, Rgba, Scale, WHITE};
use super::{write_picture, Format, View};
use crate::core::{Real, World};
use crate::io::{IoError, IoResult};
use std::path::Path;

/// Which cell field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FluidField {
    /// Fluid pressure, Pa.
    Pressure,
    /// Porosity.
    Porosity,
    /// Interstitial fluid speed, m/s.
    Speed,
}

impl FluidField {
    /// From `pressure`, `porosity`, `speed`.
    pub fn parse(s: &str) -> IoResult<FluidField> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "pressure" => FluidField::Pressure,
            "porosity" => FluidField::Porosity,
            "speed" | "velocity" => FluidField::Speed,
            _ => {
                return Err(IoError::Invalid(format!(
                    "unknown fluid field '{s}' (pressure, porosity or speed)"
                )))
            }
        })
    }
}

/// Options of a fluid map.
#[derive(Clone, Debug)]
pub struct FluidOptions {
    /// Field.
    pub field: FluidField,
    /// Projection (cells along the view direction are averaged).
    pub view: View,
    /// Width, px.
    pub width: u32,
    /// Draw the balls' outlines.
    pub balls: bool,
}

impl Default for FluidOptions {
    fn default() -> Self {
        FluidOptions {
            field: FluidField::Pressure,
            view: View::XZ,
            width: 1600,
            balls: true,
        }
    }
}

fn draw(world: &World, o: &FluidOptions, c: &mut dyn Canvas, width: u32) -> IoResult<u32> {
    let fl = world.fluid().ok_or_else(|| {
        IoError::Invalid(
            "plot fluid: the fluid coupling is off (see `fluid grid`, `fluid gradient`)".into(),
        )
    })?;
    let g = fl.grid.as_ref().ok_or_else(|| {
        IoError::Invalid("plot fluid: this fluid scheme has no cell grid (use `fluid grid`, or `fluid gradient ... porosity local`)".into())
    })?;
    let (ha, va, da, _) = o.view.axes();
    let (nh, nv, nd) = (g.n[ha], g.n[va], g.n[da]);
    let cells = &fl.cells;
    let value = |c: usize| -> Real {
        match o.field {
            FluidField::Pressure => cells.pressure.get(c).copied().unwrap_or(Real::NAN),
            FluidField::Porosity => cells.porosity.get(c).copied().unwrap_or(Real::NAN),
            FluidField::Speed => cells.velocity.get(c).map(|v| v.norm()).unwrap_or(0.0),
        }
    };
    let mut map = vec![0.0; nh * nv];
    for a in 0..nh {
        for b in 0..nv {
            let mut sum = 0.0;
            for d in 0..nd {
                let mut ijk = [0usize; 3];
                ijk[ha] = a;
                ijk[va] = b;
                ijk[da] = d;
                sum += value(g.index(ijk[0], ijk[1], ijk[2]));
            }
            map[a + nh * b] = sum / nd as Real;
        }
    }
    let (lo, hi) = map
        .iter()
        .filter(|v| v.is_finite())
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (
            lo - 0.5 * lo.abs().max(1e-30),
            hi + 0.5 * hi.abs().max(1e-30),
        )
    };
    let (name, unit, cmap) = match o.field {
        FluidField::Pressure => ("pressure", "Pa", Colormap::Viridis),
        FluidField::Porosity => ("porosity", "-", Colormap::Stress),
        FluidField::Speed => ("fluid speed", "m/s", Colormap::Speed),
    };
    let scale = Scale { lo, hi, map: cmap };
    let s = Sizes::for_width(width);
    let (h0, h1, v0, v1) = (g.lo[ha], g.hi[ha], g.lo[va], g.hi[va]);
    let (left, right, top, bottom) = (5.8 * s.label, 8.5 * s.label, 3.9 * s.title, 4.2 * s.label);
    let avail_w = width as f32 - left - right;
    let mut ppm = avail_w / (h1 - h0) as f32;
    let max_h = 2.0 * width as f32 - top - bottom;
    if (v1 - v0) as f32 * ppm > max_h {
        ppm = max_h / (v1 - v0) as f32;
    }
    let (pw, ph) = ((h1 - h0) as f32 * ppm, (v1 - v0) as f32 * ppm);
    let flat = ph < 10.0 * s.label;
    let height = (ph + top + bottom + if flat { 5.5 * s.label } else { 0.0 }).ceil() as u32;
    let plot = Rect {
        x: left + 0.5 * (avail_w - pw),
        y: top,
        w: pw,
        h: ph,
    };
    let ha_ax = Axis {
        lo: h0,
        hi: h1,
        p0: plot.x,
        p1: plot.x + pw,
    };
    let va_ax = Axis {
        lo: v0,
        hi: v1,
        p0: plot.y + ph,
        p1: plot.y,
    };
    c.rect(plot, Some(WHITE), None);
    c.clip(Some(plot));
    for a in 0..nh {
        for b in 0..nv {
            let x0 = ha_ax.px(h0 + a as Real * g.h[ha]);
            let x1 = ha_ax.px(h0 + (a + 1) as Real * g.h[ha]);
            let y0 = va_ax.px(v0 + (b + 1) as Real * g.h[va]);
            let y1 = va_ax.px(v0 + b as Real * g.h[va]);
            c.rect(
                Rect {
                    x: x0,
                    y: y0,
                    w: x1 - x0 + 0.5,
                    h: y1 - y0 + 0.5,
                },
                Some(scale.color(map[a + nh * b])),
                None,
            );
        }
    }
    if o.balls {
        let b = world.balls();
        for i in 0..b.len() {
            let (x, y) = (ha_ax.px(b.pos[i][ha]), va_ax.px(b.pos[i][va]));
            let r = b.radius[i] as f32 * ppm;
            let n = ((r * 2.0) as usize).clamp(8, 48);
            let pts: Vec<(f32, f32)> = (0..=n)
                .map(|k| {
                    let t = k as f32 / n as f32 * std::f32::consts::TAU;
                    (x + r * t.cos(), y + r * t.sin())
                })
                .collect();
            c.polyline(&pts, 0.8 * s.line, Rgba(255, 255, 255, 110));
        }
    }
    c.clip(None);
    let names = ["x", "y", "z"];
    draw_axes(
        c,
        plot,
        &ha_ax,
        &va_ax,
        (names[ha], "m"),
        (names[va], "m"),
        &s,
        false,
    );
    let bar = if !flat {
        let h = (ph * 0.8).min(30.0 * s.label);
        Rect {
            x: plot.x + pw + 1.6 * s.label,
            y: plot.y + 0.5 * (ph - h),
            w: 1.3 * s.label,
            h,
        }
    } else {
        let w = (pw * 0.5).min(30.0 * s.label);
        Rect {
            x: plot.x + pw - w,
            y: plot.y + ph + 4.4 * s.label,
            w,
            h: 0.9 * s.label,
        }
    };
    draw_colorbar(c, bar, &scale, name, unit, &s);
    let title = format!(
        "Fluid {name}, {} x {} x {} cells, averaged along {} (view {})",
        g.n[0],
        g.n[1],
        g.n[2],
        names[da],
        match o.view {
            View::XZ => "xz",
            View::XY => "xy",
            View::YZ => "yz",
        }
    );
    c.text(
        (plot.x, 1.25 * s.title),
        s.title,
        Align::Start,
        false,
        &title,
        INK,
    );
    let sub = format!(
        "t = {}, step {}, {} balls",
        si(world.time(), "s"),
        world.step_count(),
        world.balls().len()
    );
    c.text(
        (plot.x, 1.25 * s.title + 1.3 * s.label),
        s.label,
        Align::Start,
        false,
        &sub,
        Rgba(80, 80, 80, 255),
    );
    Ok(height)
}

/// Render a fluid map.
pub fn render_fluid(world: &World, o: &FluidOptions, format: Format) -> IoResult<Vec<u8>> {
    // Lay out once on a throwaway SVG to learn the height, then draw for real.
    let mut probe = Svg::new(o.width, 100, WHITE);
    let height = draw(world, o, &mut probe, o.width)?;
    match format {
        Format::Png => {
            let mut c = Raster::new(o.width, height, Rgba(250, 250, 250, 255))
                .ok_or_else(|| IoError::Invalid("picture too large".into()))?;
            draw(world, o, &mut c, o.width)?;
            c.png().map_err(IoError::Invalid)
        }
        Format::Svg => {
            let mut c = Svg::new(o.width, height, Rgba(250, 250, 250, 255));
            draw(world, o, &mut c, o.width)?;
            Ok(c.finish().into_bytes())
        }
    }
}

/// `plot fluid FIELD file F`.
pub fn plot_fluid(world: &World, o: &FluidOptions, path: &Path) -> IoResult<()> {
    let format = Format::from_path(path)?;
    let bytes = render_fluid(world, o, format)?;
    write_picture(path, &bytes)
}
