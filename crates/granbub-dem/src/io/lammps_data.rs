//! Reader for LAMMPS/LIGGGHTS data files (as written by `write_data`) with atom
//! style `sphere` or `granular`.
//!
//! Recognised: the title line (first line, skipped), the header counts
//! `N atoms`, `N atom types`, the box `xlo xhi`, `ylo yhi`, `zlo zhi` (and
//! `xy xz yz`, which must be zero), the `Atoms` section
//! (`id type diameter density x y z [ix iy iz]`) and the optional `Velocities`
//! section (`id vx vy vz wx wy wz`). `#` starts a comment; every other header
//! line and section (`Masses`, `Pair Coeffs`, ...) is ignored.
//!
//! # Axis mapping
//! LAMMPS beds have z up and y as depth; granbub has y up and z as depth. So
//! granbub `(x, y, z)` = LAMMPS `(x, z, y)` for positions, box bounds,
//! velocities and image flags. Swapping two axes is a reflection (determinant
//! −1), and angular velocity is a pseudovector, which picks up that sign:
//! `ω_granbub = −(ωx, ωz, ωy)_LAMMPS`. With it `v = ω × r` (and torque
//! `r × F`) still hold in granbub's right-handed frame, e.g. a particle
//! rolling without slip on a wall still rolls without slip after the mapping.
//! (The bed itself comes out mirrored in depth, which a box does not notice.)

use std::collections::HashMap;
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};

use thiserror::Error;

