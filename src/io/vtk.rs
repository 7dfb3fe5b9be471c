//! VTK XML PolyData (`.vtp`) files and `.pvd` time series for ParaView, written by hand (the
//! format is plain XML; no maintained Rust VTK writer fits better).
//!
//! One export writes four files, `PREFIX_balls_STEP.vtp`, `PREFIX_contacts_STEP.vtp`,
//! `PREFIX_walls_STEP.vtp` and `PREFIX_bonds_STEP.vtp` (STEP zero-padded to 9 digits), and
//! rewrites five series files: `PREFIX_balls.pvd`, `PREFIX_contacts.pvd`, `PREFIX_walls.pvd`,
//! `PREFIX_bonds.pvd` and `PREFIX.pvd` (all four as parts of one multiblock). Every file
//! carries the model time as the `TimeValue` field.
//!
//! - balls: one point (vertex cell) per ball, point data `id`, `group`, `radius` [m], `mass`
//!   [kg], `velocity` [m/s], `spin` [rad/s], `force` [N] (resultant of the last step),
//!   `force_applied` [N], `mean_stress` [Pa, compression positive], `coordination` [-].
//!   In ParaView: Glyph filter, sphere glyph, scale by `radius`, scale factor 2.
//! - contacts: one line per touching contact, from the first ball's centre to the other ball's
//!   centre (its periodic image across a periodic boundary) or to the contact point on a wall;
//!   cell data `force_normal` [N], `force_shear` [N], `force` [N] (on the first ball), `normal`,
//!   `overlap` [m], `rolling_moment` [N·m, on the first ball], `ball1` (id), `ball2` (id, or
//!   −1 − wall index for a wall).
//! - walls: one polygon per wall (an infinite plane clipped to the domain), cell data `wall`
//!   (index), `force` [N], `normal_stress` [Pa], `velocity` [m/s]; the wall names are in the
//!   file's `wall_names` comment and in order of `wall`.
//! - bonds: one line per bond, intact or broken, from the first ball's centre to the second's
//!   (its periodic image nearest the first), in the order of `BondSet::list`; cell data
//!   `kind` (0 cohesion, 1 contact bond, 2 parallel bond), `intact` (1 or 0), `break_mode`
//!   (0 intact, 1 tension, 2 shear), `break_step`, `ball1`, `ball2` (ids), and the parallel
//!   bond's own load: `force_normal` [N, compression positive], `force_shear` [N, on ball1],
//!   `moment_twist` [N·m], `moment_bending` [N·m, on ball1], `tensile_stress` and
//!   `shear_stress` [Pa, beam theory on the disc's rim]. These are 0 for force-only bonds
//!   (their force is the contact's, in the contacts part) and for broken bonds. An empty
//!   file (no lines) when the model has no bonds, so the series stays complete.
//!
//! Arrays are Float64 (exact) or Int64, binary (base64, the default) or ASCII.

use super::fields::{coordination, mean_stress, wall_outline};
use super::save::VtkSeriesState;
use super::write_atomic;
use super::{IoError, IoResult};
use crate::core::bond::{parallel_stresses, BondKind, BreakMode};
use crate::core::world::Other;
use crate::core::{Real, Vec3, World};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How array values are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Text, shortest round-trip decimal form of each value (exact, larger).
    Ascii,
    /// Base64 of the little-endian bytes, with a UInt64 byte-count header (exact, compact).
    Base64,
}

