//! LAMMPS/LIGGGHTS data file import: hand-made fixture, an excerpt of the real
//! 20k bed, the full committed 20k benchmark bed, and error messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use granbub_dem::io::lammps_data::{lammps_omega_to_granbub, lammps_to_granbub};
use granbub_dem::io::{LammpsData, LammpsDataError};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[test]
fn three_sphere_fixture() {
    let d = LammpsData::read(fixture("three_spheres.data")).unwrap();
    assert_eq!(d.len(), 3);
    assert_eq!(d.n_atom_types, 2);
    assert!(d.title.starts_with("LAMMPS data file, hand-made"));
    // Box: granbub (x, y, z) = LAMMPS (x, z, y).
    assert_eq!(d.box_lo, [-0.01, 0.0, -0.003]);
    assert_eq!(d.box_hi, [0.02, 0.05, 0.004]);
    assert_eq!(d.id, vec![2, 5, 7]);
    assert_eq!(d.atom_type, vec![1, 1, 2]);
    assert_eq!(d.diameter, vec![0.001, 0.0015, 0.002]);
    assert_eq!(d.radius(), vec![0.0005, 0.00075, 0.001]);
    assert_eq!(d.density, vec![6000.0, 6000.000000000001, 2500.0]);
    assert_eq!(d.position[0], [-0.005, 0.04, -0.001]);
    assert_eq!(d.position[2], [0.001, 0.003, 0.002]);
    assert_eq!(d.image[0], [1, 0, -1]);
    assert_eq!(d.image[2], [0, 1, 0]);
    assert!(d.has_velocities);
    assert_eq!(d.velocity[0], [1.0, 3.0, 2.0]);
    assert_eq!(d.omega[0], [-10.0, -30.0, -20.0]);
    assert_eq!(d.velocity[1], [0.0; 3]);
    assert_eq!(d.velocity[2], [-0.5, -0.125, 0.25]);
    assert_eq!(d.omega[2], [-4.0, -6.0, 5.0]);
}

/// The mapping keeps rigid-body kinematics: v = ω × r in LAMMPS axes implies
/// v' = ω' × r' in granbub axes (ω picks up the reflection's sign).
#[test]
fn axis_mapping_preserves_rigid_rotation() {
    let cases = [
        ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 2.0, 0.0], [1.0, 0.0, 0.0]),
        ([0.3, -1.2, 2.5], [-0.7, 0.4, 1.1]),
    ];
    for (omega, r) in cases {
        let v = cross(omega, r);
        let (w2, r2, v2) = (
            lammps_omega_to_granbub(omega),
            lammps_to_granbub(r),
            lammps_to_granbub(v),
        );
        let v2_expected = cross(w2, r2);
        for k in 0..3 {
            assert!((v2[k] - v2_expected[k]).abs() < 1e-12, "{omega:?} {r:?}");
        }
        // Without the sign flip it would be the wrong way round.
        let wrong = cross(lammps_to_granbub(omega), r2);
        assert!((0..3).any(|k| (wrong[k] - v2[k]).abs() > 1e-6));
    }
    // Spin about the LAMMPS vertical (z) becomes spin about granbub's -y:
    // a mirror image turns counter-clockwise into clockwise seen from above.
    assert_eq!(lammps_omega_to_granbub([0.0, 0.0, 1.0]), [-0.0, -1.0, -0.0]);
}

fn check_bed(d: &LammpsData, n: usize) {
    assert_eq!(d.len(), n);
    assert_eq!(d.n_atom_types, 3);
    assert!(d.id.windows(2).all(|w| w[0] < w[1]), "ids not ascending");
    // LAMMPS box: x [-0.001, 0.061], y (depth) [-0.001, 0.011], z (up) [-0.002, 0.1049325].
    assert_eq!(d.box_lo, [-0.001, -0.002, -0.001]);
    assert_eq!(d.box_hi, [0.061, 0.1049325, 0.011]);
    let sizes_mm = [1.044, 1.16, 1.276];
    for i in 0..d.len() {
        let dmm = d.diameter[i] * 1e3;
        let t = d.atom_type[i] as usize;
        assert!((1..=3).contains(&t));
        assert!(
            sizes_mm.iter().any(|s| (dmm - s).abs() < 1e-9),
            "atom {} diameter {dmm} mm",
            d.id[i]
        );
        assert!((d.density[i] - 6000.0).abs() < 1e-9);
        for k in 0..3 {
            let p = d.position[i][k];
            assert!(
                d.box_lo[k] <= p && p <= d.box_hi[k],
                "atom {} outside box",
                d.id[i]
            );
        }
    }
    assert!(d.has_velocities);
}

#[test]
fn bed_excerpt_from_bed_20k() {
    let d = LammpsData::read(fixture("bed_excerpt.data")).unwrap();
    check_bed(&d, 200);
    assert_eq!(d.id[0], 1);
    // Atom 1: `1 1 0.00116 6000.000000000001 x y z 0 0 0` (LAMMPS axes).
    let (x, y, z) = (
        0.0006198892366211457,
        0.0005892812395444031,
        0.0005758187945672561,
    );
    assert_eq!(d.position[0], [x, z, y]);
    assert_eq!(d.diameter[0], 0.00116);
    // Atom 1 velocity line.
    let v = [
        -5.599021922191631e-07,
        -2.930262676604589e-07,
        -3.3308634144799434e-07,
    ];
    let w = [
        0.0001269959281271979,
        -0.0009841136488773527,
        0.000645026066325639,
    ];
    assert_eq!(d.velocity[0], [v[0], v[2], v[1]]);
    assert_eq!(d.omega[0], [-w[0], -w[2], -w[1]]);
    // These 200 atoms are the bottom of the bed: near the floor in granbub y,
    // spread over the whole depth z.
    let ymax = d.position.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
    assert!(
        ymax < 0.01,
        "excerpt should sit at the bottom, y max {ymax}"
    );
    // Diameter by type: 1 -> 1.16 mm, 2 -> 1.044 mm, 3 -> 1.276 mm.
    for i in 0..d.len() {
        let want = [1.16e-3, 1.044e-3, 1.276e-3][d.atom_type[i] as usize - 1];
        assert_eq!(d.diameter[i], want);
    }
}

