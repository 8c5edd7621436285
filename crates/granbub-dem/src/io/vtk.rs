//! VTK XML output for ParaView/VisIt.
//!
//! * [`write_vtu`]: particles as a VTK XML `UnstructuredGrid` (`.vtu`), one
//!   `VTK_VERTEX` cell per particle.
//! * [`write_vti_cell_data`]: cell-centred grid fields as a VTK XML
//!   `ImageData` (`.vti`).
//! * [`PvdCollection`]: a ParaView `.pvd` time collection (`type="Collection"`)
//!   referencing those files, with several parts per time step.
//!
//! The data files use VTK XML format version 1.0 with `header_type="UInt64"`,
//! little-endian, and all arrays in one `<AppendedData encoding="raw">` block:
//! each array is a UInt64 byte count followed by its raw values, and every
//! `DataArray` carries its byte `offset` from the `_` marker. All files are
//! written through [`write_atomic`], so readers never see a partial file.

use std::fmt::Write as _;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

use super::atomic::{write_atomic, write_atomic_bytes};
use super::ParticleFields;

/// VTK cell type id of a single point cell.
const VTK_VERTEX: u8 = 1;

/// One cell-centred field for [`write_vti_cell_data`]: `(name, components,
/// values)`, `values.len() == components * cell count`, components interleaved.
pub type CellField<'a> = (&'a str, usize, &'a [f64]);

