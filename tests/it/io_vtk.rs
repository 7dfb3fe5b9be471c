//! VTK files read back and agree with the model, bit for bit: a reader written here (XML
//! parsed with roxmltree, binary arrays base64-decoded) and, where Python's `vtk` package is
//! installed (`pip install vtk`), VTK's own XML reader.
use ballast::core::balls::fix;
use ballast::core::bond::{parallel_section, BondKind, BondParams, BondTarget};
use ballast::core::rng::Rng;
use ballast::core::*;
use ballast::io::fields::mean_stress;
use ballast::io::save::VtkSeriesState;
use ballast::io::vtk::{self, base64_decode, Encoding};
use std::path::{Path, PathBuf};

fn pack() -> World {
    let mut w = World::new();
    // Damped, so the pack settles into lasting contacts within the 1,500 steps.
    let mat = Material {
        kn: 1e4,
        ks: 5e3,
        friction: 0.4,
        damp_normal: 0.3,
        ..Material::default()
    };
    w.set_contact_model(LawKind::Linear, mat, None).unwrap();
    w.set_gravity(vec3(0.0, 0.0, -9.81)).unwrap();
    w.set_domain(
        vec3(0.0, 0.0, 0.0),
        vec3(0.05, 0.05, 0.1),
        [Condition::Stop; 3],
    )
    .unwrap();
    w.add_wall(Wall::new(
        "floor",
        WallShape::Plane,
        vec3(0.0, 0.0, 0.0),
        vec3(0.0, 0.0, 1.0),
    ))
    .unwrap();
    let rect = WallShape::Rect {
        u: vec3(1.0, 0.0, 0.0),
        v: vec3(0.0, 0.0, 1.0),
        half_u: 0.025,
        half_v: 0.05,
    };
    w.add_wall(Wall::new(
        "back",
        rect,
        vec3(0.025, 0.05, 0.05),
        vec3(0.0, -1.0, 0.0),
    ))
    .unwrap();
    let mut rng = Rng::new(1);
    for k in 0..6 {
        for j in 0..4 {
            for i in 0..4 {
                let p = vec3(
                    0.006 + 0.0115 * i as f64,
                    0.006 + 0.0115 * j as f64,
                    0.005 + 0.0105 * k as f64,
                );
                w.add_ball(p, 0.005 * rng.range(0.9, 1.1), 2650.0, 0)
                    .unwrap();
            }
        }
    }
    for i in 0..w.balls().len() {
        w.set_local_damping(i, 0.7).unwrap();
    }
    w.set_timestep(Timestep::Auto {
        safety: 0.5,
        interval: 1,
    })
    .unwrap();
    w.cycle(1500, |_| false).unwrap();
    w
}

struct Vtp {
    doc_text: String,
}

