//! Checkpoints: a versioned, checksummed container of named sections (the DEM state is one; the gas
//! phase and the run loop add theirs), written atomically (temp file, fsync, rename), the newest two
//! kept, and read back with a fall-back to the older one when the newest is damaged.
//!
//! File layout (little endian): magic `GRANBUB-CKPT`, format version (u32), payload length (u64),
//! FNV-1a 64 checksum of the payload (u64), payload = sections, each: name length (u32), name,
//! data length (u64), data.

use crate::io::atomic::write_atomic_bytes;
use crate::vec3::Vec3;
use std::path::{Path, PathBuf};
use thiserror::Error;

const MAGIC: &[u8; 12] = b"GRANBUB-CKPT";
/// Version of the container format.
pub const FORMAT_VERSION: u32 = 2;

/// Why a checkpoint could not be written or read.
#[derive(Debug, Error)]
pub enum CheckpointError {
    /// The file is not a granbub checkpoint.
    #[error("{0}: not a granbub checkpoint (bad magic)")]
    Foreign(String),
    #[error(
        "{path}: checkpoint format version {found}, this granbub reads version {FORMAT_VERSION}"
    )]
    /// Written in another format version.
    Version {
        /// The file.
        path: String,
        /// Its format version.
        found: u32,
    },
    /// The file ends early.
    #[error("{0}: checkpoint truncated")]
    Truncated(String),
    /// The checksum does not match the contents.
    #[error("{0}: checkpoint damaged (checksum mismatch)")]
    Checksum(String),
    /// A section the reader needs is not there.
    #[error("checkpoint section `{0}` missing")]
    MissingSection(String),
    #[error("checkpoint section `{section}`: {what}")]
    /// A section does not fit the case it is restored into.
    Mismatch {
        /// The section.
        section: String,
        /// What does not fit.
        what: String,
    },
    #[error("no valid checkpoint in {dir}{}", .skipped.iter().map(|s| format!("; {s}")).collect::<String>())]
    /// No checkpoint of a folder could be read.
    NoneValid {
        /// The folder.
        dir: String,
        /// Each checkpoint tried, with the reason it was skipped.
        skipped: Vec<String>,
    },
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error of the file system.
        #[source]
        source: std::io::Error,
    },
}

/// FNV-1a, 64 bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// Little-endian encoder of one section.
#[derive(Debug, Default)]
pub struct Encoder(pub Vec<u8>);

impl Encoder {
    /// Appends a u64.
    pub fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends an f64 (its bits).
    pub fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a length-prefixed f64 array.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for x in v {
            self.f64(*x);
        }
    }
    /// Appends a length-prefixed array of 3-vectors.
    pub fn vec3s(&mut self, v: &[Vec3]) {
        self.u64(v.len() as u64);
        for a in v {
            for x in a {
                self.f64(*x);
            }
        }
    }
    /// Appends a length-prefixed u32 array.
    pub fn u32s(&mut self, v: &[u32]) {
        self.u64(v.len() as u64);
        for x in v {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// Appends a length-prefixed byte array.
    pub fn u8s(&mut self, v: &[u8]) {
        self.u64(v.len() as u64);
        self.0.extend_from_slice(v);
    }
}

/// Little-endian decoder of one section; every read checks the remaining length.
pub struct Decoder<'a> {
    buf: &'a [u8],
    section: String,
}

impl<'a> Decoder<'a> {
    /// A decoder of the bytes `buf` of section `section` (named in errors).
    pub fn new(section: &str, buf: &'a [u8]) -> Self {
        Decoder {
            buf,
            section: section.to_string(),
        }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], CheckpointError> {
        if self.buf.len() < n {
            return Err(CheckpointError::Mismatch {
                section: self.section.clone(),
                what: "ends early".into(),
            });
        }
        let (a, b) = self.buf.split_at(n);
        self.buf = b;
        Ok(a)
    }
    /// Reads a u64.
    pub fn u64(&mut self) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    /// Reads an f64.
    pub fn f64(&mut self) -> Result<f64, CheckpointError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn len(&mut self, elem: usize) -> Result<usize, CheckpointError> {
        let n = self.u64()? as usize;
        if n.checked_mul(elem).is_none_or(|b| b > self.buf.len()) {
            return Err(CheckpointError::Mismatch {
                section: self.section.clone(),
                what: format!("array of {n} elements longer than the data"),
            });
        }
        Ok(n)
    }
    /// Reads a length-prefixed f64 array.
    pub fn f64s(&mut self) -> Result<Vec<f64>, CheckpointError> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    /// Reads a length-prefixed array of 3-vectors.
    pub fn vec3s(&mut self) -> Result<Vec<Vec3>, CheckpointError> {
        let n = self.len(24)?;
        (0..n)
            .map(|_| Ok([self.f64()?, self.f64()?, self.f64()?]))
            .collect()
    }
    /// Reads a length-prefixed u32 array.
    pub fn u32s(&mut self) -> Result<Vec<u32>, CheckpointError> {
        let n = self.len(4)?;
        Ok(self
            .take(4 * n)?
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
            .collect())
    }
    /// Reads a length-prefixed byte array.
    pub fn u8s(&mut self) -> Result<Vec<u8>, CheckpointError> {
        let n = self.len(1)?;
        Ok(self.take(n)?.to_vec())
    }
    /// Whether every byte was read (for a field that older checkpoints lack at the end).
    pub fn at_end(&self) -> bool {
        self.buf.is_empty()
    }
    /// Fails unless every byte was read.
    pub fn finish(self) -> Result<(), CheckpointError> {
        if self.buf.is_empty() {
            Ok(())
        } else {
            Err(CheckpointError::Mismatch {
                section: self.section,
                what: format!("{} unread bytes", self.buf.len()),
            })
        }
    }
}

