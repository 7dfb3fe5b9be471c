//! Determinism: the same model gives bit-identical results for any number of threads, across
//! neighbour-list rebuilds and ball deletion.
use ballast::core::rng::Rng;
use ballast::core::*;

/// Every per-ball state and derived array, as raw bits, plus wall forces and step statistics.
fn snapshot(w: &World) -> Vec<u64> {
    let b = w.balls();
    let mut out = Vec::new();
    for arr in [&b.pos, &b.vel, &b.spin, &b.force, &b.torque] {
        for v in arr.iter() {
            out.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    out.extend(b.id.iter().map(|&i| i as u64));
    for wall in w.walls() {
        out.extend([
            wall.force.x.to_bits(),
            wall.force.y.to_bits(),
            wall.force.z.to_bits(),
        ]);
    }
    out.extend([
        w.stats().contacts,
        w.stats().mean_contact_force.to_bits(),
        w.stats().max_contact_force.to_bits(),
        w.stats().mean_unbalanced_force.to_bits(),
        w.time().to_bits(),
        w.dt().to_bits(),
    ]);
    out
}

/// Many chunks (`detect::chunk_len`) of frictional balls with a Gaussian spread of radii,
/// `12 x 12 x nz` of them raining into a box; the balls `delete` deleted half way.
/// Returns the snapshots before the deletion and at the end, the neighbour rebuilds, and the
/// number of chunks of the contact lists at both times.
fn run(
    threads: Option<usize>,
    nz: usize,
    delete: &[usize],
) -> (Vec<u64>, Vec<u64>, u64, [usize; 2]) {
    let mut w = World::new();
    if let Some(n) = threads {
        w.set_threads(n).unwrap();
    }
    let mat = Material {
        kn: 5e3,
        ks: 2.5e3,
        friction: 0.5,
        damp_normal: 0.1,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    let side = 0.16;
    for (name, p, n) in [
        ("floor", vec3(0.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0)),
        ("x0", vec3(0.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0)),
        ("x1", vec3(side, 0.0, 0.0), vec3(-1.0, 0.0, 0.0)),
        ("y0", vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0)),
        ("y1", vec3(0.0, side, 0.0), vec3(0.0, -1.0, 0.0)),
    ] {
        let mut wall = Wall::new(name, WallShape::Plane, p, n);
        wall.friction = Some(0.3);
        w.add_wall(wall).unwrap();
    }
    let mut rng = Rng::new(42);
    let (nx, ny) = (12, 12);
    let pitch = side / nx as f64;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let r = (0.004 + 0.0004 * rng.normal()).clamp(0.003, 0.005);
                let p = vec3(
                    (i as f64 + 0.5) * pitch + rng.range(-0.001, 0.001),
                    (j as f64 + 0.5) * pitch + rng.range(-0.001, 0.001),
                    0.006 + k as f64 * pitch * 0.9 + rng.range(-0.001, 0.001),
                );
                let id = w.add_ball(p, r, 2650.0, 0).unwrap();
                let b = w.balls().index(id).unwrap();
                w.balls_mut().vel_mut()[b] = vec3(
                    rng.range(-0.2, 0.2),
                    rng.range(-0.2, 0.2),
                    rng.range(-1.0, -0.3),
                );
                w.balls_mut().spin_mut()[b] = vec3(
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                    rng.range(-5.0, 5.0),
                );
                w.set_local_damping(b, 0.2).unwrap();
            }
        }
    }
    assert!(w.balls().len() > 2 * detect::chunk_len(w.balls().len()));
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(800, |_| false).unwrap();
    let mid = snapshot(&w);
    let chunks_mid = w.neighbors().chunks.len();
    w.delete_balls(delete);
    w.cycle(800, |_| false).unwrap();
    // Enough touching pairs that contacts cross chunks (about a third of the balls' count).
    assert!(
        3 * w.stats().contacts as usize > w.balls().len(),
        "too few contacts: {}",
        w.stats().contacts
    );
    (
        mid,
        snapshot(&w),
        w.neighbors().rebuilds,
        [chunks_mid, w.neighbors().chunks.len()],
    )
}

#[test]
fn bit_identical_for_any_thread_count() {
    let (mid1, end1, rebuilds, _) = run(Some(1), 18, &[500, 1800]);
    println!(
        "determinism: {rebuilds} neighbour rebuilds, {} words compared",
        end1.len()
    );
    assert!(
        rebuilds >= 4,
        "the run must cross neighbour rebuilds (got {rebuilds})"
    );
    for threads in [Some(2), Some(4), None] {
        let (mid, end, rb, _) = run(threads, 18, &[500, 1800]);
        assert_eq!(rb, rebuilds, "threads {threads:?}: different rebuilds");
        assert!(
            mid == mid1,
            "threads {threads:?}: differs before the deletion"
        );
        assert!(
            end == end1,
            "threads {threads:?}: differs after the deletion"
        );
    }
}

/// The chunk size follows the ball count alone: 1,761 grains (a flowback slot) make 14 chunks
/// of 128, so two threads share them evenly; large models keep chunks of 1024.
#[test]
fn chunk_size_follows_the_ball_count() {
    for (n, size) in [
        (0, 64),
        (64, 64),
        (1_000, 64),
        (1_761, 128),
        (2_592, 256),
        (10_000, 1024),
        (100_000, 1024),
    ] {
        assert_eq!(detect::chunk_len(n), size, "{n} balls");
    }
    assert_eq!(1761usize.div_ceil(detect::chunk_len(1761)), 14);
}

/// A deletion that changes the chunk size (1,152 balls in 9 chunks of 128, then 1,022 in 16
/// of 64) keeps the results bit-identical for any thread count, and the lists take the new
/// size.
#[test]
fn bit_identical_across_a_change_of_chunk_size() {
    let delete: Vec<usize> = (0..130).map(|k| 3 + 8 * k).collect();
    let (mid1, end1, _, chunks) = run(Some(1), 8, &delete);
    assert_eq!(
        chunks,
        [9, 16],
        "chunks of the contact lists before and after"
    );
    for threads in [Some(2), Some(3), Some(4)] {
        let (mid, end, _, _) = run(threads, 8, &delete);
        assert!(
            mid == mid1,
            "threads {threads:?}: differs before the deletion"
        );
        assert!(
            end == end1,
            "threads {threads:?}: differs after the deletion"
        );
    }
}