/// Error reading a LAMMPS data file; parse errors give the 1-based line number.
#[derive(Debug, Error)]
pub enum LammpsDataError {
    /// The file could not be opened.
    #[error("cannot open LAMMPS data file {path}: {source}")]
    Open {
        /// File that was asked for.
        path: PathBuf,
        /// Underlying error.
        source: io::Error,
    },
    /// Reading failed midway.
    #[error("error reading LAMMPS data at line {line}: {source}")]
    Read {
        /// Line being read.
        line: usize,
        /// Underlying error.
        source: io::Error,
    },
    /// A line did not have the expected form.
    #[error("line {line}: expected {expected}, found `{found}`")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// What the reader expected there.
        expected: String,
        /// The offending text (shortened).
        found: String,
    },
    /// A well-formed but inconsistent or unsupported input.
    #[error("line {line}: {message}")]
    Invalid {
        /// 1-based line number (0 when it concerns the whole file).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A required header field or section was absent.
    #[error("LAMMPS data file has no {0}")]
    Missing(&'static str),
}

/// Contents of a data file, in granbub axes (y up), atoms sorted by id.
#[derive(Debug, Clone, PartialEq)]
pub struct LammpsData {
    /// Title (first line of the file).
    pub title: String,
    /// Number of atom types (`N atom types`).
    pub n_atom_types: usize,
    /// Lower box corner (granbub axes).
    pub box_lo: [f64; 3],
    /// Upper box corner (granbub axes).
    pub box_hi: [f64; 3],
    /// Atom ids, ascending.
    pub id: Vec<u32>,
    /// Atom types (1-based as in LAMMPS).
    pub atom_type: Vec<u32>,
    /// Diameters (file units, SI for granular runs).
    pub diameter: Vec<f64>,
    /// Densities.
    pub density: Vec<f64>,
    /// Positions (granbub axes).
    pub position: Vec<[f64; 3]>,
    /// Image flags (granbub axes; zero if the file has none).
    pub image: Vec<[i32; 3]>,
    /// Velocities (granbub axes; zero without a `Velocities` section).
    pub velocity: Vec<[f64; 3]>,
    /// Angular velocities (granbub axes, sign-flipped, see module docs).
    pub omega: Vec<[f64; 3]>,
    /// Whether the file had a `Velocities` section.
    pub has_velocities: bool,
}

/// LAMMPS `(x, y, z)` to granbub `(x, z, y)` for polar vectors.
pub fn lammps_to_granbub<T: Copy>(v: [T; 3]) -> [T; 3] {
    [v[0], v[2], v[1]]
}

/// LAMMPS angular velocity (pseudovector) to granbub: `−(ωx, ωz, ωy)`.
pub fn lammps_omega_to_granbub(w: [f64; 3]) -> [f64; 3] {
    [-w[0], -w[2], -w[1]]
}

impl LammpsData {
    /// Number of atoms.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when the file had no atoms.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Radii (half the diameters).
    pub fn radius(&self) -> Vec<f64> {
        self.diameter.iter().map(|d| 0.5 * d).collect()
    }

    /// Reads a data file from disk.
    pub fn read<P: AsRef<Path>>(path: P) -> Result<Self, LammpsDataError> {
        let path = path.as_ref();
        let f = File::open(path).map_err(|source| LammpsDataError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_reader(BufReader::with_capacity(1 << 16, f))
    }

    /// Parses data file text.
    pub fn parse_str(text: &str) -> Result<Self, LammpsDataError> {
        Self::from_reader(text.as_bytes())
    }

    /// Parses a data file from any buffered reader (e.g. `gzip -dc` output).
    pub fn from_reader<R: BufRead>(reader: R) -> Result<Self, LammpsDataError> {
        Parser::new(reader).run()
    }

    /// Writes the data in the layout of LAMMPS `write_data` for atom style `sphere` (which
    /// LIGGGHTS's `read_data` with atom style `granular` also reads): header, box, `Atoms`
    /// (`id type diameter density x y z ix iy iz`) and `Velocities` (`id vx vy vz wx wy wz`),
    /// mapped back to LAMMPS axes (z up). Numbers are written in Rust's shortest round-trip form,
    /// so [`LammpsData::parse_str`] gives back exactly these values.
    pub fn write_to<W: io::Write>(&self, w: &mut W) -> io::Result<()> {
        let lo = lammps_to_granbub(self.box_lo);
        let hi = lammps_to_granbub(self.box_hi);
        let title = self.title.lines().next().unwrap_or("");
        writeln!(w, "{title}\n")?;
        writeln!(w, "{} atoms", self.len())?;
        writeln!(w, "{} atom types\n", self.n_atom_types)?;
        for (k, axis) in ["x", "y", "z"].iter().enumerate() {
            writeln!(w, "{:e} {:e} {axis}lo {axis}hi", lo[k], hi[k])?;
        }
        writeln!(w, "\nAtoms\n")?;
        for k in 0..self.len() {
            let x = lammps_to_granbub(self.position[k]);
            let im = lammps_to_granbub(self.image[k]);
            writeln!(
                w,
                "{} {} {:e} {:e} {:e} {:e} {:e} {} {} {}",
                self.id[k],
                self.atom_type[k],
                self.diameter[k],
                self.density[k],
                x[0],
                x[1],
                x[2],
                im[0],
                im[1],
                im[2]
            )?;
        }
        writeln!(w, "\nVelocities\n")?;
        for k in 0..self.len() {
            let v = lammps_to_granbub(self.velocity[k]);
            // the omega mapping is its own inverse
            let o = lammps_omega_to_granbub(self.omega[k]);
            writeln!(
                w,
                "{} {:e} {:e} {:e} {:e} {:e} {:e}",
                self.id[k], v[0], v[1], v[2], o[0], o[1], o[2]
            )?;
        }
        Ok(())
    }

    /// Writes the data file to `path` atomically (temp file, fsync, rename; see
    /// [`crate::io::write_atomic`]), in the layout of [`LammpsData::write_to`].
    pub fn write<P: AsRef<Path>>(&self, path: P) -> io::Result<()> {
        crate::io::write_atomic(path, |w| self.write_to(w))
    }
}

/// Raw atom as read, LAMMPS axes.
struct RawAtom {
    id: u32,
    ty: u32,
    diameter: f64,
    density: f64,
    pos: [f64; 3],
    image: [i32; 3],
    line: usize,
}

struct Parser<R> {
    reader: R,
    line_no: usize,
    buf: String,
}

fn shorten(s: &str) -> String {
    const MAX: usize = 80;
    let s = s.trim();
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(MAX).collect();
        t.push_str("...");
        t
    }
}

fn syntax(line: usize, expected: impl Into<String>, found: &str) -> LammpsDataError {
    LammpsDataError::Syntax {
        line,
        expected: expected.into(),
        found: shorten(found),
    }
}

fn invalid(line: usize, message: impl Into<String>) -> LammpsDataError {
    LammpsDataError::Invalid {
        line,
        message: message.into(),
    }
}

fn strip_comment(s: &str) -> (&str, Option<&str>) {
    match s.find('#') {
        Some(i) => (s[..i].trim(), Some(s[i + 1..].trim())),
        None => (s.trim(), None),
    }
}

fn starts_with_letter(s: &str) -> bool {
    s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
}

fn num<T: std::str::FromStr>(
    tok: &str,
    line: usize,
    what: &str,
    text: &str,
) -> Result<T, LammpsDataError> {
    tok.parse::<T>()
        .map_err(|_| syntax(line, format!("{what} (got `{tok}`)"), text))
}

/// Atom style named in an `Atoms # style` comment.
fn check_style(comment: Option<&str>, line: usize) -> Result<(), LammpsDataError> {
    match comment.and_then(|c| c.split_whitespace().next()) {
        None | Some("sphere") | Some("granular") => Ok(()),
        Some(other) => Err(invalid(
            line,
            format!("atom style `{other}` is not supported (expected `sphere` or `granular`)"),
        )),
    }
}

impl<R: BufRead> Parser<R> {
    fn new(reader: R) -> Self {
        Self {
            reader,
            line_no: 0,
            buf: String::new(),
        }
    }

    /// Next raw line (without newline), or None at EOF.
    fn raw_line(&mut self) -> Result<Option<String>, LammpsDataError> {
        self.buf.clear();
        let n = self
            .reader
            .read_line(&mut self.buf)
            .map_err(|source| LammpsDataError::Read {
                line: self.line_no + 1,
                source,
            })?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        Ok(Some(self.buf.trim_end_matches(['\n', '\r']).to_string()))
    }

    /// Next non-blank line after comment stripping: (line number, content, comment).
    fn content_line(&mut self) -> Result<Option<(usize, String, Option<String>)>, LammpsDataError> {
        while let Some(raw) = self.raw_line()? {
            let (content, comment) = strip_comment(&raw);
            if !content.is_empty() {
                return Ok(Some((
                    self.line_no,
                    content.to_string(),
                    comment.map(str::to_string),
                )));
            }
        }
        Ok(None)
    }

    fn run(mut self) -> Result<LammpsData, LammpsDataError> {
        let title = self
            .raw_line()?
            .ok_or(LammpsDataError::Missing("title line (file is empty)"))?
            .trim()
            .to_string();

        // ---- header ----
        let mut n_atoms: Option<usize> = None;
        let mut n_types: Option<usize> = None;
        let mut bounds: [Option<(f64, f64)>; 3] = [None; 3];
        let mut first_section = None;
        while let Some((line, text, comment)) = self.content_line()? {
            if starts_with_letter(&text) {
                first_section = Some((line, text, comment));
                break;
            }
            let toks: Vec<&str> = text.split_whitespace().collect();
            // `VALUE... keyword words`: the keyword follows the leading numbers.
            let nval = toks.iter().take_while(|t| t.parse::<f64>().is_ok()).count();
            let keyword = toks[nval..].join(" ");
            match keyword.as_str() {
                "atoms" => n_atoms = Some(num(toks[0], line, "atom count", &text)?),
                "atom types" => n_types = Some(num(toks[0], line, "atom type count", &text)?),
                "xlo xhi" | "ylo yhi" | "zlo zhi" => {
                    if nval != 2 || toks.len() != 4 {
                        return Err(syntax(line, "`LO HI xlo xhi`", &text));
                    }
                    let lo: f64 = num(toks[0], line, "box lower bound", &text)?;
                    let hi: f64 = num(toks[1], line, "box upper bound", &text)?;
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(invalid(line, format!("box bounds {lo} >= {hi}")));
                    }
                    let axis = usize::from(keyword.as_bytes()[0] - b'x');
                    bounds[axis] = Some((lo, hi));
                }
                "xy xz yz" => {
                    if nval != 3 {
                        return Err(syntax(line, "`XY XZ YZ xy xz yz`", &text));
                    }
                    for t in &toks[..3] {
                        let v: f64 = num(t, line, "tilt factor", &text)?;
                        if v != 0.0 {
                            return Err(invalid(line, "triclinic boxes are not supported"));
                        }
                    }
                }
                _ => {
                    // Other counts (bonds, extra ... per atom, ellipsoids, ...):
                    // must still look like `NUMBER words`.
                    if nval == 0 || nval == toks.len() {
                        return Err(syntax(
                            line,
                            "a header line `VALUE keyword` or a section name",
                            &text,
                        ));
                    }
                }
            }
        }
        let n_atoms = n_atoms.ok_or(LammpsDataError::Missing("`N atoms` header line"))?;
        let n_atom_types = n_types.ok_or(LammpsDataError::Missing("`N atom types` header line"))?;
        let names = [
            "`xlo xhi` header line",
            "`ylo yhi` header line",
            "`zlo zhi` header line",
        ];
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        for a in 0..3 {
            let (l, h) = bounds[a].ok_or(LammpsDataError::Missing(names[a]))?;
            lo[a] = l;
            hi[a] = h;
        }

        // ---- sections ----
        let mut atoms: Option<Vec<RawAtom>> = None;
        let mut vels: Option<Vec<(u32, [f64; 6], usize)>> = None;
        let mut section = first_section;
        while let Some((line, name, comment)) = section.take() {
            match name.as_str() {
                "Atoms" => {
                    if atoms.is_some() {
                        return Err(invalid(line, "second `Atoms` section"));
                    }
                    check_style(comment.as_deref(), line)?;
                    atoms = Some(self.atoms(n_atoms, n_atom_types)?);
                    section = self.content_line()?;
                }
                "Velocities" => {
                    if vels.is_some() {
                        return Err(invalid(line, "second `Velocities` section"));
                    }
                    vels = Some(self.velocities(n_atoms)?);
                    section = self.content_line()?;
                }
                _ => {
                    // Unknown section: skip lines up to the next one starting with a letter.
                    while let Some((l, text, c)) = self.content_line()? {
                        if starts_with_letter(&text) {
                            section = Some((l, text, c));
                            break;
                        }
                    }
                }
            }
            if let Some((l, text, _)) = &section {
                if !starts_with_letter(text) {
                    return Err(syntax(
                        *l,
                        "a section name (all section lines already read)",
                        text,
                    ));
                }
            }
        }
        let atoms = atoms.ok_or(LammpsDataError::Missing("`Atoms` section"))?;
        build(title, n_atom_types, lo, hi, atoms, vels)
    }

    /// Reads exactly `n` data lines of a section.
    fn section_lines(
        &mut self,
        n: usize,
        section: &str,
    ) -> Result<Vec<(usize, String)>, LammpsDataError> {
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            match self.content_line()? {
                Some((l, text, _)) if starts_with_letter(&text) => {
                    return Err(invalid(
                        l,
                        format!(
                            "section `{section}` has {} lines, header says {n} atoms; found `{}`",
                            out.len(),
                            shorten(&text)
                        ),
                    ))
                }
                Some((l, text, _)) => out.push((l, text)),
                None => {
                    return Err(invalid(
                        self.line_no,
                        format!(
                            "end of file in section `{section}` after {} of {n} lines",
                            out.len()
                        ),
                    ))
                }
            }
        }
        Ok(out)
    }

    fn atoms(&mut self, n: usize, n_types: usize) -> Result<Vec<RawAtom>, LammpsDataError> {
        const EXPECTED: &str = "`id type diameter density x y z [ix iy iz]` (sphere style)";
        let mut v = Vec::with_capacity(n);
        for (line, text) in self.section_lines(n, "Atoms")? {
            let t: Vec<&str> = text.split_whitespace().collect();
            if t.len() != 7 && t.len() != 10 {
                return Err(syntax(
                    line,
                    format!("{EXPECTED}, 7 or 10 columns, got {}", t.len()),
                    &text,
                ));
            }
            let f = |i: usize, what: &str| num::<f64>(t[i], line, what, &text);
            let ty: u32 = num(t[1], line, "atom type", &text)?;
            if ty == 0 || ty as usize > n_types {
                return Err(invalid(
                    line,
                    format!("atom type {ty} outside 1..={n_types}"),
                ));
            }
            let diameter = f(2, "diameter")?;
            let density = f(3, "density")?;
            if !(diameter.is_finite() && diameter > 0.0 && density.is_finite() && density > 0.0) {
                return Err(invalid(
                    line,
                    format!("diameter {diameter} and density {density} must be positive"),
                ));
            }
            let mut image = [0; 3];
            if t.len() == 10 {
                for (k, im) in image.iter_mut().enumerate() {
                    *im = num(t[7 + k], line, "integer image flag", &text)?;
                }
            }
            v.push(RawAtom {
                id: num(t[0], line, "atom id (positive integer)", &text)?,
                ty,
                diameter,
                density,
                pos: [f(4, "x")?, f(5, "y")?, f(6, "z")?],
                image,
                line,
            });
        }
        Ok(v)
    }

    fn velocities(&mut self, n: usize) -> Result<Vec<(u32, [f64; 6], usize)>, LammpsDataError> {
        let mut v = Vec::with_capacity(n);
        for (line, text) in self.section_lines(n, "Velocities")? {
            let t: Vec<&str> = text.split_whitespace().collect();
            if t.len() != 7 {
                return Err(syntax(
                    line,
                    format!("`id vx vy vz wx wy wz` (7 columns, got {})", t.len()),
                    &text,
                ));
            }
            let id: u32 = num(t[0], line, "atom id (positive integer)", &text)?;
            let mut x = [0.0; 6];
            for (k, xk) in x.iter_mut().enumerate() {
                *xk = num(t[k + 1], line, "velocity component", &text)?;
            }
            v.push((id, x, line));
        }
        Ok(v)
    }
}