/// The full 20 286-atom benchmark bed committed under `bench/peers/data/`, streamed through
/// `gzip -dc`.
#[test]
fn full_bed_20k() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../bench/peers/data/bed_20k.data.gz");
    assert!(
        path.exists(),
        "{} is missing from the repository",
        path.display()
    );
    let mut child = Command::new("gzip")
        .arg("-dc")
        .arg(&path)
        .stdout(Stdio::piped())
        .spawn()
        .expect("gzip");
    let out = std::io::BufReader::new(child.stdout.take().unwrap());
    let d = LammpsData::from_reader(out).unwrap();
    assert!(child.wait().unwrap().success());
    check_bed(&d, 20286);
    // The bed is tall in LAMMPS z, i.e. granbub y.
    let ymax = d.position.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
    let zmax = d.position.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
    assert!(ymax > 0.04 && zmax < 0.011, "ymax {ymax} zmax {zmax}");
}

fn err(text: &str) -> String {
    match LammpsData::parse_str(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const HEAD: &str = "title\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n";

#[test]
fn errors_name_line_and_expectation() {
    let ok = format!("{HEAD}Atoms # sphere\n\n1 1 0.1 1 0.5 0.5 0.5\n2 1 0.1 1 0.2 0.2 0.2\n");
    let d = LammpsData::parse_str(&ok).unwrap();
    assert!(!d.has_velocities);
    assert_eq!(d.velocity, vec![[0.0; 3]; 2]);

    let e = err(&format!(
        "{HEAD}Atoms\n\n1 1 0.1 1 0.5 0.5\n2 1 0.1 1 0.2 0.2 0.2\n"
    ));
    assert!(
        e.starts_with("line 11: expected `id type diameter density x y z"),
        "{e}"
    );
    assert!(e.contains("got 6"), "{e}");

    let e = err(&format!(
        "{HEAD}Atoms\n\n1 1 0.1 1 0.5 abc 0.5\n2 1 0.1 1 0.2 0.2 0.2\n"
    ));
    assert!(e.starts_with("line 11: expected y (got `abc`)"), "{e}");

    let e = err(&format!("{HEAD}Atoms\n\n1 1 0.1 1 0.5 0.5 0.5\n"));
    assert!(
        e.contains("end of file in section `Atoms` after 1 of 2 lines"),
        "{e}"
    );

    let e = err(&format!(
        "{HEAD}Atoms\n\n1 1 0.1 1 0.5 0.5 0.5\n\nVelocities\n\n1 0 0 0 0 0 0\n"
    ));
    assert!(
        e.starts_with("line 13: section `Atoms` has 1 lines, header says 2"),
        "{e}"
    );

    let e = err(&format!(
        "{HEAD}Atoms\n\n1 1 0.1 1 0.5 0.5 0.5\n1 1 0.1 1 0.2 0.2 0.2\n"
    ));
    assert!(e.contains("duplicate atom id 1"), "{e}");

    let e = err(&format!(
        "{HEAD}Atoms\n\n1 2 0.1 1 0.5 0.5 0.5\n2 1 0.1 1 0.2 0.2 0.2\n"
    ));
    assert!(e.starts_with("line 11: atom type 2 outside 1..=1"), "{e}");

    let e = err(&format!(
        "{HEAD}Atoms\n\n1 1 0.1 1 0.5 0.5 0.5\n2 1 0.1 1 0.2 0.2 0.2\n\nVelocities\n\n1 0 0 0 0 0 0\n3 0 0 0 0 0 0\n"
    ));
    assert!(
        e.starts_with("line 17: velocity for unknown atom id 3"),
        "{e}"
    );

    let e = err(&format!("{HEAD}Atoms # atomic\n\n1 1 0 0 0\n"));
    assert!(
        e.starts_with("line 9: atom style `atomic` is not supported"),
        "{e}"
    );

    let e = err("title\n\n2 atoms\n1 atom types\n0 1 xlo xhi\n0 1 zlo zhi\n\nAtoms\n\n");
    assert_eq!(e, "LAMMPS data file has no `ylo yhi` header line");

    let e = err("title\n\n2 atoms\n0 1 xlo xhi\n1 0 ylo yhi\n");
    assert_eq!(e, "line 5: box bounds 1 >= 0");

    let e = err("title\n\n2.5 atoms\n");
    assert!(
        e.starts_with("line 3: expected atom count (got `2.5`)"),
        "{e}"
    );

    let e = err("title\n\n2 atoms\n0 1 2 xlo xhi\n");
    assert!(e.starts_with("line 4: expected `LO HI xlo xhi`"), "{e}");

    let e = err("title\n\n2 atoms\n0.1 0 0 xy xz yz\n");
    assert_eq!(e, "line 4: triclinic boxes are not supported");

    let e = err("title\n\n2 atoms\n3\n");
    assert!(
        e.starts_with("line 4: expected a header line `VALUE keyword`"),
        "{e}"
    );

    let e = err(&format!("{HEAD}Masses\n\n1 1.0\n"));
    assert_eq!(e, "LAMMPS data file has no `Atoms` section");

    let e = err("");
    assert!(e.contains("file is empty"), "{e}");

    let r = LammpsData::read("/nonexistent/x.data");
    assert!(matches!(r, Err(LammpsDataError::Open { .. })));
}