/// One array of the appended block.
enum Block<'a> {
    F64(&'a [f64]),
    Vec3(&'a [[f64; 3]]),
    U8(&'a [u8]),
    U32(&'a [u32]),
    /// `start, start+1, ..., start+len-1` as Int64 (connectivity, offsets).
    Iota {
        start: i64,
        len: usize,
    },
    /// `len` copies of one UInt8 (cell types).
    ConstU8 {
        value: u8,
        len: usize,
    },
}

impl Block<'_> {
    fn nbytes(&self) -> u64 {
        let b = match self {
            Block::F64(v) => v.len() * 8,
            Block::Vec3(v) => v.len() * 24,
            Block::U8(v) => v.len(),
            Block::U32(v) => v.len() * 4,
            Block::Iota { len, .. } => len * 8,
            Block::ConstU8 { len, .. } => *len,
        };
        b as u64
    }

    fn write_to<W: Write>(&self, w: &mut W) -> io::Result<()> {
        w.write_all(&self.nbytes().to_le_bytes())?;
        match self {
            Block::F64(v) => {
                for x in *v {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
            Block::Vec3(v) => {
                for p in *v {
                    let mut b = [0u8; 24];
                    b[..8].copy_from_slice(&p[0].to_le_bytes());
                    b[8..16].copy_from_slice(&p[1].to_le_bytes());
                    b[16..].copy_from_slice(&p[2].to_le_bytes());
                    w.write_all(&b)?;
                }
            }
            Block::U8(v) => w.write_all(v)?,
            Block::U32(v) => {
                for x in *v {
                    w.write_all(&x.to_le_bytes())?;
                }
            }
            Block::Iota { start, len } => {
                for i in 0..*len as i64 {
                    w.write_all(&(start + i).to_le_bytes())?;
                }
            }
            Block::ConstU8 { value, len } => {
                let chunk = [*value; 4096];
                let mut left = *len;
                while left > 0 {
                    let k = left.min(chunk.len());
                    w.write_all(&chunk[..k])?;
                    left -= k;
                }
            }
        }
        Ok(())
    }
}

/// Lays out appended arrays and their offsets.
#[derive(Default)]
struct Appended<'a> {
    blocks: Vec<Block<'a>>,
    next_offset: u64,
}

impl<'a> Appended<'a> {
    /// Registers a block and returns its offset attribute value.
    fn push(&mut self, b: Block<'a>) -> u64 {
        let off = self.next_offset;
        self.next_offset += 8 + b.nbytes();
        self.blocks.push(b);
        off
    }

    /// Writes `<AppendedData>` with all blocks and closes the file.
    fn finish<W: Write>(&self, w: &mut W) -> io::Result<()> {
        w.write_all(b"  <AppendedData encoding=\"raw\">\n   _")?;
        for b in &self.blocks {
            b.write_to(w)?;
        }
        w.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
    }
}

/// One `<DataArray .../>` line referring to appended data.
fn data_array(out: &mut String, indent: &str, ty: &str, name: &str, ncomp: usize, offset: u64) {
    let _ = write!(
        out,
        "{indent}<DataArray type=\"{ty}\" Name=\"{}\"",
        xml_escape(name)
    );
    if ncomp != 1 {
        let _ = write!(out, " NumberOfComponents=\"{ncomp}\"");
    }
    let _ = writeln!(out, " format=\"appended\" offset=\"{offset}\"/>");
}

/// `TIME` and ParaView's `TimeValue` field data (one Float64 each).
fn time_field_data<'a>(out: &mut String, app: &mut Appended<'a>, time: &'a [f64; 1]) {
    out.push_str("    <FieldData>\n");
    for name in ["TIME", "TimeValue"] {
        let off = app.push(Block::F64(time));
        let _ = writeln!(
            out,
            "      <DataArray type=\"Float64\" Name=\"{name}\" NumberOfTuples=\"1\" format=\"appended\" offset=\"{off}\"/>"
        );
    }
    out.push_str("    </FieldData>\n");
}

const XML_HEAD: &str = "<?xml version=\"1.0\"?>\n";

fn file_open(ty: &str) -> String {
    format!(
        "{XML_HEAD}<VTKFile type=\"{ty}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
    )
}

/// Writes particles as a VTK XML `UnstructuredGrid` (`.vtu`, appended raw
/// binary, UInt64 headers, little-endian), atomically.
///
/// Points: `position`; cells: one `VTK_VERTEX` per particle; PointData:
/// `radius`, `diameter` (Float64), `velocity`, `omega` (Float64 x3), `phase`
/// (UInt8), `id` (UInt32); FieldData: `TIME` and `TimeValue` = `time`.
pub fn write_vtu<P: AsRef<Path>>(path: P, p: &ParticleFields, time: f64) -> io::Result<()> {
    p.validate()?;
    write_atomic(path, |w| write_vtu_to(w, p, time))
}

/// Streams the `.vtu` of [`write_vtu`] into any writer (no atomic replace).
pub fn write_vtu_to<W: Write>(w: &mut W, p: &ParticleFields, time: f64) -> io::Result<()> {
    p.validate()?;
    let n = p.len();
    // Diameters are the only derived array; compute them once (8 bytes/particle).
    let diameter: Vec<f64> = p.radius.iter().map(|r| 2.0 * r).collect();
    let time = [time];
    let mut app = Appended::default();
    let mut x = file_open("UnstructuredGrid");
    x.push_str("  <UnstructuredGrid>\n");
    time_field_data(&mut x, &mut app, &time);
    let _ = writeln!(
        x,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
    );
    x.push_str("      <PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
    let ind = "        ";
    let off = app.push(Block::F64(p.radius));
    data_array(&mut x, ind, "Float64", "radius", 1, off);
    let off = app.push(Block::F64(&diameter));
    data_array(&mut x, ind, "Float64", "diameter", 1, off);
    let off = app.push(Block::Vec3(p.velocity));
    data_array(&mut x, ind, "Float64", "velocity", 3, off);
    let off = app.push(Block::Vec3(p.omega));
    data_array(&mut x, ind, "Float64", "omega", 3, off);
    let off = app.push(Block::U8(p.phase));
    data_array(&mut x, ind, "UInt8", "phase", 1, off);
    let off = app.push(Block::U32(p.id));
    data_array(&mut x, ind, "UInt32", "id", 1, off);
    x.push_str("      </PointData>\n      <CellData>\n      </CellData>\n      <Points>\n");
    let off = app.push(Block::Vec3(p.position));
    data_array(&mut x, ind, "Float64", "Points", 3, off);
    x.push_str("      </Points>\n      <Cells>\n");
    let off = app.push(Block::Iota { start: 0, len: n });
    data_array(&mut x, ind, "Int64", "connectivity", 1, off);
    let off = app.push(Block::Iota { start: 1, len: n });
    data_array(&mut x, ind, "Int64", "offsets", 1, off);
    let off = app.push(Block::ConstU8 {
        value: VTK_VERTEX,
        len: n,
    });
    data_array(&mut x, ind, "UInt8", "types", 1, off);
    x.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n");
    w.write_all(x.as_bytes())?;
    app.finish(w)
}

/// Writes cell-centred fields on a uniform grid as a VTK XML `ImageData`
/// (`.vti`, appended raw binary, UInt64 headers, little-endian), atomically.
///
/// `dims` is the number of cells per axis (so `WholeExtent = 0 nx 0 ny 0 nz`
/// in points), `origin` the lowest grid corner and `spacing` the cell size.
/// Each field is Float64 `CellData` with `ncomp` interleaved components, cell
/// `(i, j, k)` at index `i + nx * (j + ny * k)` (x fastest, VTK order).
/// FieldData: `TIME` and `TimeValue` = `time`.
pub fn write_vti_cell_data<P: AsRef<Path>>(
    path: P,
    origin: [f64; 3],
    spacing: [f64; 3],
    dims: [usize; 3],
    fields: &[CellField],
    time: f64,
) -> io::Result<()> {
    check_vti(dims, fields)?;
    write_atomic(path, |w| {
        write_vti_cell_data_to(w, origin, spacing, dims, fields, time)
    })
}

fn check_vti(dims: [usize; 3], fields: &[CellField]) -> io::Result<()> {
    let invalid = |m: String| io::Error::new(io::ErrorKind::InvalidInput, m);
    if dims.contains(&0) {
        return Err(invalid(format!(
            "write_vti_cell_data: dims {dims:?} has a zero"
        )));
    }
    let ncells = dims[0]
        .checked_mul(dims[1])
        .and_then(|v| v.checked_mul(dims[2]))
        .ok_or_else(|| invalid(format!("write_vti_cell_data: dims {dims:?} overflow")))?;
    for (name, ncomp, values) in fields {
        if *ncomp == 0 || values.len() != ncomp * ncells {
            return Err(invalid(format!(
                "write_vti_cell_data: field `{name}` has {} values, expected {ncomp} x {ncells} cells",
                values.len()
            )));
        }
    }
    Ok(())
}

/// Streams the `.vti` of [`write_vti_cell_data`] into any writer.
pub fn write_vti_cell_data_to<W: Write>(
    w: &mut W,
    origin: [f64; 3],
    spacing: [f64; 3],
    dims: [usize; 3],
    fields: &[CellField],
    time: f64,
) -> io::Result<()> {
    check_vti(dims, fields)?;
    let time = [time];
    let mut app = Appended::default();
    let [nx, ny, nz] = dims;
    let extent = format!("0 {nx} 0 {ny} 0 {nz}");
    let mut x = file_open("ImageData");
    let _ = writeln!(
        x,
        "  <ImageData WholeExtent=\"{extent}\" Origin=\"{} {} {}\" Spacing=\"{} {} {}\">",
        fmt_f64(origin[0]),
        fmt_f64(origin[1]),
        fmt_f64(origin[2]),
        fmt_f64(spacing[0]),
        fmt_f64(spacing[1]),
        fmt_f64(spacing[2]),
    );
    time_field_data(&mut x, &mut app, &time);
    let _ = writeln!(x, "    <Piece Extent=\"{extent}\">");
    x.push_str("      <PointData>\n      </PointData>\n      <CellData>\n");
    for (name, ncomp, values) in fields {
        let off = app.push(Block::F64(values));
        data_array(&mut x, "        ", "Float64", name, *ncomp, off);
    }
    x.push_str("      </CellData>\n    </Piece>\n  </ImageData>\n");
    w.write_all(x.as_bytes())?;
    app.finish(w)
}

/// Shortest round-trip text of an `f64` (exponent form for very small/large).
fn fmt_f64(v: f64) -> String {
    format!("{v:?}")
}

fn xml_escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            _ => o.push(c),
        }
    }
    o
}

