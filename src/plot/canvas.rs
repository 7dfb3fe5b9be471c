//! Two drawing back ends behind one small trait: a raster canvas (tiny-skia pixmap, fast
//! hand-written anti-aliased discs for the balls, text from the embedded DejaVu Sans font) and
//! an SVG canvas (text).

use super::colormap::Rgba;
use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont};
use std::fmt::Write as _;
use std::sync::OnceLock;
use tiny_skia::{FillRule, Mask, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Horizontal text alignment at the given x.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Align {
    /// Text starts at x.
    Start,
    /// Text is centred on x.
    Middle,
    /// Text ends at x.
    End,
}

/// A pixel-space rectangle (x, y, width, height), y down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left, px.
    pub x: f32,
    /// Top, px.
    pub y: f32,
    /// Width, px.
    pub w: f32,
    /// Height, px.
    pub h: f32,
}

/// What every picture draws with. Coordinates are pixels, y down; text positions are the
/// baseline.
pub trait Canvas {
    /// A filled disc with an optional outline ring (colour, width in px) inside its edge.
    fn disc(&mut self, cx: f32, cy: f32, r: f32, fill: Rgba, outline: Option<(Rgba, f32)>);
    /// A straight segment of the given width with butt ends.
    fn line(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, width: f32, color: Rgba);
    /// A polyline with round joins.
    fn polyline(&mut self, pts: &[(f32, f32)], width: f32, color: Rgba);
    /// A filled and/or outlined polygon.
    fn polygon(&mut self, pts: &[(f32, f32)], fill: Option<Rgba>, stroke: Option<(Rgba, f32)>);
    /// A filled and/or outlined rectangle.
    fn rect(&mut self, r: Rect, fill: Option<Rgba>, stroke: Option<(Rgba, f32)>);
    /// Text at baseline `at` = (x, y), `size` px em, rotated by −90° (reading upwards) when `vertical`.
    fn text(
        &mut self,
        at: (f32, f32),
        size: f32,
        align: Align,
        vertical: bool,
        s: &str,
        color: Rgba,
    );
    /// Restrict drawing to `r` (None: the whole canvas).
    fn clip(&mut self, r: Option<Rect>);
}

/// The embedded font (DejaVu Sans, from the `dejavu` crate; licence in `docs/output.md`).
pub fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        FontRef::try_from_slice(dejavu::sans::regular())
            .expect("the embedded DejaVu Sans font parses")
    })
}

fn px_scale(size: f32) -> PxScale {
    let f = font();
    let upem = f.units_per_em().unwrap_or(2048.0);
    PxScale::from(size * f.height_unscaled() / upem)
}

/// Advance width of `s` at `size` px em, px.
pub fn text_width(s: &str, size: f32) -> f32 {
    let f = font().as_scaled(px_scale(size));
    let mut w = 0.0;
    let mut prev = None;
    for ch in s.chars() {
        let id = f.glyph_id(ch);
        if let Some(p) = prev {
            w += f.kern(p, id);
        }
        w += f.h_advance(id);
        prev = Some(id);
    }
    w
}

/// Raster canvas on a tiny-skia pixmap.
pub struct Raster {
    /// The pixels (premultiplied RGBA).
    pub pixmap: Pixmap,
    clip: Option<Rect>,
    mask: Option<Mask>,
}

impl Raster {
    /// A canvas of `w` × `h` px filled with `background`.
    pub fn new(w: u32, h: u32, background: Rgba) -> Option<Raster> {
        let mut pixmap = Pixmap::new(w, h)?;
        pixmap.fill(tiny_skia::Color::from_rgba8(
            background.0,
            background.1,
            background.2,
            background.3,
        ));
        Some(Raster {
            pixmap,
            clip: None,
            mask: None,
        })
    }

