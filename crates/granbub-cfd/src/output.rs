//! VTK output of the gas: ImageData (`.vti`) cell data ε, u (interstitial, cell centre),
//! p and U* = |ε u|/U, written as part 1 of the same `.pvd` series as the particles (part 0), so
//! that ParaView shows both at each time.

use crate::coupling::CfdDem;
use granbub_dem::io::vtk::{write_vti_cell_data, write_vtu, PvdCollection};
use std::io;
use std::path::Path;

/// Writes the gas of `s` to `path` (`.vti`).
pub fn write_fluid_vti(path: &Path, s: &CfdDem) -> io::Result<()> {
    let g = &s.grid;
    let u = s.fields.velocity_centres(g);
    let u_in = s.solver.bc.inlet_velocity;
    let ustar = s.fields.u_star(g, if u_in > 0.0 { u_in } else { 1.0 });
    let fields = [
        ("eps", 1, &s.fields.eps[..]),
        ("u", 3, &u[..]),
        ("p", 1, &s.fields.p[..]),
        ("U_star", 1, &ustar[..]),
    ];
    write_vti_cell_data(path, g.origin, [g.h; 3], g.n, &fields, s.time)
}

/// The VTK series' part of the particles (in `particles_NNNNNN.vtu`).
pub const PARTICLES_PART: u32 = 0;
/// The VTK series' part of the gas (in `gas_NNNNNN.vti`).
pub const GAS_PART: u32 = 1;

/// The file of frame `index` of `part` ([`PARTICLES_PART`]: `particles_NNNNNN.vtu`,
/// [`GAS_PART`]: `gas_NNNNNN.vti`): the one definition of the frames' names.
pub fn frame_file(part: u32, index: u64) -> String {
    if part == GAS_PART {
        format!("gas_{index:06}.vti")
    } else {
        format!("particles_{index:06}.vtu")
    }
}

/// The part and index of a frame file name of [`frame_file`] (None for any other name).
pub fn frame_of_file(name: &str) -> Option<(u32, u64)> {
    let num = |rest: Option<&str>| rest.filter(|d| !d.is_empty()).and_then(|d| d.parse().ok());
    if let Some(i) = num(name
        .strip_prefix("particles_")
        .and_then(|r| r.strip_suffix(".vtu")))
    {
        return Some((PARTICLES_PART, i));
    }
    num(name
        .strip_prefix("gas_")
        .and_then(|r| r.strip_suffix(".vti")))
    .map(|i| (GAS_PART, i))
}

/// Writes frame `index` (particles `particles_NNNNNN.vtu`, gas `gas_NNNNNN.vti`) into `dir` and
/// adds both to the collection `pvd` (parts 0 and 1) at the current time.
pub fn write_frame(
    dir: &Path,
    pvd: &mut PvdCollection,
    s: &CfdDem,
    index: usize,
) -> io::Result<()> {
    let pf = s.dem.particle_fields();
    let pname = frame_file(PARTICLES_PART, index as u64);
    let gname = frame_file(GAS_PART, index as u64);
    write_vtu(dir.join(&pname), &pf, s.time)?;
    write_fluid_vti(&dir.join(&gname), s)?;
    pvd.add(s.time, &pname, PARTICLES_PART)?;
    pvd.add(s.time, &gname, GAS_PART)
}

#[cfg(test)]
mod name_tests {
    use super::*;

    #[test]
    fn frame_names_read_back() {
        for (part, i) in [
            (PARTICLES_PART, 0),
            (GAS_PART, 7),
            (PARTICLES_PART, 1_234_567),
        ] {
            assert_eq!(frame_of_file(&frame_file(part, i)), Some((part, i)));
        }
        assert_eq!(frame_file(GAS_PART, 3), "gas_000003.vti");
        for other in ["series.pvd", "particles_.vtu", "gas_000001.vtu", "mine.vtu"] {
            assert_eq!(frame_of_file(other), None, "{other}");
        }
    }
}