fn xml_unescape(s: &str) -> String {
    if !s.contains('&') {
        return s.to_string();
    }
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// One `<DataSet>` of a `.pvd` collection.
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    /// Simulation time (the `timestep` attribute).
    pub time: f64,
    /// Part index: several datasets (particles, gas grid) share one time step.
    pub part: u32,
    /// File path relative to the `.pvd`'s directory, `/`-separated.
    pub file: String,
}

/// The simulation time a frame written by [`write_vtu`] or [`write_vti_cell_data`] carries (its
/// `TIME` field data, raw appended Float64): how a lost `.pvd` series is rebuilt.
pub fn read_frame_time(path: &Path) -> io::Result<f64> {
    let bad = |m: &str| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{}: {m}", path.display()),
        )
    };
    let file = fs::read(path)?;
    let tag = b"<AppendedData encoding=\"raw\">";
    let at = file
        .windows(tag.len())
        .position(|w| w == tag)
        .ok_or_else(|| bad("no raw appended data"))?;
    // the data start after the tag, its newline and spaces, and the `_` marker
    let marker = file[at..]
        .iter()
        .position(|&b| b == b'_')
        .map(|p| at + p)
        .ok_or_else(|| bad("no appended-data marker"))?;
    let head = std::str::from_utf8(&file[..at]).map_err(|_| bad("header not UTF-8"))?;
    let line = head
        .lines()
        .find(|l| l.contains("Name=\"TIME\""))
        .ok_or_else(|| bad("no TIME field"))?;
    let off: usize = line
        .split("offset=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| bad("TIME has no offset"))?;
    let base = marker + 1 + off;
    let v = file
        .get(base + 8..base + 16)
        .ok_or_else(|| bad("truncated at TIME"))?;
    Ok(f64::from_le_bytes(v.try_into().expect("8 bytes")))
}