    /// PNG bytes: 8-bit RGB when every pixel is opaque (the usual case), else RGBA; fast
    /// deflate (a 1600 × 1600 picture encodes in tens of milliseconds).
    pub fn png(&self) -> Result<Vec<u8>, String> {
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let px = self.pixmap.pixels();
        let opaque = px.iter().all(|p| p.alpha() == 255);
        let data: Vec<u8> = if opaque {
            px.iter()
                .flat_map(|p| [p.red(), p.green(), p.blue()])
                .collect()
        } else {
            px.iter()
                .flat_map(|p| {
                    let c = p.demultiply();
                    [c.red(), c.green(), c.blue(), c.alpha()]
                })
                .collect()
        };
        let mut out = Vec::with_capacity(data.len() / 8);
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(if opaque {
                png::ColorType::Rgb
            } else {
                png::ColorType::Rgba
            });
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            let mut wr = enc
                .write_header()
                .map_err(|e| format!("cannot encode PNG: {e}"))?;
            wr.write_image_data(&data)
                .map_err(|e| format!("cannot encode PNG: {e}"))?;
        }
        Ok(out)
    }

    fn paint(c: Rgba) -> Paint<'static> {
        let mut p = Paint::default();
        p.set_color_rgba8(c.0, c.1, c.2, c.3);
        p.anti_alias = true;
        p
    }

    /// Pixel bounds [x0, x1) × [y0, y1) drawing may touch.
    fn bounds(&self) -> (i32, i32, i32, i32) {
        let (w, h) = (self.pixmap.width() as i32, self.pixmap.height() as i32);
        match self.clip {
            Some(r) => (
                (r.x.floor() as i32).max(0),
                (r.y.floor() as i32).max(0),
                ((r.x + r.w).ceil() as i32).min(w),
                ((r.y + r.h).ceil() as i32).min(h),
            ),
            None => (0, 0, w, h),
        }
    }

    #[inline]
    fn blend(&mut self, x: i32, y: i32, c: Rgba, cov: f32) {
        let w = self.pixmap.width() as usize;
        let a = cov * c.3 as f32 / 255.0;
        if a <= 0.0 {
            return;
        }
        let data = self.pixmap.data_mut();
        let k = 4 * (y as usize * w + x as usize);
        let px = &mut data[k..k + 4];
        let inv = 1.0 - a;
        px[0] = (c.0 as f32 * a + px[0] as f32 * inv + 0.5) as u8;
        px[1] = (c.1 as f32 * a + px[1] as f32 * inv + 0.5) as u8;
        px[2] = (c.2 as f32 * a + px[2] as f32 * inv + 0.5) as u8;
        px[3] = (255.0 * a + px[3] as f32 * inv + 0.5) as u8;
    }
}

impl Canvas for Raster {
    fn disc(&mut self, cx: f32, cy: f32, r: f32, fill: Rgba, outline: Option<(Rgba, f32)>) {
        let (bx0, by0, bx1, by1) = self.bounds();
        let x0 = ((cx - r - 1.0).floor() as i32).max(bx0);
        let x1 = ((cx + r + 1.0).ceil() as i32).min(bx1);
        let y0 = ((cy - r - 1.0).floor() as i32).max(by0);
        let y1 = ((cy + r + 1.0).ceil() as i32).min(by1);
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        if r < 0.5 {
            // A sub-pixel ball: its area as coverage of the nearest pixel.
            let (x, y) = (cx.floor() as i32, cy.floor() as i32);
            if x >= bx0 && x < bx1 && y >= by0 && y < by1 {
                self.blend(x, y, fill, (std::f32::consts::PI * r * r).min(1.0));
            }
            return;
        }
        let (ring, rw) = match outline {
            Some((c, w)) if w > 0.0 && r > 2.0 * w => (c, w),
            _ => (fill, 0.0),
        };
        let r_in = r - rw;
        for y in y0..y1 {
            let dy = y as f32 + 0.5 - cy;
            for x in x0..x1 {
                let dx = x as f32 + 0.5 - cx;
                let d = (dx * dx + dy * dy).sqrt();
                let outer = (r - d + 0.5).clamp(0.0, 1.0);
                if outer <= 0.0 {
                    continue;
                }
                let inner = (r_in - d + 0.5).clamp(0.0, 1.0);
                if rw == 0.0 || inner >= 1.0 {
                    self.blend(x, y, fill, outer);
                } else {
                    // Ring colour over the annulus, fill inside: composite both, then blend.
                    let t = if outer > 0.0 { inner / outer } else { 0.0 };
                    self.blend(x, y, ring.mix(fill, t), outer);
                }
            }
        }
    }

    fn line(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, width: f32, color: Rgba) {
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len = (dx * dx + dy * dy).sqrt();
        if len <= 0.0 || width <= 0.0 {
            return;
        }
        let (nx, ny) = (-dy / len * width * 0.5, dx / len * width * 0.5);
        self.polygon(
            &[
                (x0 + nx, y0 + ny),
                (x1 + nx, y1 + ny),
                (x1 - nx, y1 - ny),
                (x0 - nx, y0 - ny),
            ],
            Some(color),
            None,
        );
    }

    fn polyline(&mut self, pts: &[(f32, f32)], width: f32, color: Rgba) {
        if pts.len() < 2 {
            return;
        }
        let mut pb = PathBuilder::new();
        pb.move_to(pts[0].0, pts[0].1);
        for p in &pts[1..] {
            pb.line_to(p.0, p.1);
        }
        if let Some(path) = pb.finish() {
            let stroke = Stroke {
                width,
                line_join: tiny_skia::LineJoin::Round,
                ..Stroke::default()
            };
            self.pixmap.stroke_path(
                &path,
                &Self::paint(color),
                &stroke,
                Transform::identity(),
                self.mask.as_ref(),
            );
        }
    }

