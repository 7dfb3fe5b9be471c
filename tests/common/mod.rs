//! Helpers shared by the picture tests.

use ballast::plot::canvas::Rect;
use tiny_skia::Pixmap;

/// Largest channel difference (0–255) of each pixel inside `area` of two PNG pictures of the
/// same size. Pass the plot area to leave out the captions, which count what was drawn.
pub fn pixel_differences(png_a: &[u8], png_b: &[u8], area: &Rect) -> Vec<i32> {
    let (a, b) = (
        Pixmap::decode_png(png_a).unwrap(),
        Pixmap::decode_png(png_b).unwrap(),
    );
    let width = a.width() as usize;
    let (x0, x1) = (area.x.floor() as usize, (area.x + area.w).ceil() as usize);
    let (y0, y1) = (area.y.floor() as usize, (area.y + area.h).ceil() as usize);
    a.pixels()
        .iter()
        .zip(b.pixels())
        .enumerate()
        .filter(|(i, _)| (x0..x1).contains(&(i % width)) && (y0..y1).contains(&(i / width)))
        .map(|(_, (p, q))| {
            let d = |x: u8, y: u8| (x as i32 - y as i32).abs();
            d(p.red(), q.red())
                .max(d(p.green(), q.green()))
                .max(d(p.blue(), q.blue()))
        })
        .collect()
}