/// A ParaView `.pvd` time collection (VTK XML `type="Collection"`), rewritten
/// atomically after every [`add`](Self::add) so it can be opened at any time.
#[derive(Debug, Clone)]
pub struct PvdCollection {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl PvdCollection {
    /// Starts a new, empty collection and writes it to `path` at once.
    pub fn create<P: AsRef<Path>>(path: P) -> io::Result<Self> {
        let c = Self {
            path: path.as_ref().to_path_buf(),
            entries: Vec::new(),
        };
        c.write()?;
        Ok(c)
    }

    /// Reads an existing `.pvd` (to continue a series after a restart).
    pub fn load<P: AsRef<Path>>(path: P) -> io::Result<Self> {
        let path = path.as_ref();
        let text = fs::read_to_string(path)?;
        let entries = parse_pvd(&text).map_err(|m| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: {m}", path.display()),
            )
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            entries,
        })
    }

    /// A collection at `path` of the given entries, written (a series rebuilt from its frames
    /// when the `.pvd` is lost or damaged: [`read_frame_time`]).
    pub fn from_entries<P: AsRef<Path>>(path: P, entries: Vec<PvdEntry>) -> io::Result<Self> {
        let c = Self {
            path: path.as_ref().to_path_buf(),
            entries,
        };
        c.write()?;
        Ok(c)
    }

    /// [`load`](Self::load) if `path` exists, else [`create`](Self::create).
    pub fn open_or_create<P: AsRef<Path>>(path: P) -> io::Result<Self> {
        if path.as_ref().exists() {
            Self::load(path)
        } else {
            Self::create(path)
        }
    }

    /// Adds a dataset (replacing one with the same `time` and `part`) and
    /// rewrites the `.pvd`. `relative_file` is relative to the `.pvd`'s
    /// directory; `\` separators are turned into `/`.
    pub fn add(&mut self, time: f64, relative_file: &str, part: u32) -> io::Result<()> {
        let file = relative_file.replace('\\', "/");
        self.entries
            .retain(|e| !(e.part == part && e.time.to_bits() == time.to_bits()));
        self.entries.push(PvdEntry { time, part, file });
        self.write()
    }

    /// Drops entries later than `time` (e.g. when restarting from a checkpoint
    /// at `time`) and rewrites the `.pvd`. Referenced files are not deleted.
    pub fn truncate_after(&mut self, time: f64) -> io::Result<()> {
        self.entries.retain(|e| e.time <= time);
        self.write()
    }

    /// Entries in insertion order.
    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// Location of the `.pvd` file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Rewrites the `.pvd` file atomically.
    pub fn write(&self) -> io::Result<()> {
        write_atomic_bytes(&self.path, self.to_xml().as_bytes())
    }

    /// The `.pvd` document text.
    pub fn to_xml(&self) -> String {
        let mut x = String::from(XML_HEAD);
        x.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
        x.push_str("  <Collection>\n");
        for e in &self.entries {
            let _ = writeln!(
                x,
                "    <DataSet timestep=\"{}\" group=\"\" part=\"{}\" file=\"{}\"/>",
                fmt_f64(e.time),
                e.part,
                xml_escape(&e.file)
            );
        }
        x.push_str("  </Collection>\n</VTKFile>\n");
        x
    }
}

