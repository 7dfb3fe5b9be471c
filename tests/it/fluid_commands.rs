//! The fluid commands and Rhai functions, through a session: keywords, defaults, errors at the
//! right place that change nothing, the per-cell readers, `help fluid`.
use ballast::core::fluid::{Face, Mode, Porosity};
use ballast::script::{Session, SessionOptions};

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn ok(s: &mut Session, text: &str) -> String {
    if let Err(e) = s.run_commands("t.dem", text) {
        panic!("{text}\n{e}");
    }
    s.take_output()
}

fn fails(s: &mut Session, text: &str) -> ballast::exec::ExecError {
    match s.run_commands("t.dem", text) {
        Ok(()) => panic!("expected an error from:\n{text}"),
        Err(e) => e,
    }
}

const SETUP: &str = "\
model domain extent 0 0.004 0 0.004 0 0.004 condition stop periodic stop
ball create position (0.001,0.001,0.001) radius 0.0004
ball create position (0.003,0.003,0.003) radius 0.0004
";

#[test]
fn gradient_command() {
    let mut s = session();
    ok(&mut s, SETUP);
    ok(&mut s, "fluid gradient (1.6965e6,0,0) porosity 0.5");
    {
        let m = s.model();
        let f = m.world.fluid().unwrap();
        match &f.mode {
            Mode::Gradient(g) => {
                assert_eq!(g.porosity, Porosity::Fixed(0.5));
                assert_eq!(g.gradient.x, 1.6965e6);
            }
            _ => panic!("gradient mode"),
        }
    }
    ok(&mut s, "model cycle 1");
    let fx = s.model().world.fluid_force(0).x;
    let v = 4.0 / 3.0 * std::f64::consts::PI * 0.0004f64.powi(3);
    assert!((fx / (-1.6965e6 / 0.5 * v) - 1.0).abs() < 1e-12);
    // Abbreviations; local porosity by default, cells and interval.
    ok(&mut s, "flu grad 1e5 0 0 cells 2 2 2 interval 4");
    {
        let m = s.model();
        let f = m.world.fluid().unwrap();
        assert_eq!(f.grid.as_ref().unwrap().n, [2, 2, 2]);
        assert_eq!(f.interval(), 4);
    }
    let out = ok(&mut s, "fluid list");
    assert!(out.contains("local porosity"), "{out}");
    // Errors point at the value and change nothing.
    let before = format!("{:?}", s.model().world.fluid().unwrap().mode);
    let e = fails(&mut s, "fluid gradient (1,0,0) porosity 1.5");
    assert_eq!((e.error.line, e.error.col), (1, 33), "{e}");
    let e = fails(&mut s, "fluid gradient (1,0,0) cells 20 2 2");
    assert!(e.error.message.contains("finer than a ball"), "{e}");
    assert_eq!(e.error.col, 30, "{e}");
    assert_eq!(
        before,
        format!("{:?}", s.model().world.fluid().unwrap().mode)
    );
    ok(&mut s, "fluid off");
    assert!(s.model().world.fluid().is_none());
    assert!(ok(&mut s, "fluid list").contains("off"));
}

#[test]
fn grid_command() {
    let mut s = session();
    ok(&mut s, SETUP);
    ok(&mut s, "fluid grid cells 2 1 2 viscosity 1.002e-3 density 998.2 inlet x-low 100 outlet x-high 0 interval 5");
    {
        let m = s.model();
        let f = m.world.fluid().unwrap();
        match &f.mode {
            Mode::Grid(g) => {
                assert_eq!(g.inlet, Some((Face::XLow, 100.0)));
                assert_eq!(g.outlet, Some((Face::XHigh, 0.0)));
                assert_eq!(g.interval, 5);
                assert_eq!(g.cells, [2, 1, 2]);
            }
            _ => panic!("grid mode"),
        }
    }
    ok(&mut s, "model cycle 1");
    let out = ok(&mut s, "fluid list");
    assert!(out.contains("inlet x-low at 100 Pa"), "{out}");
    let e = fails(
        &mut s,
        "fluid grid cells 2 1 2 viscosity -1e-3 density 998.2",
    );
    assert_eq!(e.error.col, 34, "{e}");
    assert!(e.error.message.contains("viscosity"), "{e}");
    let e = fails(
        &mut s,
        "fluid grid cells 2 1 2 viscosity 1e-3 density 998.2 inlet y-low 100",
    );
    assert!(e.error.message.contains("periodic"), "{e}");
    let e = fails(
        &mut s,
        "fluid grid cells 8 1 2 viscosity 1e-3 density 998.2",
    );
    assert!(e.error.message.contains("finer than a ball"), "{e}");
    let e = fails(
        &mut s,
        "fluid grid cells 2 1 2 viscosity 1e-3 density 998.2 interval 0",
    );
    assert!(e.error.message.contains("interval"), "{e}");
    // The grid of before is still there.
    assert!(matches!(
        s.model().world.fluid().unwrap().mode,
        Mode::Grid(_)
    ));
}

#[test]
fn rhai_functions() {
    let mut s = session();
    ok(&mut s, SETUP);
    ok(
        &mut s,
        "define
  pressure_gradient(vec3(1e5, 0, 0), 0.4);
  fluid_update();
  let f = ball(0).force_fluid;
  if f.x >= 0.0 { throw \"drag must push down the gradient\"; }
  fluid_grid(#{cells: [2, 1, 2], viscosity: 1.002e-3, density: 998.2, inlet: [\"x-low\", 50.0], outlet: [\"x-high\", 0.0]});
  fluid_update();
  let g = fluid_cells();
  if g.count != 4 { throw \"4 cells\"; }
  let c = fluid_cell(1, 0, 1);
  if c.porosity <= 0.0 || c.porosity >= 1.0 { throw \"porosity\"; }
  let p = fluid_field(\"pressure\");
  if p.len() != 4 || p[0] <= p[1] { throw `pressure falls along x: ${p}`; }
  let n = fluid_field(\"porosity\");
  print(`ok ${n.len()} ${c.pressure}`);
  pressure_gradient(vec3(1e5, 0, 0), #{porosity: \"local\", cells: [1, 1, 1], interval: 2});
end",
    );
    assert!(matches!(
        s.model().world.fluid().unwrap().mode,
        Mode::Gradient(_)
    ));
    let e = fails(
        &mut s,
        "define\n  fluid_grid(#{cells: [2, 1, 2], viscosity: -1.0, density: 998.2});\nend",
    );
    assert!(e.to_string().contains("viscosity"), "{e}");
    let e = fails(&mut s, "define\n  fluid_cell(5, 0, 0);\nend");
    assert!(e.to_string().contains("outside the grid"), "{e}");
    let e = fails(&mut s, "define\n  fluid_field(\"colour\");\nend");
    assert!(e.to_string().contains("unknown fluid field"), "{e}");
}

#[test]
fn help_fluid() {
    let mut s = session();
    let out = ok(&mut s, "help fluid");
    for want in [
        "fluid gradient",
        "fluid grid",
        "Pa/m",
        "Pa s",
        "kg/m^3",
        "pressure_gradient",
        "fluid_cell",
    ] {
        assert!(out.contains(want), "`help fluid` lacks {want}:\n{out}");
    }
    let out = ok(&mut s, "help fluid grid");
    for want in ["3.28", "3.29", "3.32", "no-flow", "viscosity", "Pa s"] {
        assert!(out.contains(want), "`help fluid grid` lacks {want}:\n{out}");
    }
    let out = ok(&mut s, "help fluid gradient");
    assert!(out.contains("3.26") && out.contains("Pa/m"), "{out}");
}
