//! Exact sphere–box volumes (the porosity of eq. 3.21 with balls split across cells by volume)
//! against brute-force quadrature, and the cell split of a ball summing to its volume.
use ballast::core::fluid::overlap::{sphere_box_volume, unit_ball_in_box};
use ballast::core::fluid::Grid;
use ballast::core::vec3;

/// Volume of the unit ball in a box: midpoint rule in x, y with the exact chord in z.
fn numeric(lo: [f64; 3], hi: [f64; 3], n: usize) -> f64 {
    let (x0, x1) = (lo[0].max(-1.0), hi[0].min(1.0));
    let (y0, y1) = (lo[1].max(-1.0), hi[1].min(1.0));
    if x1 <= x0 || y1 <= y0 {
        return 0.0;
    }
    let (dx, dy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
    let mut v = 0.0;
    for i in 0..n {
        let x = x0 + (i as f64 + 0.5) * dx;
        for j in 0..n {
            let y = y0 + (j as f64 + 0.5) * dy;
            let r2 = 1.0 - x * x - y * y;
            if r2 > 0.0 {
                let h = r2.sqrt();
                let (z0, z1) = (lo[2].max(-h), hi[2].min(h));
                if z1 > z0 {
                    v += (z1 - z0) * dx * dy;
                }
            }
        }
    }
    v
}

#[test]
fn random_boxes_match_quadrature() {
    let mut s: u64 = 12345;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut worst: f64 = 0.0;
    for _ in 0..60 {
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        for k in 0..3 {
            let (a, b) = (rnd() * 3.0 - 1.5, rnd() * 3.0 - 1.5);
            lo[k] = a.min(b);
            hi[k] = a.max(b);
            if rnd() < 0.3 {
                lo[k] = -5.0;
            }
            if rnd() < 0.3 {
                hi[k] = 5.0;
            }
        }
        let exact = unit_ball_in_box(lo, hi);
        let quad = numeric(lo, hi, 800);
        worst = worst.max((exact - quad).abs());
        assert!(
            (exact - quad).abs() < 1e-4,
            "box {lo:?}-{hi:?}: exact {exact}, quadrature {quad}"
        );
    }
    eprintln!("largest difference from quadrature: {worst:.2e} (unit ball volume 4.19)");
}

#[test]
fn scaled_and_shifted() {
    let r = 2.5e-4;
    let v = sphere_box_volume([1.0, 2.0, 3.0], r, [1.0, 2.0, 3.0], [2.0, 3.0, 4.0]);
    let ball = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    assert!((v / (ball / 8.0) - 1.0).abs() < 1e-13);
    assert_eq!(
        sphere_box_volume([0.0; 3], r, [r, -1.0, -1.0], [1.0, 1.0, 1.0]),
        0.0
    );
}

#[test]
fn cell_pieces_sum_to_the_ball() {
    let grid = Grid::new(
        vec3(0.0, 0.0, 0.0),
        vec3(1.0, 1.0, 1.0),
        [4, 4, 4],
        [false, true, false],
    )
    .unwrap();
    let r = 0.1;
    let ball = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    // Corner of four... eight cells, across the periodic y boundary, and a face of the grid.
    for (p, inside) in [
        (vec3(0.25, 0.5, 0.75), 1.0),
        (vec3(0.27, 0.98, 0.51), 1.0),
        (vec3(0.5, 0.5, 0.5), 1.0),
        (vec3(0.04, 0.3, 0.6), 0.0), // sticks out of x = 0
    ] {
        let mut sum = 0.0;
        let mut count = 0;
        grid.pieces(&p, r, |_, v| {
            sum += v;
            count += 1;
        });
        if inside > 0.0 {
            assert!(
                (sum / ball - 1.0).abs() < 1e-12,
                "pieces of {p:?} sum to {sum} of {ball}"
            );
        } else {
            let expect = sphere_box_volume([p.x, p.y, p.z], r, [0.0, -9.0, -9.0], [9.0, 9.0, 9.0]);
            assert!(
                (sum / expect - 1.0).abs() < 1e-12,
                "clipped ball {sum} vs {expect}"
            );
        }
        assert!(count >= 1);
    }
}

/// Each cell's piece (the one-plane-per-axis closed forms, periodic wrap included) against the
/// sphere–box volume of that cell, for balls at pseudo-random places.
#[test]
fn cell_pieces_match_their_boxes() {
    let (n, h) = ([5usize, 4, 3], [0.2, 0.25, 1.0 / 3.0]);
    let grid = Grid::new(
        vec3(0.0, 0.0, 0.0),
        vec3(1.0, 1.0, 1.0),
        n,
        [false, true, false],
    )
    .unwrap();
    let mut state = 12345u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..300 {
        let r = 0.02 + 0.07 * rnd();
        let p = vec3(
            r + (1.0 - 2.0 * r) * rnd(),
            rnd(),
            r + (1.0 - 2.0 * r) * rnd(),
        );
        let mut got = vec![0.0; n[0] * n[1] * n[2]];
        grid.pieces(&p, r, |c, v| got[c] += v);
        for (c, &v) in got.iter().enumerate() {
            let [i, j, k] = grid.coords(c);
            let lo = [i as f64 * h[0], j as f64 * h[1], k as f64 * h[2]];
            let hi = [lo[0] + h[0], lo[1] + h[1], lo[2] + h[2]];
            // The cell and its periodic images along y.
            let want: f64 = [-1.0, 0.0, 1.0]
                .iter()
                .map(|s| sphere_box_volume([p.x, p.y - s, p.z], r, lo, hi))
                .sum();
            assert!(
                (v - want).abs() <= 1e-13 * r * r * r,
                "ball {p:?} r {r}: cell {c} {v} vs {want}"
            );
        }
    }
}
