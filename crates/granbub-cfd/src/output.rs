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

/// Writes frame `index` (particles `particles_NNNNNN.vtu`, gas `gas_NNNNNN.vti`) into `dir` and
/// adds both to the collection `pvd` (parts 0 and 1) at the current time.
pub fn write_frame(
    dir: &Path,
    pvd: &mut PvdCollection,
    s: &CfdDem,
    index: usize,
) -> io::Result<()> {
    let pf = s.dem.particle_fields();
    let pname = format!("particles_{index:06}.vtu");
    let gname = format!("gas_{index:06}.vti");
    write_vtu(dir.join(&pname), &pf, s.time)?;
    write_fluid_vti(&dir.join(&gname), s)?;
    pvd.add(s.time, &pname, 0)?;
    pvd.add(s.time, &gname, 1)
}
