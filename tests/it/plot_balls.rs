//! Ball pictures: a known small pack lands at the right pixels with the colour-bar colour of
//! its known stress, force lines widen with the force, the SVG parses; a settled pack renders
//! (written to target/plot-gallery for a person to look at).
use ballast::core::rng::Rng;
use ballast::core::*;
use ballast::io::fields::mean_stress;
use ballast::plot::balls::{plot_balls, render_balls, CHAIN_RED};
use ballast::plot::canvas::text_width;
use ballast::plot::colormap::Rgba;
use ballast::plot::{BallsOptions, ColorBy, Format, View};
use std::path::PathBuf;
use tiny_skia::Pixmap;

use crate::common;

const R: f64 = 0.01;
const KN: f64 = 1e6;

/// Three touching pairs along x with overlaps 0.1, 0.2, 0.4 mm (forces 100, 200, 400 N) and a
/// lone ball, all in the plane y = 0.
fn known_pack() -> World {
    let mut w = World::new();
    let mat = Material {
        kn: KN,
        ks: KN,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let mut x = 0.0;
    for un in [1e-4, 2e-4, 4e-4] {
        w.add_ball(vec3(x, 0.0, 0.0), R, 2650.0, 0).unwrap();
        w.add_ball(vec3(x + 2.0 * R - un, 0.0, 0.0), R, 2650.0, 0)
            .unwrap();
        x += 5.0 * R;
    }
    w.add_ball(vec3(x, 0.0, 0.0), R, 2650.0, 0).unwrap();
    w.ensure_neighbors().unwrap();
    w
}

fn stress_of_pair(un: f64) -> f64 {
    let f = KN * un;
    let l = R - 0.5 * un;
    l * f / (3.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3))
}

fn px(p: &Pixmap, x: f32, y: f32) -> Rgba {
    let c = p.pixel(x as u32, y as u32).unwrap().demultiply();
    Rgba(c.red(), c.green(), c.blue(), c.alpha())
}

fn close(a: Rgba, b: Rgba, tol: i32) -> bool {
    (a.0 as i32 - b.0 as i32).abs() <= tol
        && (a.1 as i32 - b.1 as i32).abs() <= tol
        && (a.2 as i32 - b.2 as i32).abs() <= tol
}

