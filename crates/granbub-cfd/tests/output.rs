//! Gas VTK output: ImageData with ε, u, p, U* next to the particles in one .pvd series.

use granbub_cfd::coupling::{CfdDem, CouplingConfig};
use granbub_cfd::output::write_frame;
use granbub_dem::container::BoxContainer;
use granbub_dem::io::vtk::PvdCollection;
use granbub_dem::material::{Material, MaterialTable};
use granbub_dem::particles::Particles;
use granbub_dem::system::{DemConfig, DemSystem};

#[test]
fn fluid_and_particles_share_one_pvd_series() {
    let mut p = Particles::new();
    for i in 0..8 {
        p.push([2e-3 + 2e-3 * i as f64, 3e-3, 5e-3], 0.58e-3, 6000.0, 0, 0);
    }
    let mats = MaterialTable::new(vec![Material::paper_bulk()]).unwrap();
    let dem = DemSystem::new(
        p,
        mats,
        BoxContainer::open_top(0.02, 0.02, 0.01, 0),
        DemConfig::default(),
    )
    .unwrap();
    let mut s = CfdDem::new(dem, CouplingConfig::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut pvd = PvdCollection::create(dir.path().join("run.pvd")).unwrap();
    write_frame(dir.path(), &mut pvd, &s, 0).unwrap();
    s.step_fixed().unwrap();
    write_frame(dir.path(), &mut pvd, &s, 1).unwrap();
    let xml = std::fs::read_to_string(dir.path().join("run.pvd")).unwrap();
    for f in ["particles_000000.vtu", "gas_000000.vti", "gas_000001.vti"] {
        assert!(xml.contains(f), "{xml}");
        assert!(dir.path().join(f).exists());
    }
    assert!(
        xml.contains("part=\"1\"") && xml.contains("part=\"0\""),
        "{xml}"
    );
    let vti = std::fs::read(dir.path().join("gas_000001.vti")).unwrap();
    let head = String::from_utf8_lossy(&vti[..vti.len().min(4000)]).to_string();
    for name in [
        "\"eps\"",
        "\"u\"",
        "\"p\"",
        "\"U_star\"",
        "WholeExtent=\"0 4 0 4 0 2\"",
    ] {
        assert!(head.contains(name), "{name} missing in {head}");
    }
}
