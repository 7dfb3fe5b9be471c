//! Helpers shared by the picture tests.

use tiny_skia::Pixmap;

/// Largest channel difference (0–255) of each pixel of two PNG pictures of the same size.
pub fn pixel_differences(png_a: &[u8], png_b: &[u8]) -> Vec<i32> {
    let (a, b) = (Pixmap::decode_png(png_a).unwrap(), Pixmap::decode_png(png_b).unwrap());
    a.pixels()
        .iter()
        .zip(b.pixels())
        .map(|(p, q)| {
            let d = |x: u8, y: u8| (x as i32 - y as i32).abs();
            d(p.red(), q.red()).max(d(p.green(), q.green())).max(d(p.blue(), q.blue()))
        })
        .collect()
}