fn build(
    title: String,
    n_atom_types: usize,
    lo: [f64; 3],
    hi: [f64; 3],
    mut atoms: Vec<RawAtom>,
    vels: Option<Vec<(u32, [f64; 6], usize)>>,
) -> Result<LammpsData, LammpsDataError> {
    atoms.sort_by_key(|a| a.id);
    for w in atoms.windows(2) {
        if w[0].id == w[1].id {
            return Err(invalid(
                w[1].line.max(w[0].line),
                format!("duplicate atom id {}", w[0].id),
            ));
        }
    }
    if let Some(a) = atoms.first().filter(|a| a.id == 0) {
        return Err(invalid(a.line, "atom id 0 (ids start at 1)"));
    }
    let n = atoms.len();
    let mut velocity = vec![[0.0; 3]; n];
    let mut omega = vec![[0.0; 3]; n];
    let has_velocities = vels.is_some();
    if let Some(vels) = vels {
        let index: HashMap<u32, usize> = atoms.iter().enumerate().map(|(i, a)| (a.id, i)).collect();
        let mut seen = vec![false; n];
        for (id, x, line) in vels {
            let i = *index
                .get(&id)
                .ok_or_else(|| invalid(line, format!("velocity for unknown atom id {id}")))?;
            if seen[i] {
                return Err(invalid(
                    line,
                    format!("second velocity line for atom id {id}"),
                ));
            }
            seen[i] = true;
            velocity[i] = lammps_to_granbub([x[0], x[1], x[2]]);
            omega[i] = lammps_omega_to_granbub([x[3], x[4], x[5]]);
        }
    }
    Ok(LammpsData {
        title,
        n_atom_types,
        box_lo: lammps_to_granbub(lo),
        box_hi: lammps_to_granbub(hi),
        id: atoms.iter().map(|a| a.id).collect(),
        atom_type: atoms.iter().map(|a| a.ty).collect(),
        diameter: atoms.iter().map(|a| a.diameter).collect(),
        density: atoms.iter().map(|a| a.density).collect(),
        position: atoms.iter().map(|a| lammps_to_granbub(a.pos)).collect(),
        image: atoms.iter().map(|a| lammps_to_granbub(a.image)).collect(),
        velocity,
        omega,
        has_velocities,
    })
}