/// Seals named sections into checkpoint bytes (header + checksum).
pub fn seal(sections: &[(&str, &[u8])]) -> Vec<u8> {
    let mut payload = Vec::new();
    for (name, data) in sections {
        payload.extend_from_slice(&(name.len() as u32).to_le_bytes());
        payload.extend_from_slice(name.as_bytes());
        payload.extend_from_slice(&(data.len() as u64).to_le_bytes());
        payload.extend_from_slice(data);
    }
    let mut out = Vec::with_capacity(payload.len() + 32);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Opens checkpoint bytes: checks magic, version, length and checksum; returns the sections.
pub fn unseal(origin: &str, bytes: &[u8]) -> Result<Vec<(String, Vec<u8>)>, CheckpointError> {
    if bytes.len() < 12 || &bytes[..12] != MAGIC {
        return Err(CheckpointError::Foreign(origin.into()));
    }
    if bytes.len() < 32 {
        return Err(CheckpointError::Truncated(origin.into()));
    }
    let version = u32::from_le_bytes(bytes[12..16].try_into().unwrap());
    if version != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            path: origin.into(),
            found: version,
        });
    }
    let len = u64::from_le_bytes(bytes[16..24].try_into().unwrap()) as usize;
    let sum = u64::from_le_bytes(bytes[24..32].try_into().unwrap());
    let payload = &bytes[32..];
    if payload.len() != len {
        return Err(CheckpointError::Truncated(origin.into()));
    }
    if fnv1a(payload) != sum {
        return Err(CheckpointError::Checksum(origin.into()));
    }
    let mut out = Vec::new();
    let mut p = payload;
    while !p.is_empty() {
        let bad = || CheckpointError::Truncated(origin.into());
        if p.len() < 4 {
            return Err(bad());
        }
        let nl = u32::from_le_bytes(p[..4].try_into().unwrap()) as usize;
        if p.len() < 4 + nl + 8 {
            return Err(bad());
        }
        let name = String::from_utf8_lossy(&p[4..4 + nl]).into_owned();
        let dl = u64::from_le_bytes(p[4 + nl..12 + nl].try_into().unwrap()) as usize;
        if p.len() < 12 + nl + dl {
            return Err(bad());
        }
        out.push((name, p[12 + nl..12 + nl + dl].to_vec()));
        p = &p[12 + nl + dl..];
    }
    Ok(out)
}

/// Finds a section by name.
pub fn section<'a>(
    sections: &'a [(String, Vec<u8>)],
    name: &str,
) -> Result<&'a [u8], CheckpointError> {
    sections
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, d)| d.as_slice())
        .ok_or_else(|| CheckpointError::MissingSection(name.into()))
}

/// File name of the checkpoint at `step`.
pub fn file_name(step: u64) -> String {
    format!("checkpoint-{step:012}.ckpt")
}

/// The checkpoint files of `dir`, oldest first (by step, from the file name).
pub fn list(dir: &Path) -> Result<Vec<PathBuf>, CheckpointError> {
    let rd = std::fs::read_dir(dir).map_err(|e| CheckpointError::Io {
        path: dir.display().to_string(),
        source: e,
    })?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("checkpoint-") && n.ends_with(".ckpt"))
        })
        .collect();
    v.sort();
    Ok(v)
}

/// Writes `bytes` as the checkpoint of `step` in `dir` (atomically, fsynced) and removes all but
/// the newest `keep` checkpoints.
pub fn save_rotating(
    dir: &Path,
    step: u64,
    bytes: &[u8],
    keep: usize,
) -> Result<PathBuf, CheckpointError> {
    let path = dir.join(file_name(step));
    write_atomic_bytes(&path, bytes).map_err(|e| CheckpointError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let all = list(dir)?;
    if all.len() > keep {
        for old in &all[..all.len() - keep] {
            let _ = std::fs::remove_file(old);
        }
    }
    Ok(path)
}

/// A checkpoint read back.
#[derive(Debug)]
pub struct Loaded {
    /// The checkpoint file read.
    pub path: PathBuf,
    /// Its sections: name and bytes.
    pub sections: Vec<(String, Vec<u8>)>,
    /// Newer checkpoints that were damaged and skipped, with the reason.
    pub skipped: Vec<String>,
}

/// Reads the newest valid checkpoint of `dir`, falling back to older ones.
pub fn load_newest_valid(dir: &Path) -> Result<Loaded, CheckpointError> {
    let mut skipped = Vec::new();
    for path in list(dir)?.into_iter().rev() {
        let origin = path.display().to_string();
        match std::fs::read(&path) {
            Ok(bytes) => match unseal(&origin, &bytes) {
                Ok(sections) => {
                    return Ok(Loaded {
                        path,
                        sections,
                        skipped,
                    })
                }
                Err(e) => skipped.push(e.to_string()),
            },
            Err(e) => skipped.push(format!("{origin}: {e}")),
        }
    }
    Err(CheckpointError::NoneValid {
        dir: dir.display().to_string(),
        skipped,
    })
}