enum Data<'a> {
    F64(&'a [f64]),
    I64(&'a [i64]),
}

struct Xml {
    s: String,
    enc: Encoding,
}

impl Xml {
    fn new(enc: Encoding) -> Xml {
        let mut s = String::with_capacity(1 << 16);
        s.push_str("<?xml version=\"1.0\"?>\n");
        s.push_str(
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n",
        );
        Xml { s, enc }
    }

    fn array(&mut self, name: &str, comps: usize, data: Data) {
        let (ty, n) = match &data {
            Data::F64(d) => ("Float64", d.len()),
            Data::I64(d) => ("Int64", d.len()),
        };
        let format = match self.enc {
            Encoding::Ascii => "ascii",
            Encoding::Base64 => "binary",
        };
        let _ = write!(self.s, "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"{format}\"");
        if comps == 1 && (name == "TimeValue" || name == "CYCLE") {
            let _ = write!(self.s, " NumberOfTuples=\"{n}\"");
        }
        self.s.push_str(">\n");
        match self.enc {
            Encoding::Ascii => {
                let mut col = 0;
                match data {
                    Data::F64(d) => {
                        for v in d {
                            // `{:?}` prints the shortest decimal that round-trips.
                            let _ = write!(self.s, "{v:?} ");
                            col += 1;
                            if col % 12 == 0 {
                                self.s.push('\n');
                            }
                        }
                    }
                    Data::I64(d) => {
                        for v in d {
                            let _ = write!(self.s, "{v} ");
                            col += 1;
                            if col % 24 == 0 {
                                self.s.push('\n');
                            }
                        }
                    }
                }
            }
            Encoding::Base64 => {
                let mut bytes = Vec::with_capacity(8 + 8 * n);
                bytes.extend_from_slice(&((8 * n) as u64).to_le_bytes());
                match data {
                    Data::F64(d) => d
                        .iter()
                        .for_each(|v| bytes.extend_from_slice(&v.to_le_bytes())),
                    Data::I64(d) => d
                        .iter()
                        .for_each(|v| bytes.extend_from_slice(&v.to_le_bytes())),
                }
                base64_into(&bytes, &mut self.s);
            }
        }
        self.s.push_str("\n</DataArray>\n");
    }

    fn vec_array(&mut self, name: &str, v: &[Vec3]) {
        let flat: Vec<f64> = v.iter().flat_map(|x| [x.x, x.y, x.z]).collect();
        self.array(name, 3, Data::F64(&flat));
    }

    fn field_data(&mut self, time: Real, step: u64) {
        self.s.push_str("<FieldData>\n");
        self.array("TimeValue", 1, Data::F64(&[time]));
        self.array("CYCLE", 1, Data::I64(&[step as i64]));
        self.s.push_str("</FieldData>\n");
    }

    fn finish(mut self) -> String {
        self.s.push_str("</PolyData>\n</VTKFile>\n");
        self.s
    }

    /// The points and the `m` two-point lines (point 2k to 2k+1) of a piece of segments, then
    /// the end of the document.
    fn lines_and_finish(mut self, pts: &[Vec3], m: usize) -> String {
        self.s.push_str("<Points>\n");
        self.vec_array("Points", pts);
        self.s.push_str("</Points>\n<Lines>\n");
        let conn: Vec<i64> = (0..2 * m as i64).collect();
        let offs: Vec<i64> = (1..=m as i64).map(|k| 2 * k).collect();
        self.array("connectivity", 1, Data::I64(&conn));
        self.array("offsets", 1, Data::I64(&offs));
        self.s.push_str("</Lines>\n</Piece>\n");
        self.finish()
    }
}

/// Base64 (RFC 4648, with padding) of `bytes`, appended to `out`.
pub fn base64_into(bytes: &[u8], out: &mut String) {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    out.reserve(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        out.push(T[(n >> 18) as usize & 63] as char);
        out.push(T[(n >> 12) as usize & 63] as char);
        out.push(if c.len() > 1 {
            T[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if c.len() > 2 {
            T[n as usize & 63] as char
        } else {
            '='
        });
    }
}

/// Decode base64 (as [`base64_into`] writes it; whitespace ignored). For readers and tests.
pub fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        } as u32)
    };
    let clean: Vec<u8> = text.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
    if !clean.len().is_multiple_of(4) {
        return None;
    }
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    for q in clean.chunks(4) {
        let pad = q.iter().rev().take_while(|&&c| c == b'=').count();
        let mut n = 0u32;
        for (k, &c) in q.iter().enumerate() {
            n <<= 6;
            if k < 4 - pad {
                n |= val(c)?;
            }
        }
        let b = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
        out.extend_from_slice(&b[..3 - pad]);
    }
    Some(out)
}