/// Extracts `<DataSet timestep part file>` elements of a `.pvd` document.
fn parse_pvd(text: &str) -> Result<Vec<PvdEntry>, String> {
    if !text.contains("type=\"Collection\"") && !text.contains("type='Collection'") {
        return Err("not a VTK Collection file".into());
    }
    let mut entries = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("<DataSet") {
        let after = &rest[i + "<DataSet".len()..];
        let end = after.find('>').ok_or("unterminated <DataSet> element")?;
        let attrs = parse_attrs(&after[..end])?;
        let get = |k: &str| attrs.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
        let time = match get("timestep") {
            Some(t) => t
                .trim()
                .parse::<f64>()
                .map_err(|_| format!("bad timestep `{t}`"))?,
            None => 0.0,
        };
        let part = match get("part") {
            Some(p) if !p.trim().is_empty() => p
                .trim()
                .parse::<u32>()
                .map_err(|_| format!("bad part `{p}`"))?,
            _ => 0,
        };
        let file = get("file").ok_or("<DataSet> without file attribute")?;
        entries.push(PvdEntry {
            time,
            part,
            file: file.to_string(),
        });
        rest = &after[end..];
    }
    Ok(entries)
}

/// Parses `name="value" name='value' ...` (values unescaped).
fn parse_attrs(s: &str) -> Result<Vec<(String, String)>, String> {
    let mut out = Vec::new();
    let mut s = s.trim_start();
    loop {
        s = s.trim_start_matches(|c: char| c.is_whitespace() || c == '/');
        if s.is_empty() {
            return Ok(out);
        }
        let eq = s
            .find('=')
            .ok_or_else(|| format!("bad attribute near `{s}`"))?;
        let name = s[..eq].trim().to_string();
        let v = s[eq + 1..].trim_start();
        let q = v
            .chars()
            .next()
            .filter(|c| *c == '"' || *c == '\'')
            .ok_or_else(|| format!("unquoted attribute `{name}`"))?;
        let close = v[1..]
            .find(q)
            .ok_or_else(|| format!("unterminated attribute `{name}`"))?;
        out.push((name, xml_unescape(&v[1..1 + close])));
        s = &v[close + 2..];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Owned {
        pos: Vec<[f64; 3]>,
        vel: Vec<[f64; 3]>,
        om: Vec<[f64; 3]>,
        r: Vec<f64>,
        ph: Vec<u8>,
        id: Vec<u32>,
    }

    impl Owned {
        fn new(n: usize) -> Self {
            Self {
                pos: (0..n)
                    .map(|i| [i as f64, 2.0 * i as f64, -(i as f64)])
                    .collect(),
                vel: (0..n).map(|i| [0.1 * i as f64, 0.0, 1.0]).collect(),
                om: (0..n).map(|i| [1.0, -(i as f64), 0.5]).collect(),
                r: (0..n).map(|i| 0.5e-3 + 1e-6 * i as f64).collect(),
                ph: (0..n).map(|i| (i % 3) as u8).collect(),
                id: (0..n).map(|i| (n - i) as u32).collect(),
            }
        }

        fn view(&self) -> ParticleFields<'_> {
            ParticleFields {
                position: &self.pos,
                velocity: &self.vel,
                omega: &self.om,
                radius: &self.r,
                phase: &self.ph,
                id: &self.id,
            }
        }
    }

    /// Minimal reader of our own appended layout: returns the raw bytes of the
    /// array named `name` (after its UInt64 size header).
    fn appended_array<'a>(file: &'a [u8], name: &str) -> &'a [u8] {
        let tag = b"<AppendedData encoding=\"raw\">\n   _";
        let marker = file.windows(tag.len()).position(|w| w == tag).unwrap() + tag.len() - 1;
        let head = std::str::from_utf8(&file[..marker]).unwrap();
        let key = format!("Name=\"{name}\"");
        let line = head.lines().find(|l| l.contains(&key)).unwrap();
        let off: usize = line
            .split("offset=\"")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let base = marker + 1 + off;
        let len = u64::from_le_bytes(file[base..base + 8].try_into().unwrap()) as usize;
        &file[base + 8..base + 8 + len]
    }

    #[test]
    fn vtu_layout_roundtrip() {
        let n = 7;
        let o = Owned::new(n);
        let (r, ph) = (&o.r, &o.ph);
        let p = o.view();
        let mut buf = Vec::new();
        write_vtu_to(&mut buf, &p, 1.25).unwrap();
        let pts = appended_array(&buf, "Points");
        assert_eq!(pts.len(), n * 24);
        let y3 = f64::from_le_bytes(pts[3 * 24 + 8..3 * 24 + 16].try_into().unwrap());
        assert_eq!(y3, 6.0);
        let d = appended_array(&buf, "diameter");
        assert_eq!(f64::from_le_bytes(d[8..16].try_into().unwrap()), 2.0 * r[1]);
        assert_eq!(appended_array(&buf, "phase"), &ph[..]);
        let ids = appended_array(&buf, "id");
        assert_eq!(u32::from_le_bytes(ids[..4].try_into().unwrap()), 7);
        let t = appended_array(&buf, "TIME");
        assert_eq!(f64::from_le_bytes(t.try_into().unwrap()), 1.25);
        let off = appended_array(&buf, "offsets");
        assert_eq!(i64::from_le_bytes(off[8 * 6..].try_into().unwrap()), 7);
        assert_eq!(appended_array(&buf, "types"), &[VTK_VERTEX; 7][..]);
        assert!(buf.ends_with(b"</AppendedData>\n</VTKFile>\n"));
    }

    #[test]
    fn a_frame_tells_its_time() {
        let o = Owned::new(3);
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("p.vtu");
        write_vtu(&f, &o.view(), 0.123456789).unwrap();
        assert_eq!(read_frame_time(&f).unwrap(), 0.123456789);
        let g = dir.path().join("g.vti");
        let data = [1.0; 8];
        write_vti_cell_data(
            &g,
            [0.0; 3],
            [1.0; 3],
            [2, 2, 2],
            &[("x", 1, &data[..])],
            7.5,
        )
        .unwrap();
        assert_eq!(read_frame_time(&g).unwrap(), 7.5);
        std::fs::write(&f, b"not a frame").unwrap();
        assert!(read_frame_time(&f).is_err());
    }

    #[test]
    fn vtu_rejects_mismatched_lengths() {
        let o = Owned::new(4);
        let id = vec![1u32, 2, 3];
        let p = ParticleFields {
            id: &id,
            ..o.view()
        };
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("x.vtu");
        let e = write_vtu(&f, &p, 0.0).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidInput);
        assert!(e.to_string().contains("`id` has 3"), "{e}");
        assert!(!f.exists());
    }

    #[test]
    fn vti_rejects_bad_field_length() {
        let v = vec![0.0; 5];
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("g.vti");
        let e = write_vti_cell_data(&f, [0.0; 3], [1.0; 3], [2, 3, 1], &[("p", 1, &v)], 0.0)
            .unwrap_err();
        assert!(e.to_string().contains("field `p` has 5 values"), "{e}");
        assert!(write_vti_cell_data(&f, [0.0; 3], [1.0; 3], [0, 3, 1], &[], 0.0).is_err());
        assert!(!f.exists());
    }

    #[test]
    fn pvd_roundtrip_and_restart() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("series.pvd");
        let mut c = PvdCollection::create(&f).unwrap();
        assert!(PvdCollection::load(&f).unwrap().entries().is_empty());
        c.add(0.0, "vtu/p_0.vtu", 0).unwrap();
        c.add(0.0, "vti/g_0.vti", 1).unwrap();
        c.add(1e-7, "vtu/p_1.vtu", 0).unwrap();
        c.add(2.5e-3, "vtu\\p_2 & \"q\".vtu", 0).unwrap();
        c.add(1e-7, "vtu/p_1b.vtu", 0).unwrap(); // replaces (1e-7, part 0)
        let l = PvdCollection::load(&f).unwrap();
        assert_eq!(l.entries(), c.entries());
        assert_eq!(l.entries().len(), 4);
        assert_eq!(l.entries()[2].file, "vtu/p_2 & \"q\".vtu");
        assert_eq!(
            l.entries()[3],
            PvdEntry {
                time: 1e-7,
                part: 0,
                file: "vtu/p_1b.vtu".into()
            }
        );
        let mut l = PvdCollection::open_or_create(&f).unwrap();
        l.truncate_after(1e-7).unwrap();
        let l = PvdCollection::load(&f).unwrap();
        assert_eq!(l.entries().len(), 3);
        assert!(l.entries().iter().all(|e| e.time <= 1e-7));
        assert!(PvdCollection::load(dir.path().join("none.pvd")).is_err());
        fs::write(
            dir.path().join("bad.pvd"),
            "<VTKFile type=\"UnstructuredGrid\"/>",
        )
        .unwrap();
        assert!(PvdCollection::load(dir.path().join("bad.pvd")).is_err());
    }

    #[test]
    fn pvd_load_accepts_single_quotes_and_missing_part() {
        let e = parse_pvd(
            "<VTKFile type='Collection'><Collection>\n<DataSet file='a.vtu' timestep='0.5'/>\n<DataSet timestep=\"1\" part=\"2\" file=\"b.vti\"></DataSet></Collection></VTKFile>",
        )
        .unwrap();
        assert_eq!(e.len(), 2);
        assert_eq!(
            e[0],
            PvdEntry {
                time: 0.5,
                part: 0,
                file: "a.vtu".into()
            }
        );
        assert_eq!(
            e[1],
            PvdEntry {
                time: 1.0,
                part: 2,
                file: "b.vti".into()
            }
        );
    }

    /// 400 000 particles: the file has the expected size (the write time is printed; it is
    /// measured, not asserted: ~65 ms in release here).
    #[test]
    fn write_400k_particles() {
        let n = 400_000;
        let o = Owned::new(n);
        let p = o.view();
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("big.vtu");
        write_vtu(&f, &p, 0.0).unwrap(); // warm-up (page cache, allocator)
        let t0 = std::time::Instant::now();
        write_vtu(&f, &p, 1.0).unwrap();
        let dt = t0.elapsed();
        let size = fs::metadata(&f).unwrap().len();
        eprintln!(
            "write_vtu: {n} particles, {:.1} MB in {:.1} ms",
            size as f64 / 1e6,
            dt.as_secs_f64() * 1e3
        );
        assert!(size > 110 * n as u64);
    }
}