#[test]
fn known_pack_pixels_colours_and_force_widths() {
    let w = known_pack();
    assert_eq!(w.contacts().len(), 3);
    let s = mean_stress(&w);
    let expected = [
        stress_of_pair(1e-4),
        stress_of_pair(2e-4),
        stress_of_pair(4e-4),
    ];
    for k in 0..3 {
        assert!(
            (s[2 * k] - expected[k]).abs() < 1e-9 * expected[k],
            "pair {k}: {} vs {}",
            s[2 * k],
            expected[k]
        );
        assert_eq!(s[2 * k].to_bits(), s[2 * k + 1].to_bits());
    }
    assert_eq!(s[6], 0.0);

    let opts = BallsOptions {
        forces: true,
        range: Some((0.0, expected[2])),
        force_width: Some(12.0),
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    std::fs::write(gallery_dir().join("known-pack.png"), &bytes).unwrap();
    let img = Pixmap::decode_png(&bytes).unwrap();
    assert_eq!(img.width(), 1600);
    assert_eq!(img.height(), frame.height);
    assert!(
        frame.height > 200 && frame.height < 1600,
        "height {}",
        frame.height
    );
    assert_eq!(frame.balls, 7);
    assert_eq!(frame.contacts, 3);
    let scale = frame.scale.unwrap();
    let bar = frame.colorbar.expect("a colour bar");
    let r_px = R as f32 * frame.px_per_m;
    assert!(r_px > 20.0, "balls too small to test: {r_px} px");

    for (i, (p, &si)) in w.balls().pos.iter().zip(&s).enumerate() {
        let (x, y) = frame.to_px(p.x, p.z);
        // Half a radius above the centre: inside the ball, clear of the force line.
        let got = px(&img, x, y - 0.5 * r_px);
        let want = scale.color(si);
        assert!(
            close(got, want, 2),
            "ball {i} at ({x}, {y}): {got:?}, expected {want:?}"
        );
        // The same colour on the colour bar at that stress (low at the bottom, or the left of a
        // horizontal bar).
        let t = ((si - scale.lo) / (scale.hi - scale.lo)) as f32;
        let on_bar = if bar.h >= bar.w {
            px(
                &img,
                bar.x + 0.5 * bar.w,
                (bar.y + bar.h * (1.0 - t)).clamp(bar.y + 2.0, bar.y + bar.h - 2.0),
            )
        } else {
            px(
                &img,
                (bar.x + bar.w * t).clamp(bar.x + 2.0, bar.x + bar.w - 2.0),
                bar.y + 0.5 * bar.h,
            )
        };
        assert!(
            close(on_bar, got, 8),
            "ball {i}: colour bar {on_bar:?} vs ball {got:?}"
        );
        // Background just outside the ball's left edge (between the pairs) is not ball-coloured.
        if i % 2 == 0 {
            let out = px(&img, x - r_px - 3.0, y);
            assert!(
                close(out, Rgba(255, 255, 255, 255), 3),
                "ball {i}: outside {out:?}"
            );
        }
    }
    // Darker = more compressed.
    assert!(scale.color(expected[2]).brightness() < scale.color(expected[0]).brightness());
    assert!(scale.color(0.0).brightness() > 0.9);

    // Force lines: count chain-red pixels across each contact; width ∝ force.
    let mut widths = Vec::new();
    for k in 0..3 {
        let (a, b) = (w.balls().pos[2 * k], w.balls().pos[2 * k + 1]);
        let (x, y) = frame.to_px(0.5 * (a.x + b.x), 0.0);
        let mut n = 0.0;
        for dy in -30..=30 {
            let c = px(&img, x, y + dy as f32);
            // Coverage of red over the ball colour: distance along the red channel mix.
            if c.0 > 150 && c.1 < 120 && c.2 < 120 {
                n += 1.0;
            }
        }
        widths.push(n);
        let _ = CHAIN_RED;
    }
    let expect_w: Vec<f32> = [100.0f32, 200.0, 400.0]
        .iter()
        .map(|f| f * frame.force_px_per_n)
        .collect();
    assert!((expect_w[2] - 12.0).abs() < 1e-3, "{expect_w:?}");
    assert!(
        widths[0] < widths[1] && widths[1] < widths[2],
        "widths {widths:?}"
    );
    for k in 0..3 {
        assert!(
            (widths[k] - expect_w[k]).abs() <= 2.0,
            "line {k}: {} px, expected {} px",
            widths[k],
            expect_w[k]
        );
    }
}

#[test]
fn svg_parses_and_has_every_ball() {
    let w = known_pack();
    let opts = BallsOptions {
        forces: true,
        velocity: true,
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Svg).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed SVG");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.attribute("width"), Some("1600"));
    assert_eq!(root.attribute("height").unwrap(), frame.height.to_string());
    let circles = doc
        .descendants()
        .filter(|n| n.has_tag_name("circle"))
        .count();
    assert_eq!(circles, 7);
    let lines = doc.descendants().filter(|n| n.has_tag_name("line")).count();
    assert!(lines >= 3, "{lines} lines");
    let texts: String = doc
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .collect();
    assert!(texts.contains("mean stress [kPa]"), "{texts}");
    assert!(texts.contains("step 0"), "{texts}");
}

#[test]
fn bad_options_are_clear_errors() {
    let w = known_pack();
    let dir = std::env::temp_dir();
    let e = plot_balls(&w, &BallsOptions::default(), &dir.join("x.jpg"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown picture format '.jpg'"), "{e}");
    let e = plot_balls(
        &w,
        &BallsOptions {
            slice: Some((1.0, 0.0)),
            ..Default::default()
        },
        &dir.join("x.png"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("slice"), "{e}");
    let e = plot_balls(
        &w,
        &BallsOptions {
            color_by: ColorBy::Displacement,
            ..Default::default()
        },
        &dir.join("x.png"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("plot reference"), "{e}");
    // An empty model still draws (axes, title).
    let (bytes, _) = render_balls(&World::new(), &BallsOptions::default(), Format::Png).unwrap();
    assert!(Pixmap::decode_png(&bytes).is_ok());
}

/// A fracture-like slot: balls rained between two plates, a servo-controlled lid.
pub fn settled_slot(nx: usize, ny: usize, nz: usize, steps: u64) -> World {
    let mut w = World::new();
    let mat = Material {
        kn: 2e4,
        ks: 1e4,
        friction: 0.5,
        damp_normal: 0.2,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    let d = 0.008;
    let (lx, ly) = (nx as f64 * d, ny as f64 * d);
    w.set_domain(
        vec3(0.0, 0.0, -0.01),
        vec3(lx, ly, nz as f64 * d * 1.6),
        [Condition::Stop, Condition::Periodic, Condition::Stop],
    )
    .unwrap();
    for (name, p, n) in [
        ("bottom", vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
        ("left", vec3(0.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
        ("right", vec3(lx, 0.0, 0.0), vec3(-1.0, 0.0, 0.0)),
        (
            "top",
            vec3(0.0, 0.0, nz as f64 * d * 1.3),
            vec3(0.0, 0.0, -1.0),
        ),
    ] {
        w.add_wall(Wall::new(name, WallShape::Plane, p, n)).unwrap();
    }
    let top = w.wall_index("top").unwrap();
    w.set_servo(top, ServoTarget::Stress(2000.0), 0.5, 0.5)
        .unwrap();
    let mut rng = Rng::new(11);
    let g = w.group_id("marked").unwrap();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let r = (0.5 * d * (0.8 + 0.1 * rng.normal())).clamp(0.3 * d, 0.49 * d);
                let p = vec3(
                    (i as f64 + 0.5) * d,
                    (j as f64 + 0.5) * d,
                    (k as f64 + 0.5) * d * 1.2,
                );
                let group = if (i / 6 + k / 6) % 2 == 0 { 0 } else { g };
                let id = w.add_ball(p, r, 2650.0, group).unwrap();
                let b = w.balls().index(id).unwrap();
                w.set_local_damping(b, 0.7).unwrap();
                w.balls_mut().vel_mut()[b] =
                    vec3(rng.range(-0.05, 0.05), 0.0, rng.range(-0.05, 0.0));
            }
        }
    }
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(steps, |_| false).unwrap();
    w
}

fn gallery_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plot-gallery");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn settled_slot_renders_every_colouring() {
    let w = settled_slot(40, 3, 14, 6000);
    assert!(w.stats().contacts > 500, "contacts {}", w.stats().contacts);
    let dir = gallery_dir();
    let view = View::XZ;
    for (name, opts) in [
        (
            "stress-forces.png",
            BallsOptions {
                forces: true,
                view,
                ..Default::default()
            },
        ),
        (
            "stress-forces.svg",
            BallsOptions {
                forces: true,
                view,
                ..Default::default()
            },
        ),
        (
            "velocity.png",
            BallsOptions {
                color_by: ColorBy::Velocity,
                velocity: true,
                view,
                ..Default::default()
            },
        ),
        (
            "radius-xy.png",
            BallsOptions {
                color_by: ColorBy::Radius,
                view: View::XY,
                ..Default::default()
            },
        ),
        (
            "group-slice.png",
            BallsOptions {
                color_by: ColorBy::Group,
                slice: Some((0.0, 0.008)),
                view,
                ..Default::default()
            },
        ),
        (
            "stress-800px.png",
            BallsOptions {
                forces: true,
                width: 800,
                view,
                ..Default::default()
            },
        ),
    ] {
        let f = plot_balls(&w, &opts, &dir.join(name)).unwrap();
        assert!(f.balls > 0);
        if name.ends_with(".png") {
            let img = Pixmap::load_png(dir.join(name)).unwrap();
            assert_eq!(img.width(), opts.width);
        }
    }
    println!("pictures in {}", dir.display());
}

/// Leaving out hidden balls does not visibly change the picture: in a settled slot 3 balls
/// thick and in a lattice 8 balls deep, under 1.5 % of the pixels differ by more than 24 of
/// 255 (blends of anti-aliased rims), under 0.01 % by more than 128 (thick force lines between
/// two hidden balls poking out at a pinch), and the mean difference is under 1 of 255. Only
/// the plot area is compared; the caption's contact count is the same with and without
/// culling, which only paints fewer lines.
#[test]
fn culling_hidden_balls_keeps_the_picture() {
    // A settled slot 3 balls thick (little hidden), and a lattice 8 balls deep (most hidden).
    let slot = settled_slot(40, 3, 14, 6000);
    let lattice = lattice(40, 8, 40);
    for (name, w, hides) in [("slot", &slot, false), ("lattice", &lattice, true)] {
        let opts = BallsOptions {
            forces: true,
            view: View::XZ,
            ..Default::default()
        };
        let (culled, fc) = render_balls(w, &opts, Format::Png).unwrap();
        let (full, ff) = render_balls(
            w,
            &BallsOptions {
                cull: false,
                ..opts.clone()
            },
            Format::Png,
        )
        .unwrap();
        assert_eq!(
            (fc.width, fc.height, fc.balls),
            (ff.width, ff.height, ff.balls)
        );
        // The count is the model's; only the painting leaves hidden lines out.
        assert_eq!(fc.contacts, ff.contacts);
        assert_eq!(ff.contacts_drawn, ff.contacts);
        if hides {
            assert!(
                4 * fc.contacts_drawn < 3 * ff.contacts_drawn,
                "{name}: {} of {} contact lines drawn",
                fc.contacts_drawn,
                ff.contacts_drawn
            );
        }
        std::fs::write(gallery_dir().join(format!("cull-{name}.png")), &culled).unwrap();
        std::fs::write(gallery_dir().join(format!("nocull-{name}.png")), &full).unwrap();
        let diff = common::pixel_differences(&culled, &full, &fc.plot);
        let n = diff.len() as f64;
        let over = |t: i32| diff.iter().filter(|&&d| d > t).count() as f64 / n;
        let mean = diff.iter().map(|&d| d as f64).sum::<f64>() / n;
        println!(
            "{name}: {} of {} contact lines drawn; pixels differing > 24: {:.3} %, > 128: {:.4} %, mean {mean:.3}",
            fc.contacts_drawn,
            ff.contacts_drawn,
            100.0 * over(24),
            100.0 * over(128)
        );
        assert!(
            over(24) < 0.015 && over(128) < 1e-4 && mean < 1.0,
            "{name}: the culled picture differs"
        );
    }
}

/// A cubic lattice of slightly overlapping balls (radius 0.95..1.05 of half the spacing) after
/// one step, so that the contacts carry forces; random velocities.
fn lattice(nx: usize, ny: usize, nz: usize) -> World {
    let mut w = World::new();
    let mut rng = Rng::new(5);
    let d = 0.002;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let r = 0.5 * d * rng.range(0.95, 1.05);
                w.add_ball(vec3(i as f64 * d, j as f64 * d, k as f64 * d), r, 2650.0, 0)
                    .unwrap();
            }
        }
    }
    w.set_contact_model(
        LawKind::Linear,
        Material {
            kn: 1e4,
            ks: 5e3,
            ..Material::default()
        },
        None,
    )
    .unwrap();
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    w.cycle(1, |_| false).unwrap();
    for i in 0..w.balls().len() {
        w.balls_mut().vel_mut()[i] = vec3(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
    }
    w
}

/// Timing of a 100,000-ball picture (not a timed assertion: prints the numbers).
/// `cargo test --release --test it -- --ignored --nocapture plot_balls::render_100k_timing`
#[test]
#[ignore]
fn render_100k_timing() {
    let w = lattice(100, 10, 100);
    let t = std::time::Instant::now();
    let n_contacts = w.contacts().len();
    println!(
        "{} balls, {} contacts: contacts() {:.3} s",
        w.balls().len(),
        n_contacts,
        t.elapsed().as_secs_f64()
    );
    let dir = gallery_dir();
    for (name, opts) in [
        (
            "big-stress.png",
            BallsOptions {
                ..Default::default()
            },
        ),
        (
            "big-stress-forces.png",
            BallsOptions {
                forces: true,
                ..Default::default()
            },
        ),
        (
            "big-velocity-arrows.png",
            BallsOptions {
                color_by: ColorBy::Velocity,
                velocity: true,
                ..Default::default()
            },
        ),
        (
            "big-slice-forces.png",
            BallsOptions {
                forces: true,
                slice: Some((0.0, 0.0045)),
                ..Default::default()
            },
        ),
        (
            "big-stress-forces-nocull.png",
            BallsOptions {
                forces: true,
                cull: false,
                ..Default::default()
            },
        ),
        (
            "big-stress-forces.svg",
            BallsOptions {
                forces: true,
                ..Default::default()
            },
        ),
    ] {
        let t = std::time::Instant::now();
        let f = plot_balls(&w, &opts, &dir.join(name)).unwrap();
        println!(
            "{name}: {} balls, {} contacts drawn, {:.3} s",
            f.balls,
            f.contacts,
            t.elapsed().as_secs_f64()
        );
    }
}

/// The loaded contacts whose two balls (or ball, for a wall) have their centre in `slice` along
/// y (all of them without a slice): what a picture of view xz must count.
fn loaded_contacts_in_view(w: &World, slice: Option<(f64, f64)>) -> usize {
    let inside = |i: usize| slice.is_none_or(|(lo, hi)| (lo..=hi).contains(&w.balls().pos[i].y));
    w.contacts()
        .iter()
        .filter(|c| {
            c.force_normal > 0.0
                && inside(c.ball1)
                && match c.other {
                    ballast::core::world::Other::Ball(j) => inside(j),
                    ballast::core::world::Other::Wall(_) => true,
                }
        })
        .count()
}

#[test]
fn header_fits_small_pictures_and_counts_do_not_depend_on_size() {
    let w = lattice(12, 6, 12);
    let all = loaded_contacts_in_view(&w, None);
    assert!(all > 100, "{all} loaded contacts");
    let slice = Some((0.0035, 0.0065));
    let in_slice = loaded_contacts_in_view(&w, slice);
    assert!(in_slice > 10 && in_slice < all, "{in_slice} of {all}");
    for (slice, want) in [(None, all), (slice, in_slice)] {
        let mut frames = Vec::new();
        for width in [400, 800, 1600] {
            let opts = BallsOptions {
                forces: true,
                bonds: true,
                velocity: true,
                slice,
                width,
                ..BallsOptions::default()
            };
            let (_, frame) = render_balls(&w, &opts, Format::Png).unwrap();
            // Every line of the title and subtitle ends inside the picture.
            for (line, size) in &frame.header {
                let right = frame.header_x + text_width(line, *size);
                assert!(
                    right <= width as f32,
                    "{width} px: `{line}` ends at {right} px"
                );
            }
            assert!(frame
                .header
                .iter()
                .all(|(_, size)| frame.plot.y > 1.3 * size));
            frames.push(frame);
        }
        // The number of contacts and the force scale are those of the model, at any size
        // (hidden balls are culled from the drawing, not from the count).
        for f in &frames {
            assert_eq!(f.contacts, want, "{} px, slice {slice:?}", f.width);
            assert_eq!(f.force_max, frames[0].force_max);
        }
        // At 400 px the subtitle does not fit on one line: it is wrapped, not cut.
        let sub: Vec<&String> = frames[0]
            .header
            .iter()
            .filter(|(_, s)| *s < 10.0)
            .map(|(l, _)| l)
            .collect();
        let one_line = sub.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(" ");
        assert!(
            sub.len() >= 2 && text_width(&one_line, 22.0 * 0.35) > 400.0,
            "{sub:?}"
        );
    }
}

#[test]
fn slice_draws_no_force_line_to_a_ball_outside_it() {
    // Ball 0 in the slice |y| <= R/2; ball 1 touching it from outside the slice (y = 1.5 R),
    // offset in x so that its line would show beyond ball 0's rim; a wall contact in view.
    let mut w = World::new();
    w.set_contact_model(
        LawKind::Linear,
        Material {
            kn: KN,
            ks: KN,
            ..Material::default()
        },
        None,
    )
    .unwrap();
    w.add_ball(vec3(0.0, 0.0, 0.0), R, 2650.0, 0).unwrap();
    w.add_ball(vec3(1.2 * R, 1.5 * R, 0.0), R, 2650.0, 0)
        .unwrap();
    w.add_ball(vec3(6.0 * R, 0.0, 0.0), R, 2650.0, 0).unwrap();
    w.add_ball(vec3(6.0 * R + 1.9 * R, 0.0, 0.0), R, 2650.0, 0)
        .unwrap();
    w.ensure_neighbors().unwrap();
    assert_eq!(w.contacts().len(), 2);
    let opts = BallsOptions {
        forces: true,
        slice: Some((-0.5 * R, 0.5 * R)),
        force_width: Some(6.0),
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    assert_eq!(frame.balls, 3);
    assert_eq!(
        frame.contacts, 1,
        "only the pair with both centres in the slice"
    );
    let img = Pixmap::decode_png(&bytes).unwrap();
    // Just beyond ball 0's rim, toward the out-of-slice ball: background, no red line.
    let (x, y) = frame.to_px(1.1 * R, 0.0);
    let c = px(&img, x, y);
    assert!(
        close(c, Rgba(255, 255, 255, 255), 3),
        "{c:?} beyond the rim"
    );
    // Between the two balls of the pair in view, the line is there.
    let (x, y) = frame.to_px(6.95 * R, 0.0);
    let c = px(&img, x, y);
    assert!(c.0 > 150 && c.1 < 120, "{c:?} on the in-slice contact");
}

#[test]
fn no_contacts_are_said_as_such() {
    let mut w = World::new();
    w.add_ball(vec3(0.0, 0.0, 0.0), R, 2650.0, 0).unwrap();
    let (_, frame) = render_balls(
        &w,
        &BallsOptions {
            forces: true,
            ..BallsOptions::default()
        },
        Format::Png,
    )
    .unwrap();
    let text: String = frame
        .header
        .iter()
        .map(|(l, _)| l.as_str())
        .collect::<Vec<_>>()
        .join(" ");
    assert!(text.contains("no loaded contacts in view"), "{text}");
    assert!(!text.contains("line width"), "{text}");
    assert_eq!(frame.contacts, 0);
}

#[test]
fn arrows_and_speed_colour_bar_share_one_scale() {
    // Ball 0 moves in the view plane at 0.3 m/s, ball 1 across it (along y) at 0.5 m/s.
    let mut w = World::new();
    w.add_ball(vec3(0.0, 0.0, 0.0), R, 2650.0, 0).unwrap();
    w.add_ball(vec3(5.0 * R, 0.0, 0.0), R, 2650.0, 0).unwrap();
    w.balls_mut().vel_mut()[0] = vec3(0.3, 0.0, 0.0);
    w.balls_mut().vel_mut()[1] = vec3(0.0, 0.5, 0.0);
    let opts = BallsOptions {
        color_by: ColorBy::Velocity,
        velocity: true,
        arrow_length: Some(60.0),
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    let scale = frame.scale.unwrap();
    assert_eq!(scale.hi, 0.5);
    assert_eq!(
        frame.arrow_speed, scale.hi,
        "an arrow of the reference length is the bar's top"
    );
    let text: String = frame
        .header
        .iter()
        .map(|(l, _)| l.as_str())
        .collect::<Vec<_>>()
        .join(" ");
    let label = format!(
        "arrow 60 px = {} in the view plane",
        ballast::plot::colormap::si(0.5, "m/s")
    );
    assert!(text.contains(&label), "{text}");
    // Ball 0's arrow is 0.3 / 0.5 of 60 px = 36 px long: ink along +x from its centre up to
    // there, none 6 px beyond its tip.
    let img = Pixmap::decode_png(&bytes).unwrap();
    let (x, y) = frame.to_px(0.0, 0.0);
    let dark = |c: Rgba| c.0 < 90 && c.1 < 90 && c.2 < 90;
    assert!(dark(px(&img, x + 30.0, y)), "{:?}", px(&img, x + 30.0, y));
    assert!(!dark(px(&img, x + 42.0, y)), "{:?}", px(&img, x + 42.0, y));
    // Without the speed colouring the longest in-plane arrow sets the scale.
    let opts = BallsOptions {
        color_by: ColorBy::Radius,
        velocity: true,
        ..BallsOptions::default()
    };
    let (_, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    assert_eq!(frame.arrow_speed, 0.3);
}

#[test]
fn wall_labels_sit_on_a_box_over_the_balls() {
    // A wall edge-on through a row of balls: its name is drawn over them on a light box.
    let mut w = World::new();
    for k in 0..9 {
        w.add_ball(vec3(k as f64 * 2.0 * R, 0.0, 0.0), R, 2650.0, 0)
            .unwrap();
    }
    w.add_wall(Wall::new(
        "middle",
        WallShape::Plane,
        vec3(8.0 * R, 0.0, 0.0),
        vec3(1.0, 0.0, 0.0),
    ))
    .unwrap();
    let opts = BallsOptions {
        color_by: ColorBy::Group,
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    let img = Pixmap::decode_png(&bytes).unwrap();
    let (name, r) = frame
        .wall_labels
        .first()
        .expect("the wall's name is drawn")
        .clone();
    assert_eq!(name, "middle");
    let ball = ballast::plot::colormap::Colormap::category(0);
    let (mut n, mut ball_px) = (0, 0);
    for j in (r.y.ceil() as i32 + 1)..(r.y + r.h).floor() as i32 - 1 {
        for i in (r.x.ceil() as i32 + 1)..(r.x + r.w).floor() as i32 - 1 {
            n += 1;
            if close(px(&img, i as f32, j as f32), ball, 25) {
                ball_px += 1;
            }
        }
    }
    assert!(n > 50, "label box of {n} px");
    assert_eq!(
        ball_px, 0,
        "{ball_px} of {n} label pixels show the ball under it"
    );
    // And the box does lie over a ball.
    let (bx, by) = frame.to_px(8.0 * R, 0.0);
    assert!(
        r.x < bx + R as f32 * frame.px_per_m && r.x + r.w > bx - R as f32 * frame.px_per_m,
        "{r:?} vs ball at {bx},{by}"
    );
}

#[test]
fn periodic_images_wrap_inside_the_outlined_domain() {
    let l = 0.01;
    let mut w = World::new();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(l, l, l),
        [Condition::Periodic, Condition::Open, Condition::Open],
    )
    .unwrap();
    // Crosses x = 0 by half its radius.
    let r = 0.001;
    w.add_ball(vec3(0.5 * r, 0.5 * l, 0.5 * l), r, 2650.0, 0)
        .unwrap();
    w.add_ball(vec3(0.5 * l, 0.5 * l, 0.5 * l), r, 2650.0, 0)
        .unwrap();
    let opts = BallsOptions {
        color_by: ColorBy::Group,
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    assert_eq!(frame.images, 1);
    let d = frame.domain_outline.expect("the domain is outlined");
    let (x0, _) = frame.to_px(0.0, 0.0);
    let (x1, _) = frame.to_px(l, 0.0);
    assert!(
        (d.x - x0).abs() < 0.01 && (d.x + d.w - x1).abs() < 0.01,
        "{d:?}"
    );
    // The periodic axis shows the domain (plus the margin), not the balls' extent.
    assert!(frame.h.lo < 0.0 && frame.h.lo > -0.05 * l && frame.h.hi > l && frame.h.hi < 1.05 * l);
    let img = Pixmap::decode_png(&bytes).unwrap();
    let ball = ballast::plot::colormap::Colormap::category(0);
    let z = frame.v.px(0.5 * l);
    // Beyond x = 0 nothing; the part that crossed shows at the far side, inside x = l.
    let outside = px(&img, frame.h.px(-0.3 * r), z);
    assert!(!close(outside, ball, 25), "{outside:?} beyond the domain");
    let image = px(&img, frame.h.px(l - 0.3 * r), z);
    assert!(close(image, ball, 25), "{image:?} where the image is");
    let inside = px(&img, frame.h.px(0.3 * r), z);
    assert!(close(inside, ball, 25), "{inside:?} inside the ball");
}

#[test]
fn one_signed_stress_starts_white_two_signed_is_centred_on_zero() {
    use ballast::core::bond::{BondKind, BondParams, BondTarget};
    use ballast::plot::colormap::Colormap;
    // A compressed pair, a lone ball, and a contact-bonded pair pulled apart (tension).
    let mut w = World::new();
    w.set_contact_model(
        LawKind::Linear,
        Material {
            kn: KN,
            ks: KN,
            ..Material::default()
        },
        None,
    )
    .unwrap();
    let p = [
        vec3(0.0, 0.0, 0.0),
        vec3(2.0 * R - 2e-4, 0.0, 0.0),
        vec3(5.0 * R, 0.0, 0.0),
        vec3(8.0 * R, 0.0, 0.0),
        vec3(10.0 * R, 0.0, 0.0),
    ];
    for q in &p {
        w.add_ball(*q, R, 2650.0, 0).unwrap();
    }
    w.ensure_neighbors().unwrap();
    let compressed_only = mean_stress(&w);
    let (_, frame) = render_balls(&w, &BallsOptions::default(), Format::Png).unwrap();
    let sc = frame.scale.unwrap();
    assert_eq!((sc.lo, sc.map), (0.0, Colormap::Stress));
    assert!(
        sc.color(compressed_only[2]).brightness() > 0.95,
        "an unloaded ball is white"
    );
    // Bond the touching pair (3, 4) and pull ball 4 by 0.1 mm: the bond is in tension.
    w.install_bonds(
        BondParams::contact(BondKind::Contact, 1e9, 1e9),
        &BondTarget::default(),
    )
    .unwrap();
    w.set_position(4, vec3(10.0 * R + 1e-4, 0.0, 0.0)).unwrap();
    w.ensure_neighbors().unwrap();
    let s = mean_stress(&w);
    assert!(s[3] < 0.0 && s[4] < 0.0 && s[0] > 0.0, "{s:?}");
    let (bytes, frame) = render_balls(&w, &BallsOptions::default(), Format::Png).unwrap();
    let sc = frame.scale.unwrap();
    assert_eq!(sc.map, Colormap::StressSigned);
    assert_eq!(sc.lo, -sc.hi);
    assert_eq!(sc.hi, s.iter().fold(0.0f64, |m, v| m.max(v.abs())));
    // The lone ball is white on the picture, the compressed pair blue, the pulled pair red.
    let img = Pixmap::decode_png(&bytes).unwrap();
    let at = |i: usize| {
        let (x, y) = frame.to_px(w.balls().pos[i].x, 0.0);
        px(&img, x, y - 0.5 * R as f32 * frame.px_per_m)
    };
    let lone = at(2);
    assert!(
        close(lone, Rgba(247, 247, 247, 255), 3),
        "lone ball {lone:?}"
    );
    let (c, t) = (at(0), at(3));
    assert!(c.2 > c.0 + 40, "compressed ball {c:?} is blue");
    assert!(t.0 > t.2 + 40, "ball in tension {t:?} is red");
}
