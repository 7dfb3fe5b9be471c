//! Chung & Ooi (2011) benchmark tests against the core API.
use ballast::core::*;

fn glass() -> Material {
    let e = 4.8e10;
    let nu = 0.2;
    Material { shear_modulus: e / (2.0 * (1.0 + nu)), poisson: nu, friction: 0.0, ..Material::default() }
}

#[test]
fn test1_glass_head_on() {
    let mut w = World::new();
    let r = 0.010;
    w.set_contact_model(LawKind::Hertz, glass(), None).unwrap();
    let a = w.add_ball(vec3(-r - 1e-6, 0.0, 0.0), r, 2800.0, 0).unwrap();
    let b = w.add_ball(vec3(r + 1e-6, 0.0, 0.0), r, 2800.0, 0).unwrap();
    let (ia, ib) = (w.balls.index(a).unwrap(), w.balls.index(b).unwrap());
    w.balls.vel[ia] = vec3(10.0, 0.0, 0.0);
    w.balls.vel[ib] = vec3(-10.0, 0.0, 0.0);
    let dt = 40.34e-6 / 2000.0;
    w.set_timestep(Timestep::Fixed(dt)).unwrap();
    let (mut fmax, mut dmax, mut t_start, mut t_end) = (0.0f64, 0.0f64, None, None);
    for _ in 0..20000 {
        w.step().unwrap();
        let d = 2.0 * r - (w.balls.pos[ib] - w.balls.pos[ia]).norm();
        let f = w.balls.force[ia].norm();
        if f > 0.0 && t_start.is_none() {
            t_start = Some(w.time - dt);
        }
        if f == 0.0 && t_start.is_some() && t_end.is_none() {
            t_end = Some(w.time - dt);
        }
        fmax = fmax.max(f);
        dmax = dmax.max(d);
    }
    let tc = t_end.unwrap() - t_start.unwrap();
    println!("Fmax {fmax} dmax {dmax} tc {tc} v {:?}", w.balls.vel[ia]);
    assert!((fmax / 10.697e3 - 1.0).abs() < 0.005, "Fmax {fmax}");
    assert!((dmax / 274.11e-6 - 1.0).abs() < 0.005, "dmax {dmax}");
    assert!((tc / 40.34e-6 - 1.0).abs() < 0.005, "tc {tc}");
    assert!((w.balls.vel[ia].x + 10.0).abs() < 0.01, "rebound {:?}", w.balls.vel[ia]);
}
