//! `granbub bench scaling`: two beds timed in turns in one process; the JSON reports both with the
//! steps each ran (turns × its block; the small bed's block scaled by N_large/N_small) and the
//! cost growth; bad options exit 2 naming the option.

use std::path::PathBuf;
use std::process::Command;

fn excerpt() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../granbub-dem/tests/fixtures/bed_excerpt.data")
}

fn granbub(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_granbub"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn scaling_times_two_beds_in_turns_and_reports_the_cost_growth() {
    let bed = excerpt();
    let bed = bed.to_str().unwrap();
    let o = granbub(&[
        "bench",
        "scaling",
        "--small",
        bed,
        "--large",
        bed,
        "--large-tile",
        "2",
        "--turns",
        "2",
        "--block",
        "5",
        "--warm",
        "5",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (small, large) = (&v["small"], &v["large"]);
    let ns = small["particles"].as_u64().unwrap();
    assert!(ns > 10, "{v}");
    assert_eq!(large["particles"].as_u64().unwrap(), 2 * ns);
    assert_eq!(large["steps"], 10, "turns × block");
    assert_eq!(small["steps"], 20, "turns × block × N_large/N_small");
    assert_eq!(v["turns"], 2);
    let g = v["cost_growth_percent"].as_f64().unwrap();
    let want = 100.0
        * (small["particle_steps_per_second"].as_f64().unwrap()
            / large["particle_steps_per_second"].as_f64().unwrap()
            - 1.0);
    assert!(
        (g - want).abs() < 1e-9 * want.abs().max(1.0),
        "{g} vs {want}"
    );
}

#[test]
fn scaling_refuses_bad_options_with_exit_2() {
    let bed = excerpt();
    let bed = bed.to_str().unwrap();
    for (args, needle) in [
        (vec!["--turns", "0"], "--turns"),
        (vec!["--block", "0"], "--block"),
        (vec!["--large-tile", "0"], "--large"),
        (vec!["--threads", "0"], "--threads"),
    ] {
        let mut a = vec!["bench", "scaling", "--small", bed, "--large", bed];
        a.extend(args);
        let o = granbub(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{a:?}: {err}");
    }
    let o = granbub(&["bench", "scaling", "--small", "bed.data.gz", "--large", bed]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("gzip -dk"));
}

/// `granbub bench bed` writes a settled bed as a LAMMPS data file that the data reader reads back
/// with every value unchanged, and that `bench dem --bed` runs on: the container it implies is the
/// benchmark container (width W = 60 mm sqrt(N/20 000), 10 mm deep, bottom at 0).
#[test]
fn bench_bed_writes_a_data_file_that_reads_back_and_runs() {
    use granbub_dem::benchmark::{bed_from_data, width_for};
    use granbub_dem::io::lammps_data::LammpsData;

    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bed_tiny.data");
    let o = granbub(&[
        "bench",
        "bed",
        "--particles",
        "150",
        "--threads",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let data = LammpsData::read(&out).unwrap();
    let n = data.len();
    assert_eq!(n, 150);
    assert!(data.has_velocities);
    assert_eq!(data.n_atom_types, 3);
    assert_eq!(data.id, (1..=n as u32).collect::<Vec<_>>());
    // size classes: type 1 = d_b, 2 = 0.9 d_b, 3 = 1.1 d_b; all particles 6000 kg/m³
    for k in 0..n {
        let want = [1.16e-3, 0.9 * 1.16e-3, 1.1 * 1.16e-3][data.atom_type[k] as usize - 1];
        assert!((data.diameter[k] / want - 1.0).abs() < 1e-12, "atom {k}");
        assert!((data.density[k] / 6000.0 - 1.0).abs() < 1e-12, "atom {k}");
    }
    // settled: every particle inside the container, slow
    let w = width_for(150);
    for (k, x) in data.position.iter().enumerate() {
        let r = 0.5 * data.diameter[k];
        assert!(x[0] > -1e-4 && x[0] < w + 1e-4, "atom {k}: {x:?}");
        assert!(
            x[1] > r - 1e-4 && x[2] > -1e-4 && x[2] < 0.010 + 1e-4,
            "atom {k}: {x:?}"
        );
    }
    let v2 = data
        .velocity
        .iter()
        .map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    assert!((v2.sum::<f64>() / n as f64).sqrt() < 0.01, "rms speed");
    // written text parses back to the same values, bit for bit
    let mut text = Vec::new();
    data.write_to(&mut text).unwrap();
    assert_eq!(
        LammpsData::parse_str(std::str::from_utf8(&text).unwrap()).unwrap(),
        data
    );
    assert_eq!(
        text,
        std::fs::read(&out).unwrap(),
        "same bytes as the written file"
    );
    // the container it implies (data box less the peers' margins) is the benchmark container
    let sys = bed_from_data(&data, 1, 1).unwrap();
    for (k, want) in [(0, w), (2, 0.010)] {
        let ext = sys.container.hi[k] - sys.container.lo[k];
        assert!((ext - want).abs() < 1e-12, "axis {k}: {ext} vs {want}");
        assert!(sys.container.lo[k].abs() < 1e-12, "axis {k}");
    }
    assert!(sys.container.lo[1].abs() < 1e-12);
    // `bench dem` on the written bed, 5 steps, with the extra arguments `extra`
    let bench_dem = |extra: &[&str]| {
        let bed = out.to_str().unwrap();
        let mut args = vec!["bench", "dem", "--bed", bed, "--steps", "5", "--warm", "0"];
        args.extend(["--threads", "1", "--json"]);
        args.extend_from_slice(extra);
        let o = granbub(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = bench_dem(&[]);
    assert_eq!(v["particles"].as_u64(), Some(n as u64));
    // the AVX2 build on request, reported, with the same contacts as the default choice (the
    // same bits: tests/determinism.rs in granbub-dem)
    let kernels = |choice: &str| bench_dem(&["--kernels", choice]);
    let (auto, avx2) = (kernels("auto"), kernels("avx2"));
    assert_eq!(avx2["kernels"].as_str(), Some("avx2"));
    assert!(
        ["avx512", "avx2"].contains(&auto["kernels"].as_str().unwrap()),
        "{auto}"
    );
    assert_eq!(auto["contacts_per_particle"], avx2["contacts_per_particle"]);
    let o = granbub(&["bench", "dem", "--kernels", "sse2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--kernels"));
    // a missing folder is bad input, exit 2, naming the flag
    let missing = dir.path().join("no/such/bed.data");
    let o = granbub(&[
        "bench",
        "bed",
        "--particles",
        "150",
        "--out",
        missing.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--out"));
}