    fn polygon(&mut self, pts: &[(f32, f32)], fill: Option<Rgba>, stroke: Option<(Rgba, f32)>) {
        if pts.len() < 3 {
            return;
        }
        let mut pb = PathBuilder::new();
        pb.move_to(pts[0].0, pts[0].1);
        for p in &pts[1..] {
            pb.line_to(p.0, p.1);
        }
        pb.close();
        let Some(path) = pb.finish() else { return };
        if let Some(c) = fill {
            self.pixmap.fill_path(
                &path,
                &Self::paint(c),
                FillRule::Winding,
                Transform::identity(),
                self.mask.as_ref(),
            );
        }
        if let Some((c, w)) = stroke {
            let s = Stroke {
                width: w,
                ..Stroke::default()
            };
            self.pixmap.stroke_path(
                &path,
                &Self::paint(c),
                &s,
                Transform::identity(),
                self.mask.as_ref(),
            );
        }
    }

    fn rect(&mut self, r: Rect, fill: Option<Rgba>, stroke: Option<(Rgba, f32)>) {
        self.polygon(
            &[
                (r.x, r.y),
                (r.x + r.w, r.y),
                (r.x + r.w, r.y + r.h),
                (r.x, r.y + r.h),
            ],
            fill,
            stroke,
        );
    }

    fn text(
        &mut self,
        (x, y): (f32, f32),
        size: f32,
        align: Align,
        vertical: bool,
        s: &str,
        color: Rgba,
    ) {
        let f = font().as_scaled(px_scale(size));
        let w = text_width(s, size);
        let start = match align {
            Align::Start => 0.0,
            Align::Middle => -0.5 * w,
            Align::End => -w,
        };
        let (bx0, by0, bx1, by1) = self.bounds();
        let mut pen = start;
        let mut prev = None;
        for ch in s.chars() {
            let id = f.glyph_id(ch);
            if let Some(p) = prev {
                pen += f.kern(p, id);
            }
            // Lay the glyph out horizontally at (pen, 0), then map to the canvas.
            let glyph: Glyph = id.with_scale_and_position(f.scale(), ab_glyph::point(pen, 0.0));
            pen += f.h_advance(id);
            prev = Some(id);
            let Some(og) = font().outline_glyph(glyph) else {
                continue;
            };
            let b = og.px_bounds();
            let mut cov: Vec<(i32, i32, f32)> = Vec::new();
            og.draw(|gx, gy, c| {
                let (u, v) = (b.min.x + gx as f32, b.min.y + gy as f32);
                let (px, py) = if vertical {
                    (x + v, y - u)
                } else {
                    (x + u, y + v)
                };
                cov.push((px.floor() as i32, py.floor() as i32, c));
            });
            for (px, py, c) in cov {
                if px >= bx0 && px < bx1 && py >= by0 && py < by1 {
                    self.blend(px, py, color, c.min(1.0));
                }
            }
        }
    }

    fn clip(&mut self, r: Option<Rect>) {
        self.clip = r;
        self.mask = r.and_then(|r| {
            let mut m = Mask::new(self.pixmap.width(), self.pixmap.height())?;
            let rect = tiny_skia::Rect::from_xywh(r.x, r.y, r.w, r.h)?;
            m.fill_path(
                &PathBuilder::from_rect(rect),
                FillRule::Winding,
                false,
                Transform::identity(),
            );
            Some(m)
        });
    }
}

/// SVG canvas: accumulates elements as text.
pub struct Svg {
    body: String,
    w: u32,
    h: u32,
    clips: usize,
    in_clip: bool,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fill_attr(c: Rgba) -> String {
    if c.3 == 255 {
        format!("fill=\"{}\"", c.css())
    } else {
        format!(
            "fill=\"{}\" fill-opacity=\"{:.3}\"",
            c.css(),
            c.3 as f32 / 255.0
        )
    }
}

fn stroke_attr(c: Rgba, w: f32) -> String {
    if c.3 == 255 {
        format!("stroke=\"{}\" stroke-width=\"{w:.2}\"", c.css())
    } else {
        format!(
            "stroke=\"{}\" stroke-opacity=\"{:.3}\" stroke-width=\"{w:.2}\"",
            c.css(),
            c.3 as f32 / 255.0
        )
    }
}

impl Svg {
    /// An SVG of `w` × `h` px with a background.
    pub fn new(w: u32, h: u32, background: Rgba) -> Svg {
        let mut s = Svg {
            body: String::with_capacity(1 << 20),
            w,
            h,
            clips: 0,
            in_clip: false,
        };
        let _ = writeln!(
            s.body,
            "<rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" {}/>",
            fill_attr(background)
        );
        s
    }