/// The balls as a `.vtp` document.
pub fn balls_vtp(world: &World, enc: Encoding) -> String {
    let b = world.balls();
    let n = b.len();
    let stress = mean_stress(world);
    let coord: Vec<i64> = coordination(world).into_iter().map(i64::from).collect();
    let mut x = Xml::new(enc);
    x.field_data(world.time(), world.step_count());
    let _ = writeln!(x.s, "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">");
    x.s.push_str("<PointData Scalars=\"mean_stress\" Vectors=\"velocity\">\n");
    let ids: Vec<i64> = b.id.iter().map(|&i| i as i64).collect();
    x.array("id", 1, Data::I64(&ids));
    let groups: Vec<i64> = b.group.iter().map(|&g| g as i64).collect();
    x.array("group", 1, Data::I64(&groups));
    x.array("radius", 1, Data::F64(&b.radius));
    x.array("mass", 1, Data::F64(&b.mass));
    x.vec_array("velocity", &b.vel);
    x.vec_array("spin", &b.spin);
    x.vec_array("force", &b.force);
    let applied: Vec<_> = (0..b.len()).map(|i| b.applied(i)).collect();
    x.vec_array("force_applied", &applied);
    x.array("mean_stress", 1, Data::F64(&stress));
    x.array("coordination", 1, Data::I64(&coord));
    x.s.push_str("</PointData>\n<Points>\n");
    x.vec_array("Points", &b.pos);
    x.s.push_str("</Points>\n<Verts>\n");
    let conn: Vec<i64> = (0..n as i64).collect();
    let offs: Vec<i64> = (1..=n as i64).collect();
    x.array("connectivity", 1, Data::I64(&conn));
    x.array("offsets", 1, Data::I64(&offs));
    x.s.push_str("</Verts>\n</Piece>\n");
    x.finish()
}

/// The touching contacts as a `.vtp` document of lines.
pub fn contacts_vtp(world: &World, enc: Encoding) -> String {
    let b = world.balls();
    let contacts = world.contacts();
    let m = contacts.len();
    let mut pts = Vec::with_capacity(2 * m);
    let (mut fnorm, mut fshear, mut force, mut normal, mut overlap) = (
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
    );
    let (mut id1, mut id2) = (Vec::with_capacity(m), Vec::with_capacity(m));
    for c in &contacts {
        let a = c.ball1;
        pts.push(b.pos[a]);
        match c.other {
            Other::Ball(j) => {
                let dist = b.radius[a] + b.radius[j] - c.overlap;
                pts.push(b.pos[a] - c.normal * dist);
                id2.push(b.id[j] as i64);
            }
            Other::Wall(w) => {
                pts.push(b.pos[a] - c.normal * (b.radius[a] - c.overlap));
                id2.push(-1 - w as i64);
            }
        }
        id1.push(b.id[a] as i64);
        fnorm.push(c.force_normal);
        fshear.push(c.force_shear);
        force.push(c.force());
        normal.push(c.normal);
        overlap.push(c.overlap);
    }
    let mut x = Xml::new(enc);
    x.field_data(world.time(), world.step_count());
    let _ = writeln!(x.s, "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{m}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">", 2 * m);
    x.s.push_str("<CellData Scalars=\"force_normal\" Vectors=\"force\">\n");
    x.array("force_normal", 1, Data::F64(&fnorm));
    x.vec_array("force_shear", &fshear);
    x.vec_array("force", &force);
    x.vec_array("normal", &normal);
    x.array("overlap", 1, Data::F64(&overlap));
    let rolling: Vec<Vec3> = contacts.iter().map(|c| c.rolling_moment).collect();
    x.vec_array("rolling_moment", &rolling);
    x.array("ball1", 1, Data::I64(&id1));
    x.array("ball2", 1, Data::I64(&id2));
    x.s.push_str("</CellData>\n");
    x.lines_and_finish(&pts, m)
}

/// The walls as a `.vtp` document of polygons.
pub fn walls_vtp(world: &World, enc: Encoding) -> String {
    let nw = world.walls().len();
    let mut pts = Vec::new();
    let (mut conn, mut offs) = (Vec::new(), Vec::new());
    for w in 0..nw {
        for p in wall_outline(world, w) {
            conn.push(pts.len() as i64);
            pts.push(p);
        }
        offs.push(conn.len() as i64);
    }
    let idx: Vec<i64> = (0..nw as i64).collect();
    let force: Vec<Vec3> = world.walls().iter().map(|w| w.force).collect();
    let vel: Vec<Vec3> = world.walls().iter().map(|w| w.vel).collect();
    let stress: Vec<f64> = (0..nw)
        .map(|w| world.wall_stress(w).unwrap_or(f64::NAN))
        .collect();
    let mut x = Xml::new(enc);
    let names: Vec<String> = world
        .walls()
        .iter()
        .map(|w| xml_comment_safe(&w.name))
        .collect();
    let _ = writeln!(x.s, "<!-- wall_names: {} -->", names.join(" "));
    x.field_data(world.time(), world.step_count());
    let _ = writeln!(x.s, "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{nw}\">", pts.len());
    x.s.push_str("<CellData Scalars=\"normal_stress\" Vectors=\"force\">\n");
    x.array("wall", 1, Data::I64(&idx));
    x.vec_array("force", &force);
    x.array("normal_stress", 1, Data::F64(&stress));
    x.vec_array("velocity", &vel);
    x.s.push_str("</CellData>\n<Points>\n");
    x.vec_array("Points", &pts);
    x.s.push_str("</Points>\n<Polys>\n");
    x.array("connectivity", 1, Data::I64(&conn));
    x.array("offsets", 1, Data::I64(&offs));
    x.s.push_str("</Polys>\n</Piece>\n");
    x.finish()
}

/// The bonds (intact and broken) as a `.vtp` document of lines.
pub fn bonds_vtp(world: &World, enc: Encoding) -> String {
    let (b, set) = (world.balls(), world.bonds());
    // `segments` is in the order of `list`, whose records carry the parallel bond's load.
    let segs = set.segments(b, world.domain());
    let m = segs.len();
    let mut pts = Vec::with_capacity(2 * m);
    let (mut kind, mut intact, mut mode, mut step, mut id1, mut id2) = (
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
    );
    let (mut fnorm, mut fshear, mut mtwist, mut mbend, mut sigma, mut tau) = (
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
        Vec::with_capacity(m),
    );
    for (bd, sg) in set.list.iter().zip(&segs) {
        pts.push(sg.from);
        pts.push(sg.to);
        kind.push(match sg.kind {
            BondKind::Cohesion => 0,
            BondKind::Contact => 1,
            BondKind::Parallel => 2,
        });
        intact.push(sg.broken.is_none() as i64);
        mode.push(match sg.broken {
            None => 0,
            Some(BreakMode::Tension) => 1,
            Some(BreakMode::Shear) => 2,
        });
        step.push(sg.broken_step as i64);
        id1.push(sg.ball1 as i64);
        id2.push(sg.ball2 as i64);
        fnorm.push(bd.force_n);
        fshear.push(bd.force_s);
        mtwist.push(bd.moment_t);
        mbend.push(bd.moment_b);
        let (s, t) = match (sg.kind, set.params.get(bd.param as usize)) {
            (BondKind::Parallel, Some(bp)) if bd.intact() => {
                parallel_stresses(bd, bp, b.radius[bd.a as usize], b.radius[bd.b as usize])
            }
            _ => (0.0, 0.0),
        };
        sigma.push(s);
        tau.push(t);
    }
    let mut x = Xml::new(enc);
    x.s.push_str("<!-- kind: 0 cohesion, 1 contact, 2 parallel; break_mode: 0 intact, 1 tension, 2 shear -->\n");
    x.field_data(world.time(), world.step_count());
    let _ = writeln!(x.s, "<Piece NumberOfPoints=\"{}\" NumberOfVerts=\"0\" NumberOfLines=\"{m}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">", 2 * m);
    x.s.push_str("<CellData Scalars=\"intact\" Vectors=\"force_shear\">\n");
    x.array("kind", 1, Data::I64(&kind));
    x.array("intact", 1, Data::I64(&intact));
    x.array("break_mode", 1, Data::I64(&mode));
    x.array("break_step", 1, Data::I64(&step));
    x.array("ball1", 1, Data::I64(&id1));
    x.array("ball2", 1, Data::I64(&id2));
    x.array("force_normal", 1, Data::F64(&fnorm));
    x.vec_array("force_shear", &fshear);
    x.array("moment_twist", 1, Data::F64(&mtwist));
    x.vec_array("moment_bending", &mbend);
    x.array("tensile_stress", 1, Data::F64(&sigma));
    x.array("shear_stress", 1, Data::F64(&tau));
    x.s.push_str("</CellData>\n");
    x.lines_and_finish(&pts, m)
}

fn xml_comment_safe(s: &str) -> String {
    s.replace("--", "-").replace(' ', "_")
}

fn xml_attr(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The parts, one file each per export.
pub const PARTS: [&str; 4] = ["balls", "contacts", "walls", "bonds"];

/// File name of one part at one step: `PREFIX_balls_000001000.vtp`.
pub fn part_path(prefix: &str, part: &str, step: u64) -> PathBuf {
    PathBuf::from(format!("{prefix}_{part}_{step:09}.vtp"))
}

/// Write the four `.vtp` files for the current state and the `.pvd` series files, adding
/// this state to `series` (created on the first export with this prefix). Returns the paths
/// written. A second export at the same step replaces that step's files.
pub fn export(world: &World, series: &mut VtkSeriesState, enc: Encoding) -> IoResult<Vec<PathBuf>> {
    let prefix = series.prefix.clone();
    if prefix.is_empty() {
        return Err(IoError::Invalid("export vtk: empty file prefix".into()));
    }
    if let Some(dir) = Path::new(&prefix).parent() {
        if !dir.as_os_str().is_empty() && !dir.exists() {
            std::fs::create_dir_all(dir).map_err(|e| IoError::os(dir, e))?;
        }
    }
    let mut written = Vec::new();
    for part in PARTS {
        let text = match part {
            "balls" => balls_vtp(world, enc),
            "contacts" => contacts_vtp(world, enc),
            "walls" => walls_vtp(world, enc),
            _ => bonds_vtp(world, enc),
        };
        let path = part_path(&prefix, part, world.step_count());
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    series.written.retain(|&(_, s)| s != world.step_count());
    series.written.push((world.time(), world.step_count()));
    series.written.sort_by_key(|&(_, s)| s);
    written.extend(write_pvd(series)?);
    Ok(written)
}

/// Rewrite the `.pvd` series files of `series`.
pub fn write_pvd(series: &VtkSeriesState) -> IoResult<Vec<PathBuf>> {
    let prefix = &series.prefix;
    let file_name = |part: &str, step: u64| -> String {
        part_path(prefix, part, step)
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let head = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<Collection>\n";
    let tail = "</Collection>\n</VTKFile>\n";
    let mut out = Vec::new();
    let mut all = String::from(head);
    for (k, part) in PARTS.iter().enumerate() {
        let mut s = String::from(head);
        for &(t, step) in &series.written {
            let f = xml_attr(&file_name(part, step));
            let _ = writeln!(
                s,
                "<DataSet timestep=\"{t:?}\" group=\"\" part=\"0\" file=\"{f}\"/>"
            );
            let _ = writeln!(all, "<DataSet timestep=\"{t:?}\" group=\"\" part=\"{k}\" name=\"{part}\" file=\"{f}\"/>");
        }
        s.push_str(tail);
        let path = PathBuf::from(format!("{prefix}_{part}.pvd"));
        write_atomic(&path, s.as_bytes())?;
        out.push(path);
    }
    all.push_str(tail);
    let path = PathBuf::from(format!("{prefix}.pvd"));
    write_atomic(&path, all.as_bytes())?;
    out.push(path);
    Ok(out)
}
