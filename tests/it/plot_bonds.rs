//! Bonds in ball pictures (`plot balls bonds`): an intact bond is a solid line of the intact
//! colour between the two centres, a broken one a dashed line of the broken colour with the
//! dash pattern's duty cycle; slices keep only the bonds whose two balls are in view; the
//! command and Rhai's `plot_balls(file, #{bonds: true})` draw the same picture.
use ballast::core::balls::fix;
use ballast::core::bond::{BondKind, BondParams, BondTarget};
use ballast::core::*;
use ballast::plot::balls::{render_balls, Frame, BOND_BROKEN, BOND_INTACT};
use ballast::plot::colormap::Rgba;
use ballast::plot::{BallsOptions, ColorBy, Format, View};
use ballast::script::{Session, SessionOptions};
use tiny_skia::Pixmap;

use crate::common;

const R: f64 = 1e-3;

/// Two contact-bonded pairs in the plane y = 0: pair A (balls 0, 1) at z = 0 stays put and
/// intact; pair B (balls 2, 3) at z = −4R is pulled apart along x until its bond breaks, then
/// 3 mm further. Returns the world and the dense indices of the four balls.
fn intact_and_broken() -> (World, [usize; 4]) {
    let mut w = World::new();
    let mut idx = [0; 4];
    for (k, p) in [
        (0.0, 0.0),
        (2.0 * R, 0.0),
        (0.0, -4.0 * R),
        (2.0 * R, -4.0 * R),
    ]
    .into_iter()
    .enumerate()
    {
        let id = w.add_ball(vec3(p.0, 0.0, p.1), R, 2650.0, 0).unwrap();
        idx[k] = w.balls().index(id).unwrap();
    }
    let mat = Material {
        kn: 1e6,
        ks: 1e6,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    let made = w
        .install_bonds(
            BondParams::contact(BondKind::Contact, 10.0, 6.0),
            &BondTarget::default(),
        )
        .unwrap();
    assert_eq!(made, 2);
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    for &i in &idx {
        w.set_fixity(i, fix::VEL | fix::SPIN);
    }
    // k_n v dt = 0.01 N per step: breaks after about 1000 steps.
    w.balls_mut().vel_mut()[idx[3]] = vec3(1e-2, 0.0, 0.0);
    w.cycle(1500, |_| false).unwrap();
    assert_eq!(w.bonds().events.len(), 1, "pair B broke");
    w.balls_mut().vel_mut()[idx[3]] = vec3(1.0, 0.0, 0.0);
    w.cycle(3000, |_| false).unwrap();
    w.balls_mut().vel_mut()[idx[3]] = Vec3::zeros();
    (w, idx)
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

/// Colours of the pixels along the segment between two balls' centres (view xz), one per px,
/// leaving out `margin` of the length at each end.
fn along(img: &Pixmap, frame: &Frame, w: &World, i: usize, j: usize, margin: f32) -> Vec<Rgba> {
    let (a, b) = (
        frame.to_px(w.balls().pos[i].x, w.balls().pos[i].z),
        frame.to_px(w.balls().pos[j].x, w.balls().pos[j].z),
    );
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let n = len.round() as usize;
    (0..=n)
        .map(|k| k as f32 / n as f32)
        .filter(|t| *t >= margin && *t <= 1.0 - margin)
        .map(|t| px(img, a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)))
        .collect()
}

fn gallery(name: &str) -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("plot-gallery");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn intact_bonds_solid_broken_bonds_dashed() {
    let (w, idx) = intact_and_broken();
    let segs = w.bonds().segments(w.balls(), w.domain());
    assert_eq!(segs.iter().filter(|s| s.broken.is_none()).count(), 1);
    let opts = BallsOptions {
        bonds: true,
        color_by: ColorBy::Uniform,
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    std::fs::write(gallery("bonds.png"), &bytes).unwrap();
    let img = Pixmap::decode_png(&bytes).unwrap();
    assert_eq!((frame.bonds, frame.bonds_broken), (1, 1));
    // 0.1 × the 200 px radius, capped at 3.5 px.
    assert_eq!(frame.bond_width, 3.5);

    // Intact (pair A, touching): the bond colour all along, over both balls.
    let a = along(&img, &frame, &w, idx[0], idx[1], 0.02);
    assert!(a.len() > 300, "{} px", a.len());
    let bad: Vec<_> = a.iter().filter(|c| !close(**c, BOND_INTACT, 3)).collect();
    assert!(
        bad.is_empty(),
        "intact bond: {} of {} px not the bond colour, e.g. {:?}",
        bad.len(),
        a.len(),
        bad[0]
    );

    // Broken (pair B, 3 mm apart): dashes of the broken colour, never the intact colour. A
    // dash is max(3 w, 6 px) long, a gap 0.7 dash; the anti-aliased ends of each dash lose
    // about half a pixel of the colour, so (dash − 0.5) / (dash + gap) of the length shows it
    // (within 0.03: one-pixel sampling of dashes 10 px long).
    let b = along(&img, &frame, &w, idx[2], idx[3], 0.0);
    assert!(b.len() > 900, "{} px", b.len());
    assert!(b.iter().all(|c| !close(*c, BOND_INTACT, 40)));
    let on: Vec<bool> = b.iter().map(|c| close(*c, BOND_BROKEN, 3)).collect();
    let duty = on.iter().filter(|&&x| x).count() as f64 / on.len() as f64;
    let dash = (3.0 * frame.bond_width as f64).max(6.0);
    let expected = (dash - 0.5) / (1.7 * dash);
    println!(
        "broken bond: {} px, duty {duty:.3} (expected {expected:.3})",
        on.len()
    );
    assert!((duty - expected).abs() < 0.03, "duty {duty} vs {expected}");
    // Runs of the dash: 3 × 3.5 px = 10.5 px long (±2 px of anti-aliasing), the first at the
    // start.
    let mut runs = vec![];
    let mut n = 0;
    for &x in on.iter().chain([false].iter()) {
        if x {
            n += 1;
        } else if n > 0 {
            runs.push(n);
            n = 0;
        }
    }
    assert!(on[0], "a dash at the first centre");
    assert!(runs.len() > 30, "{} dashes", runs.len());
    assert!(
        runs[..runs.len() - 1]
            .iter()
            .all(|&r| (9..=12).contains(&r)),
        "dash lengths {runs:?}"
    );
    // No broken-colour pixels along the intact bond.
    assert!(a.iter().all(|c| !close(*c, BOND_BROKEN, 40)));

    // The legend samples both styles: both colours appear in it.
    let l = frame.bond_legend.expect("a legend");
    let corner: Vec<Rgba> = (0..l.w as u32)
        .flat_map(|dx| (0..l.h as u32).map(move |dy| (dx, dy)))
        .map(|(dx, dy)| px(&img, l.x + dx as f32, l.y + dy as f32))
        .collect();
    assert!(corner.iter().any(|c| close(*c, BOND_INTACT, 3)));
    assert!(corner.iter().any(|c| close(*c, BOND_BROKEN, 3)));

    // Without the option: no bond pixels at all.
    let (plain, f0) = render_balls(
        &w,
        &BallsOptions {
            bonds: false,
            ..opts.clone()
        },
        Format::Png,
    )
    .unwrap();
    assert_eq!((f0.bonds, f0.bonds_broken), (0, 0));
    let plain = Pixmap::decode_png(&plain).unwrap();
    let any = |img: &Pixmap, c: Rgba| {
        img.pixels().iter().any(|p| {
            let p = p.demultiply();
            close(Rgba(p.red(), p.green(), p.blue(), 255), c, 3)
        })
    };
    assert!(!any(&plain, BOND_INTACT) && !any(&plain, BOND_BROKEN));
}

#[test]
fn slices_keep_only_bonds_in_view_and_svg_has_them() {
    let (w, _) = intact_and_broken();
    // Seen from above, a slice around z = 0 holds pair A only.
    let opts = BallsOptions {
        bonds: true,
        view: View::XY,
        slice: Some((-R, R)),
        ..BallsOptions::default()
    };
    let (_, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    assert_eq!((frame.balls, frame.bonds, frame.bonds_broken), (2, 1, 0));
    let opts = BallsOptions {
        slice: Some((-5.0 * R, -3.0 * R)),
        ..opts
    };
    let (_, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    assert_eq!((frame.balls, frame.bonds, frame.bonds_broken), (2, 0, 1));
    // SVG: one solid line of the intact colour; the broken bond as dashes of the other.
    let (svg, frame) = render_balls(
        &w,
        &BallsOptions {
            bonds: true,
            ..BallsOptions::default()
        },
        Format::Svg,
    )
    .unwrap();
    let text = String::from_utf8(svg).unwrap();
    let doc = roxmltree::Document::parse(&text).expect("well-formed SVG");
    let count = |c: Rgba| {
        doc.descendants()
            .filter(|n| n.has_tag_name("line") && n.attribute("stroke") == Some(&c.css()))
            .count()
    };
    // Plus the legend's own samples (one solid line, a few dashes).
    assert_eq!(count(BOND_INTACT), frame.bonds + 1, "{text:.0}");
    assert!(count(BOND_BROKEN) > 30);
}

#[test]
fn command_and_rhai_draw_the_same_picture() {
    let (w, _) = intact_and_broken();
    let opts = BallsOptions {
        bonds: true,
        color_by: ColorBy::Uniform,
        ..BallsOptions::default()
    };
    let (direct, _) = render_balls(&w, &opts, Format::Png).unwrap();
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.model_mut().world = w;
    let dir = std::env::temp_dir().join(format!("ballast-plot-bonds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (f1, f2) = (dir.join("cmd.png"), dir.join("rhai.png"));
    s.run_commands(
        "t.dem",
        &format!("plot balls bonds color-by none file \"{}\"", f1.display()),
    )
    .unwrap();
    let _ = s
        .run_rhai(
            "t.rhai",
            &format!(
                "plot_balls(\"{}\", #{{bonds: true, color_by: \"none\"}});",
                f2.display()
            ),
        )
        .unwrap();
    assert!(
        std::fs::read(&f1).unwrap() == direct,
        "command picture differs"
    );
    assert!(
        std::fs::read(&f2).unwrap() == direct,
        "Rhai picture differs"
    );
    let e = s
        .run_rhai(
            "t.rhai",
            &format!("plot_balls(\"{}\", #{{bonds: 1}});", f2.display()),
        )
        .unwrap_err();
    assert!(
        e.to_string().contains("`bonds` must be true or false"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A parallel-bonded block of 11 × 3 × 11 balls, shaken until about a quarter of its bonds
/// break (as in tests/it/bond_parallel.rs), seen through its front layer: the picture counts the
/// bonds whose two balls are in the slice, intact and broken, as the bond set does. Written
/// to target/tmp/plot-gallery/bonded-block.png for a person to look at.
#[test]
fn shaken_block_front_layer() {
    let mut w = World::new();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    for k in 0..11 {
        for j in 0..3 {
            for i in 0..11 {
                let id = w
                    .add_ball(vec3(i as f64, j as f64, k as f64) * (2.0 * R), R, 2650.0, 0)
                    .unwrap();
                let b = w.balls().index(id).unwrap();
                w.balls_mut().vel_mut()[b] = vec3(rnd(), rnd(), rnd()) * 0.09;
                w.balls_mut().spin_mut()[b] = vec3(rnd(), rnd(), rnd()) * 20.0;
            }
        }
    }
    let mat = Material {
        kn: 1e5,
        ks: 5e4,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.install_bonds(
        BondParams::parallel(1e11, 5e10, 3e4, 3e4, 0.8),
        &BondTarget::default(),
    )
    .unwrap();
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(300, |_| false).unwrap();
    let slice = (-0.5 * R, 0.5 * R);
    let inside = |i: usize| w.balls().pos[i].y >= slice.0 && w.balls().pos[i].y <= slice.1;
    let in_view: Vec<_> = w
        .bonds()
        .list
        .iter()
        .filter(|b| inside(b.a as usize) && inside(b.b as usize))
        .collect();
    let broken = in_view.iter().filter(|b| !b.intact()).count();
    println!(
        "front layer: {} bonds, {broken} broken (model: {} bonds, {} broken)",
        in_view.len(),
        w.bonds().list.len(),
        w.bonds().events.len()
    );
    assert!(
        broken > 10 && in_view.len() - broken > 10,
        "both kinds in view"
    );
    let opts = BallsOptions {
        bonds: true,
        slice: Some(slice),
        width: 1200,
        ..BallsOptions::default()
    };
    let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
    std::fs::write(gallery("bonded-block.png"), &bytes).unwrap();
    assert_eq!(
        (frame.bonds, frame.bonds_broken),
        (in_view.len() - broken, broken)
    );

    // The whole block seen through: culling hidden balls keeps the picture and every bond
    // (same thresholds as the culling test of tests/it/plot_balls.rs).
    let opts = BallsOptions {
        bonds: true,
        width: 1200,
        ..BallsOptions::default()
    };
    let (culled, fc) = render_balls(&w, &opts, Format::Png).unwrap();
    let (full, ff) = render_balls(
        &w,
        &BallsOptions {
            cull: false,
            ..opts
        },
        Format::Png,
    )
    .unwrap();
    std::fs::write(gallery("bonded-block-all.png"), &culled).unwrap();
    let diff = common::pixel_differences(&culled, &full, &fc.plot);
    let n = diff.len() as f64;
    let over = |t: i32| diff.iter().filter(|&&d| d > t).count() as f64 / n;
    println!(
        "whole block: {} and {} bonds drawn culled and not; pixels differing > 24: {:.3} %, > 128: {:.4} %",
        fc.bonds + fc.bonds_broken,
        ff.bonds + ff.bonds_broken,
        100.0 * over(24),
        100.0 * over(128)
    );
    assert_eq!(ff.bonds + ff.bonds_broken, w.bonds().list.len());
    assert_eq!((fc.bonds, fc.bonds_broken), (ff.bonds, ff.bonds_broken));
    assert!(
        over(24) < 0.015 && over(128) < 1e-4,
        "the culled picture differs"
    );
}

#[test]
fn bond_legend_lies_outside_the_plot() {
    let (w, _) = intact_and_broken();
    for width in [400, 1600] {
        let opts = BallsOptions {
            bonds: true,
            width,
            ..BallsOptions::default()
        };
        let (bytes, frame) = render_balls(&w, &opts, Format::Png).unwrap();
        let l = frame.bond_legend.expect("a legend");
        let p = frame.plot;
        let overlap_x = l.x < p.x + p.w && l.x + l.w > p.x;
        let overlap_y = l.y < p.y + p.h && l.y + l.h > p.y;
        assert!(
            !(overlap_x && overlap_y),
            "{width} px: legend {l:?} over the plot {p:?}"
        );
        assert!(
            l.y + l.h <= frame.height as f32 && l.x + l.w <= width as f32,
            "{width} px: legend {l:?} cut"
        );
        if width == 1600 {
            // Its samples are drawn: both bond colours appear inside it.
            let img = Pixmap::decode_png(&bytes).unwrap();
            let (mut intact, mut broken) = (false, false);
            for j in l.y as u32..(l.y + l.h) as u32 {
                for i in l.x as u32..(l.x + l.w) as u32 {
                    let c = px(&img, i as f32, j as f32);
                    intact |= close(c, BOND_INTACT, 3);
                    broken |= close(c, BOND_BROKEN, 3);
                }
            }
            assert!(intact && broken);
        }
    }
}

/// Mean stress of the balls of a bonded beam (two rows of balls, parallel bonds) clamped at
/// one end and loaded at the other: the bond forces are in the per-ball stress. Bending puts the
/// top row in tension and the bottom row in compression near the clamp; the axial bond force
/// there is set by the moment, N ≈ F L / (2R) shared with the bonds' own bending moment.
#[test]
fn bonded_cantilever_stress_has_the_bond_forces() {
    use ballast::io::fields::mean_stress;
    let n = 10;
    let mut w = World::new();
    let mut rows = [Vec::new(), Vec::new()];
    for (k, z) in [R, -R].into_iter().enumerate() {
        for i in 0..n {
            let id = w
                .add_ball(vec3(2.0 * R * i as f64, 0.0, z), R, 2650.0, 0)
                .unwrap();
            rows[k].push(w.balls().index(id).unwrap());
        }
    }
    let mat = Material {
        kn: 1e6,
        ks: 1e6,
        friction: 0.5,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.install_bonds(
        BondParams::parallel(1e12, 1e12, 1e12, 1e12, 1.0),
        &BondTarget::default(),
    )
    .unwrap();
    for row in &rows[..2] {
        w.set_fixity(row[0], fix::VEL | fix::SPIN);
    }
    let f = 1e-2;
    for row in &rows[..2] {
        w.balls_mut()
            .set_applied(row[n - 1], vec3(0.0, 0.0, -0.5 * f));
        for &i in row {
            w.set_local_damping(i, 0.7).unwrap();
        }
    }
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(20000, |_| false).unwrap();
    let s = mean_stress(&w);
    // Near the clamp (second column): the moment F (L − x), carried by the two rows' axial bond
    // forces ±N at z = ±R and by the bonds' bending.
    let (top, bottom) = (s[rows[0][1]], s[rows[1][1]]);
    let v = 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let moment = f * 2.0 * R * (n - 2) as f64;
    let n_axial = moment / (2.0 * R);
    // A ball between two axial bonds of force ~N, branch R each: |σ_m| ~ 2 N R / (3 V).
    let scale = 2.0 * n_axial * R / (3.0 * v);
    println!("top {top:.4e} Pa, bottom {bottom:.4e} Pa, scale {scale:.4e} Pa");
    assert!(
        top < -0.1 * scale && bottom > 0.1 * scale,
        "top {top} (tension < 0), bottom {bottom}, scale {scale}"
    );
    assert!(top.abs() < 2.0 * scale && bottom.abs() < 2.0 * scale);
}