    /// The document.
    pub fn finish(mut self) -> String {
        self.clip(None);
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" \
             width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"DejaVu Sans, Verdana, sans-serif\">\n{}</svg>\n",
            self.body,
            w = self.w,
            h = self.h
        )
    }
}

impl Canvas for Svg {
    fn disc(&mut self, cx: f32, cy: f32, r: f32, fill: Rgba, outline: Option<(Rgba, f32)>) {
        match outline {
            Some((c, w)) if w > 0.0 && r > 2.0 * w => {
                // The ring lies inside the edge, as the raster draws it.
                let _ = writeln!(
                    self.body,
                    "<circle cx=\"{cx:.2}\" cy=\"{cy:.2}\" r=\"{:.2}\" {} {}/>",
                    r - 0.5 * w,
                    fill_attr(fill),
                    stroke_attr(c, w)
                );
            }
            _ => {
                let _ = writeln!(
                    self.body,
                    "<circle cx=\"{cx:.2}\" cy=\"{cy:.2}\" r=\"{r:.2}\" {}/>",
                    fill_attr(fill)
                );
            }
        }
    }

    fn line(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, width: f32, color: Rgba) {
        if width <= 0.0 {
            return;
        }
        let _ = writeln!(
            self.body,
            "<line x1=\"{x0:.2}\" y1=\"{y0:.2}\" x2=\"{x1:.2}\" y2=\"{y1:.2}\" {}/>",
            stroke_attr(color, width)
        );
    }

    fn polyline(&mut self, pts: &[(f32, f32)], width: f32, color: Rgba) {
        if pts.len() < 2 {
            return;
        }
        let mut p = String::new();
        for (x, y) in pts {
            let _ = write!(p, "{x:.2},{y:.2} ");
        }
        let _ = writeln!(
            self.body,
            "<polyline points=\"{}\" fill=\"none\" stroke-linejoin=\"round\" {}/>",
            p.trim_end(),
            stroke_attr(color, width)
        );
    }

    fn polygon(&mut self, pts: &[(f32, f32)], fill: Option<Rgba>, stroke: Option<(Rgba, f32)>) {
        if pts.len() < 3 {
            return;
        }
        let mut p = String::new();
        for (x, y) in pts {
            let _ = write!(p, "{x:.2},{y:.2} ");
        }
        let f = fill
            .map(fill_attr)
            .unwrap_or_else(|| "fill=\"none\"".into());
        let s = stroke.map(|(c, w)| stroke_attr(c, w)).unwrap_or_default();
        let _ = writeln!(self.body, "<polygon points=\"{}\" {f} {s}/>", p.trim_end());
    }

    fn rect(&mut self, r: Rect, fill: Option<Rgba>, stroke: Option<(Rgba, f32)>) {
        let f = fill
            .map(fill_attr)
            .unwrap_or_else(|| "fill=\"none\"".into());
        let s = stroke.map(|(c, w)| stroke_attr(c, w)).unwrap_or_default();
        let _ = writeln!(
            self.body,
            "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" {f} {s}/>",
            r.x, r.y, r.w, r.h
        );
    }

    fn text(
        &mut self,
        (x, y): (f32, f32),
        size: f32,
        align: Align,
        vertical: bool,
        s: &str,
        color: Rgba,
    ) {
        let anchor = match align {
            Align::Start => "start",
            Align::Middle => "middle",
            Align::End => "end",
        };
        let rot = if vertical {
            format!(" transform=\"rotate(-90 {x:.2} {y:.2})\"")
        } else {
            String::new()
        };
        let _ = writeln!(
            self.body,
            "<text x=\"{x:.2}\" y=\"{y:.2}\" font-size=\"{size:.1}\" text-anchor=\"{anchor}\" {}{rot}>{}</text>",
            fill_attr(color),
            esc(s)
        );
    }

    fn clip(&mut self, r: Option<Rect>) {
        if self.in_clip {
            self.body.push_str("</g>\n");
            self.in_clip = false;
        }
        if let Some(r) = r {
            self.clips += 1;
            let _ = writeln!(
                self.body,
                "<clipPath id=\"clip{}\"><rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\"/></clipPath>\n<g clip-path=\"url(#clip{})\">",
                self.clips, r.x, r.y, r.w, r.h, self.clips
            );
            self.in_clip = true;
        }
    }
}