impl Vtp {
    fn load(p: &Path) -> Vtp {
        Vtp {
            doc_text: std::fs::read_to_string(p).unwrap(),
        }
    }
    fn doc(&self) -> roxmltree::Document<'_> {
        roxmltree::Document::parse(&self.doc_text).expect("well-formed XML")
    }
    fn piece_attr(&self, name: &str) -> usize {
        let d = self.doc();
        let piece = d
            .descendants()
            .find(|n| n.has_tag_name("Piece"))
            .expect("a Piece");
        piece.attribute(name).unwrap().parse().unwrap()
    }
    /// The values of the DataArray called `name` under the element `parent` (as raw f64 bits
    /// for Float64, values for Int64).
    fn array(&self, parent: &str, name: &str) -> (String, usize, Vec<u64>) {
        let d = self.doc();
        let sec = d
            .descendants()
            .find(|n| n.has_tag_name(parent))
            .unwrap_or_else(|| panic!("no {parent}"));
        let a = sec
            .children()
            .find(|n| n.has_tag_name("DataArray") && n.attribute("Name") == Some(name))
            .unwrap_or_else(|| panic!("no array {name} in {parent}"));
        let ty = a.attribute("type").unwrap().to_string();
        let comps: usize = a.attribute("NumberOfComponents").unwrap().parse().unwrap();
        let text = a.text().unwrap_or("");
        let vals: Vec<u64> = match a.attribute("format").unwrap() {
            "ascii" => text
                .split_whitespace()
                .map(|t| {
                    if ty == "Float64" {
                        t.parse::<f64>().unwrap().to_bits()
                    } else {
                        t.parse::<i64>().unwrap() as u64
                    }
                })
                .collect(),
            "binary" => {
                let bytes = base64_decode(text).expect("valid base64");
                let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
                assert_eq!(n, bytes.len() - 8, "{name}: header byte count");
                bytes[8..]
                    .chunks(8)
                    .map(|c| u64::from_le_bytes(c.try_into().unwrap()))
                    .collect()
            }
            f => panic!("format {f}"),
        };
        (ty, comps, vals)
    }
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}
fn vbits(v: &[Vec3]) -> Vec<u64> {
    v.iter()
        .flat_map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-vtk-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn vtp_files_read_back_and_agree_with_the_model() {
    let w = pack();
    let contacts = w.contacts();
    assert!(contacts.len() > 50, "{} contacts", contacts.len());
    let wall_contacts = contacts
        .iter()
        .filter(|c| matches!(c.other, ballast::core::world::Other::Wall(_)))
        .count();
    assert!(wall_contacts > 0);
    for enc in [Encoding::Base64, Encoding::Ascii] {
        let d = dir(&format!("{enc:?}"));
        let prefix = d.join("run").to_string_lossy().into_owned();
        let mut series = VtkSeriesState {
            prefix: prefix.clone(),
            every: 0,
            written: vec![],
            ascii: false,
        };
        let files = vtk::export(&w, &mut series, enc).unwrap();
        // Four parts and five series files.
        assert_eq!(files.len(), 9, "{files:?}");
        let b = w.balls();
        let n = b.len();

        let balls = Vtp::load(&vtk::part_path(&prefix, "balls", w.step_count()));
        assert_eq!(balls.piece_attr("NumberOfPoints"), n);
        assert_eq!(balls.piece_attr("NumberOfVerts"), n);
        assert_eq!(balls.array("Points", "Points").2, vbits(&b.pos));
        assert_eq!(balls.array("PointData", "radius").2, bits(&b.radius));
        let (ty, comps, vel) = balls.array("PointData", "velocity");
        assert_eq!((ty.as_str(), comps), ("Float64", 3));
        assert_eq!(vel, vbits(&b.vel));
        assert_eq!(balls.array("PointData", "spin").2, vbits(&b.spin));
        assert_eq!(balls.array("PointData", "force").2, vbits(&b.force));
        assert_eq!(
            balls.array("PointData", "mean_stress").2,
            bits(&mean_stress(&w))
        );
        let ids: Vec<u64> = b.id.iter().map(|&i| i as u64).collect();
        assert_eq!(balls.array("PointData", "id").2, ids);
        assert_eq!(
            balls.array("PointData", "group").2,
            b.group.iter().map(|&g| g as u64).collect::<Vec<_>>()
        );
        assert_eq!(
            balls.array("FieldData", "TimeValue").2,
            vec![w.time().to_bits()]
        );
        assert_eq!(balls.array("Verts", "offsets").2.len(), n);

        let c = Vtp::load(&vtk::part_path(&prefix, "contacts", w.step_count()));
        assert_eq!(c.piece_attr("NumberOfLines"), contacts.len());
        let fnorm: Vec<f64> = contacts.iter().map(|c| c.force_normal).collect();
        assert_eq!(c.array("CellData", "force_normal").2, bits(&fnorm));
        let fs: Vec<Vec3> = contacts.iter().map(|c| c.force_shear).collect();
        assert_eq!(c.array("CellData", "force_shear").2, vbits(&fs));
        // Each line starts at its first ball's centre.
        let pts = c.array("Points", "Points").2;
        for (k, ct) in contacts.iter().enumerate() {
            let p = b.pos[ct.ball1];
            assert_eq!(
                &pts[6 * k..6 * k + 3],
                &[p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]
            );
        }

        let walls = Vtp::load(&vtk::part_path(&prefix, "walls", w.step_count()));
        assert_eq!(walls.piece_attr("NumberOfPolys"), 2);
        let offs = walls.array("Polys", "offsets").2;
        assert!(offs[0] >= 3 && offs[1] - offs[0] == 4, "{offs:?}");
        // The floor polygon is the domain's bottom face: every corner at z = 0.
        let wp = walls.array("Points", "Points").2;
        for k in 0..offs[0] as usize {
            assert_eq!(f64::from_bits(wp[3 * k + 2]), 0.0);
        }

        // No bonds: an empty bonds part, so the series stays complete.
        let bonds = Vtp::load(&vtk::part_path(&prefix, "bonds", w.step_count()));
        assert_eq!(
            (
                bonds.piece_attr("NumberOfLines"),
                bonds.piece_attr("NumberOfPoints")
            ),
            (0, 0)
        );

        // The series files name every part.
        for pvd in [
            "run.pvd",
            "run_balls.pvd",
            "run_contacts.pvd",
            "run_walls.pvd",
            "run_bonds.pvd",
        ] {
            let text = std::fs::read_to_string(d.join(pvd)).unwrap();
            let doc = roxmltree::Document::parse(&text).unwrap();
            for ds in doc.descendants().filter(|n| n.has_tag_name("DataSet")) {
                assert!(d.join(ds.attribute("file").unwrap()).exists());
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}

#[test]
fn series_accumulates_steps() {
    let mut w = pack();
    let d = dir("series");
    let prefix = d.join("s").to_string_lossy().into_owned();
    let mut series = VtkSeriesState {
        prefix,
        every: 100,
        written: vec![],
        ascii: false,
    };
    for _ in 0..3 {
        vtk::export(&w, &mut series, Encoding::Base64).unwrap();
        w.cycle(100, |_| false).unwrap();
    }
    vtk::export(&w, &mut series, Encoding::Base64).unwrap();
    vtk::export(&w, &mut series, Encoding::Base64).unwrap(); // same step again: replaced
    assert_eq!(series.written.len(), 4);
    let text = std::fs::read_to_string(d.join("s_balls.pvd")).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let times: Vec<f64> = doc
        .descendants()
        .filter(|n| n.has_tag_name("DataSet"))
        .map(|n| n.attribute("timestep").unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 4);
    assert!(times.windows(2).all(|p| p[1] > p[0]), "{times:?}");
    let all = std::fs::read_to_string(d.join("s.pvd")).unwrap();
    assert_eq!(all.matches("<DataSet").count(), 16);
    let _ = std::fs::remove_dir_all(&d);
}

const R: f64 = 1e-3;
/// Parallel bond normal stiffness per area, Pa/m.
const PB_KN: f64 = 1e12;

/// Three bonded pairs along x, in the plane y = 0: A (contact bond, at rest: intact), B
/// (contact bond pulled apart: broken in tension), C (parallel bond across a 0.1 µm gap, ball
/// 5 drawn away at 1 mm/s: intact, in tension). 4500 steps of 1 µs.
fn bonded_pairs() -> World {
    let mut w = World::new();
    let gap = 1e-4 * R;
    let place = [
        (0.0, 0.0, 0),
        (2.0 * R, 0.0, 0),
        (0.0, -4.0 * R, 0),
        (2.0 * R, -4.0 * R, 0),
        (0.0, -8.0 * R, 1),
        (2.0 * R + gap, -8.0 * R, 1),
    ];
    let g1 = w.group_id("pb").unwrap();
    assert_eq!(g1, 1);
    for (x, z, g) in place {
        w.add_ball(vec3(x, 0.0, z), R, 2650.0, g).unwrap();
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
            &BondTarget {
                group: Some(0),
                gap: 0.0,
            },
        )
        .unwrap();
    assert_eq!(made, 2);
    let made = w
        .install_bonds(
            BondParams::parallel(PB_KN, PB_KN, 1e9, 1e9, 1.0),
            &BondTarget {
                group: Some(1),
                gap: 2.0 * gap,
            },
        )
        .unwrap();
    assert_eq!(made, 1);
    w.set_timestep(Timestep::Fixed(1e-6)).unwrap();
    for i in 0..6 {
        w.set_fixity(i, fix::VEL | fix::SPIN);
    }
    w.balls_mut().vel_mut()[3] = vec3(1e-2, 0.0, 0.0);
    w.balls_mut().vel_mut()[5] = vec3(1e-3, 0.0, 0.0);
    w.cycle(1500, |_| false).unwrap();
    w.balls_mut().vel_mut()[3] = vec3(1.0, 0.0, 0.0);
    w.cycle(3000, |_| false).unwrap();
    w
}

#[test]
fn bonds_part_agrees_with_the_bond_set() {
    let w = bonded_pairs();
    let segs = w.bonds().segments(w.balls(), w.domain());
    assert_eq!(segs.len(), 3);
    assert_eq!(
        segs.iter().map(|s| s.broken.is_some()).collect::<Vec<_>>(),
        [false, true, false]
    );
    for enc in [Encoding::Base64, Encoding::Ascii] {
        let d = dir(&format!("bonds-{enc:?}"));
        let prefix = d.join("b").to_string_lossy().into_owned();
        let mut series = VtkSeriesState {
            prefix: prefix.clone(),
            every: 0,
            written: vec![],
            ascii: false,
        };
        vtk::export(&w, &mut series, enc).unwrap();
        let v = Vtp::load(&vtk::part_path(&prefix, "bonds", w.step_count()));
        assert_eq!(v.piece_attr("NumberOfLines"), segs.len());
        assert_eq!(v.piece_attr("NumberOfPoints"), 2 * segs.len());
        let int = |name: &str| {
            v.array("CellData", name)
                .2
                .iter()
                .map(|&x| x as i64)
                .collect::<Vec<i64>>()
        };
        let intact: Vec<i64> = segs.iter().map(|s| s.broken.is_none() as i64).collect();
        assert_eq!(int("intact"), intact);
        assert_eq!(
            int("intact").iter().sum::<i64>() as usize,
            w.bonds().intact_count()
        );
        assert_eq!(int("kind"), [1, 1, 2]);
        assert_eq!(int("break_mode"), [0, 1, 0]);
        let steps: Vec<i64> = segs.iter().map(|s| s.broken_step as i64).collect();
        assert_eq!(int("break_step"), steps);
        assert_eq!(steps[1] as u64, w.bonds().events[0].step);
        assert!(
            steps[1] > 900 && steps[1] < 1100,
            "pair B broke at step {}",
            steps[1]
        );
        assert_eq!(
            int("ball1"),
            segs.iter().map(|s| s.ball1 as i64).collect::<Vec<_>>()
        );
        assert_eq!(
            int("ball2"),
            segs.iter().map(|s| s.ball2 as i64).collect::<Vec<_>>()
        );
        let ends: Vec<Vec3> = segs.iter().flat_map(|s| [s.from, s.to]).collect();
        assert_eq!(v.array("Points", "Points").2, vbits(&ends));
        // The parallel bond's load, bit for bit from its record, and against k̄_n A Δx.
        let fnorm: Vec<f64> = w.bonds().list.iter().map(|b| b.force_n).collect();
        assert_eq!(v.array("CellData", "force_normal").2, bits(&fnorm));
        let mb: Vec<Vec3> = w.bonds().list.iter().map(|b| b.moment_b).collect();
        assert_eq!(v.array("CellData", "moment_bending").2, vbits(&mb));
        let (_, area, _, _) = parallel_section(1.0, R, R);
        let dx = 4500.0 * 1e-3 * 1e-6;
        let f_expected = -PB_KN * area * dx;
        let f = f64::from_bits(v.array("CellData", "force_normal").2[2]);
        let sigma = f64::from_bits(v.array("CellData", "tensile_stress").2[2]);
        println!("parallel bond: F_n {f:.9e} N vs -k A dx {f_expected:.9e} N; sigma {sigma:.6e} Pa vs k dx {:.6e} Pa", PB_KN * dx);
        assert!((f / f_expected - 1.0).abs() < 1e-6, "{f} vs {f_expected}");
        assert!((sigma / (PB_KN * dx) - 1.0).abs() < 1e-6, "{sigma}");
        // Force-only and broken bonds carry no bond load of their own.
        for k in [0, 1] {
            assert_eq!(
                f64::from_bits(v.array("CellData", "force_normal").2[k]),
                0.0
            );
            assert_eq!(
                f64::from_bits(v.array("CellData", "tensile_stress").2[k]),
                0.0
            );
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// VTK's own reader, when Python's `vtk` is installed; says so and passes when it is not.
#[test]
fn python_vtk_reads_the_files() {
    let ok = std::process::Command::new("python3")
        .args(["-c", "import vtk"])
        .output()
        .map(|o| o.status.success());
    if !matches!(ok, Ok(true)) {
        println!("python3 `vtk` package not installed: VTK's own reader not run (pip install vtk)");
        return;
    }
    let w = pack();
    let d = dir("py");
    let prefix = d.join("py").to_string_lossy().into_owned();
    let mut series = VtkSeriesState {
        prefix: prefix.clone(),
        every: 0,
        written: vec![],
        ascii: false,
    };
    vtk::export(&w, &mut series, Encoding::Base64).unwrap();
    let script = r#"
import sys, vtk
from vtk.util.numpy_support import vtk_to_numpy
def read(p):
    r = vtk.vtkXMLPolyDataReader(); r.SetFileName(p); r.Update()
    if r.GetErrorCode() != 0: sys.exit('read error %s' % p)
    return r.GetOutput()
b = read(sys.argv[1]); c = read(sys.argv[2]); w = read(sys.argv[3])
pd = b.GetPointData()
print(b.GetNumberOfPoints(), c.GetNumberOfCells(), w.GetNumberOfCells())
print(repr(float(vtk_to_numpy(pd.GetArray('radius')).sum())))
print(repr(float(vtk_to_numpy(b.GetPoints().GetData())[:, 2].sum())))
print(repr(float(vtk_to_numpy(c.GetCellData().GetArray('force_normal')).sum())))
r = vtk.vtkPVDReader() if hasattr(vtk, 'vtkPVDReader') else None
"#;
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(vtk::part_path(&prefix, "balls", w.step_count()))
        .arg(vtk::part_path(&prefix, "contacts", w.step_count()))
        .arg(vtk::part_path(&prefix, "walls", w.step_count()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python vtk failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let contacts = w.contacts();
    assert_eq!(
        lines[0],
        format!("{} {} {}", w.balls().len(), contacts.len(), w.walls().len())
    );
    // Sums in the same order as numpy's pairwise summation are not guaranteed: compare closely.
    let close =
        |s: &str, v: f64| (s.parse::<f64>().unwrap() - v).abs() <= 1e-12 * v.abs().max(1e-300);
    assert!(
        close(lines[1], w.balls().radius.iter().sum()),
        "{}",
        lines[1]
    );
    assert!(
        close(lines[2], w.balls().pos.iter().map(|p| p.z).sum()),
        "{}",
        lines[2]
    );
    assert!(
        close(lines[3], contacts.iter().map(|c| c.force_normal).sum()),
        "{}",
        lines[3]
    );
    println!(
        "python vtk read {} balls, {} contacts, {} walls",
        w.balls().len(),
        contacts.len(),
        w.walls().len()
    );
    let _ = std::fs::remove_dir_all(&d);
}
