//! Reads granbub's VTK output back with real VTK readers (Python `meshio` and
//! the `vtk` package from `<repo>/.venv`, see `.ci/setup-python.sh`): a `.vtu`
//! of particles, a `.vti` of cell data and the `.pvd` series referencing them.
//!
//! With `CI=true` a missing venv or reader is a failure; elsewhere the test
//! prints a warning and returns.

use std::path::{Path, PathBuf};
use std::process::Command;

use granbub_dem::io::{write_vti_cell_data, write_vtu, ParticleFields, PvdCollection};
use serde_json::Value;

const READER_SCRIPT: &str = r#"
import json, os, sys
import xml.etree.ElementTree as ET
import numpy as np
import meshio
from vtkmodules.vtkIOXML import vtkXMLImageDataReader, vtkXMLUnstructuredGridReader
from vtkmodules.util.numpy_support import vtk_to_numpy

errors = []
def watch(reader):
    reader.AddObserver("ErrorEvent", lambda obj, ev: errors.append(f"{type(obj).__name__}: {ev}"))
    return reader

def arrays(data):
    out = {}
    for i in range(data.GetNumberOfArrays()):
        a = data.GetArray(i)
        out[a.GetName()] = {
            "ncomp": a.GetNumberOfComponents(),
            "type": a.GetDataTypeAsString(),
            "values": vtk_to_numpy(a).ravel().tolist(),
        }
    return out

def read_vtu(path):
    r = watch(vtkXMLUnstructuredGridReader()); r.SetFileName(path); r.Update()
    g = r.GetOutput()
    n = g.GetNumberOfCells()
    return {
        "n_points": g.GetNumberOfPoints(),
        "n_cells": n,
        "cell_types": sorted({g.GetCellType(i) for i in range(n)}),
        "points": vtk_to_numpy(g.GetPoints().GetData()).ravel().tolist() if g.GetPoints() else [],
        "point_data": arrays(g.GetPointData()),
        "field_data": arrays(g.GetFieldData()),
    }

def read_vti(path):
    r = watch(vtkXMLImageDataReader()); r.SetFileName(path); r.Update()
    g = r.GetOutput()
    return {
        "dims": list(g.GetDimensions()),
        "origin": list(g.GetOrigin()),
        "spacing": list(g.GetSpacing()),
        "n_cells": g.GetNumberOfCells(),
        "cell_data": arrays(g.GetCellData()),
        "field_data": arrays(g.GetFieldData()),
    }

vtu, vti, pvd = sys.argv[1:4]
out = {}

m = meshio.read(vtu)
out["meshio"] = {
    "points": m.points.ravel().tolist(),
    "cells": [[c.type, len(c.data)] for c in m.cells],
    "point_data": {k: {"dtype": str(v.dtype), "shape": list(v.shape), "values": v.ravel().tolist()}
                   for k, v in m.point_data.items()},
    "field_data": {k: np.asarray(v).ravel().tolist() for k, v in m.field_data.items()},
}
out["vtk_vtu"] = read_vtu(vtu)
out["vtk_vti"] = read_vti(vti)

root = ET.parse(pvd).getroot()
base = os.path.dirname(pvd)
sets = []
for ds in root.iter("DataSet"):
    f = ds.get("file")
    full = os.path.join(base, f)
    entry = {"timestep": float(ds.get("timestep")), "part": int(ds.get("part")), "file": f,
             "exists": os.path.isfile(full)}
    if entry["exists"]:
        if f.endswith(".vtu"):
            d = read_vtu(full)
            entry["n"] = d["n_points"]
            entry["TIME"] = d["field_data"]["TIME"]["values"][0]
        elif f.endswith(".vti"):
            d = read_vti(full)
            entry["n"] = d["n_cells"]
            entry["TIME"] = d["field_data"]["TIME"]["values"][0]
    sets.append(entry)
out["pvd"] = {"root_type": root.get("type"), "datasets": sets}
out["errors"] = errors
print(json.dumps(out))
"#;

fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The venv's Python if it has the readers; `None` (warning) or panic (CI) if not.
fn reader_python() -> Option<PathBuf> {
    let py = std::env::var_os("GRANBUB_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".venv/bin/python"));
    let ok = Command::new(&py)
        .args(["-c", "import meshio, vtkmodules.vtkIOXML"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if ok {
        return Some(py);
    }
    let msg = format!(
        "Python VTK readers not available at {} (run .ci/setup-python.sh)",
        py.display()
    );
    if std::env::var("CI").map(|v| v == "true").unwrap_or(false) {
        panic!("{msg}");
    }
    eprintln!("warning: {msg}; VTK reader test not run");
    None
}

/// Deterministic, "ugly" values so byte-order or offset mistakes show.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn as_f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn assert_close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        // JSON text round trip: allow one ulp or so.
        assert!(
            (g - w).abs() <= 1e-15 * w.abs().max(1e-300),
            "{what}[{i}]: read {g}, wrote {w}"
        );
    }
}

fn flat(v: &[[f64; 3]]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

#[test]
fn vtk_readers_read_granbub_output() {
    let Some(py) = reader_python() else { return };
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("particles")).unwrap();
    std::fs::create_dir_all(dir.path().join("gas")).unwrap();

    // Particles.
    let n = 317;
    let mut rng = Lcg(42);
    let mut u = || rng.next();
    let position: Vec<[f64; 3]> = (0..n)
        .map(|_| [0.06 * u(), 0.1 * u(), 0.01 * u()])
        .collect();
    let velocity: Vec<[f64; 3]> = (0..n).map(|_| [u() - 0.5, -u(), 1e-9 * u()]).collect();
    let omega: Vec<[f64; 3]> = (0..n)
        .map(|_| [300.0 * u(), -u(), 1e3 * (u() - 0.5)])
        .collect();
    let radius: Vec<f64> = (0..n).map(|_| 5e-4 + 1e-4 * u()).collect();
    let phase: Vec<u8> = (0..n).map(|i| [0u8, 1, 2, 255][i % 4]).collect();
    let id: Vec<u32> = (0..n).map(|i| 4_000_000_000 - 7 * i as u32).collect();
    let p = ParticleFields {
        position: &position,
        velocity: &velocity,
        omega: &omega,
        radius: &radius,
        phase: &phase,
        id: &id,
    };

    // Gas grid: 5 x 4 x 3 cells, a scalar and a vector.
    let dims = [5usize, 4, 3];
    let nc = dims.iter().product::<usize>();
    let origin = [-0.001, -0.002, -0.001];
    let spacing = [0.0124, 0.0267, 0.004];
    let pressure: Vec<f64> = (0..nc).map(|c| 1e5 + c as f64 + 0.25).collect();
    let gas_u: Vec<f64> = (0..3 * nc).map(|k| (k as f64).sin()).collect();
    let fields = [("pressure", 1, &pressure[..]), ("U", 3, &gas_u[..])];

    let pvd_path = dir.path().join("series.pvd");
    let mut pvd = PvdCollection::create(&pvd_path).unwrap();
    let times = [0.0, 1.5e-3];
    for (k, &t) in times.iter().enumerate() {
        let vtu = format!("particles/p_{k:04}.vtu");
        let vti = format!("gas/g_{k:04}.vti");
        write_vtu(dir.path().join(&vtu), &p, t).unwrap();
        write_vti_cell_data(dir.path().join(&vti), origin, spacing, dims, &fields, t).unwrap();
        pvd.add(t, &vtu, 0).unwrap();
        pvd.add(t, &vti, 1).unwrap();
    }
    // A restart continues the series.
    let mut pvd = PvdCollection::load(&pvd_path).unwrap();
    assert_eq!(pvd.entries().len(), 4);
    let t2 = 3e-3;
    write_vtu(dir.path().join("particles/p_0002.vtu"), &p, t2).unwrap();
    pvd.add(t2, "particles/p_0002.vtu", 0).unwrap();

    let script = dir.path().join("read_vtk.py");
    std::fs::write(&script, READER_SCRIPT).unwrap();
    let out = Command::new(&py)
        .arg(&script)
        .arg(dir.path().join("particles/p_0001.vtu"))
        .arg(dir.path().join("gas/g_0001.vti"))
        .arg(&pvd_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "python reader failed:\n{stderr}");
    let j: Value = serde_json::from_slice(&out.stdout).expect("reader JSON");
    assert_eq!(
        j["errors"].as_array().unwrap().len(),
        0,
        "VTK errors: {}\n{stderr}",
        j["errors"]
    );

    // --- meshio on the .vtu ---
    let m = &j["meshio"];
    assert_close(&as_f64s(&m["points"]), &flat(&position), "meshio points");
    assert_eq!(m["cells"], serde_json::json!([["vertex", n]]));
    let pd = &m["point_data"];
    assert_close(&as_f64s(&pd["radius"]["values"]), &radius, "meshio radius");
    let diam: Vec<f64> = radius.iter().map(|r| 2.0 * r).collect();
    assert_close(
        &as_f64s(&pd["diameter"]["values"]),
        &diam,
        "meshio diameter",
    );
    assert_eq!(pd["velocity"]["shape"], serde_json::json!([n, 3]));
    assert_close(
        &as_f64s(&pd["velocity"]["values"]),
        &flat(&velocity),
        "meshio velocity",
    );
    assert_close(
        &as_f64s(&pd["omega"]["values"]),
        &flat(&omega),
        "meshio omega",
    );
    assert_eq!(pd["phase"]["dtype"], "uint8");
    let ph: Vec<u64> = pd["phase"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(ph, phase.iter().map(|&v| v as u64).collect::<Vec<_>>());
    assert_eq!(pd["id"]["dtype"], "uint32");
    let ids: Vec<u64> = pd["id"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(ids, id.iter().map(|&v| v as u64).collect::<Vec<_>>());
    assert_close(&as_f64s(&m["field_data"]["TIME"]), &[1.5e-3], "meshio TIME");

    // --- VTK's own XML reader on the .vtu ---
    let v = &j["vtk_vtu"];
    assert_eq!(v["n_points"], n);
    assert_eq!(v["n_cells"], n);
    assert_eq!(v["cell_types"], serde_json::json!([1])); // VTK_VERTEX
    assert_close(&as_f64s(&v["points"]), &flat(&position), "vtk points");
    let vp = &v["point_data"];
    assert_eq!(vp["velocity"]["ncomp"], 3);
    assert_eq!(vp["omega"]["ncomp"], 3);
    assert_eq!(vp["radius"]["type"], "double");
    assert_eq!(vp["phase"]["type"], "unsigned char");
    assert_eq!(vp["id"]["type"], "unsigned int");
    assert_close(&as_f64s(&vp["omega"]["values"]), &flat(&omega), "vtk omega");
    assert_close(&as_f64s(&vp["radius"]["values"]), &radius, "vtk radius");
    assert_close(
        &as_f64s(&v["field_data"]["TIME"]["values"]),
        &[1.5e-3],
        "vtk TIME",
    );

    // --- VTK's reader on the .vti ---
    let g = &j["vtk_vti"];
    assert_eq!(g["dims"], serde_json::json!([6, 5, 4])); // points = cells + 1
    assert_close(&as_f64s(&g["origin"]), &origin, "vti origin");
    assert_close(&as_f64s(&g["spacing"]), &spacing, "vti spacing");
    assert_eq!(g["n_cells"], nc);
    assert_eq!(g["cell_data"]["pressure"]["ncomp"], 1);
    assert_close(
        &as_f64s(&g["cell_data"]["pressure"]["values"]),
        &pressure,
        "vti pressure",
    );
    assert_eq!(g["cell_data"]["U"]["ncomp"], 3);
    assert_close(&as_f64s(&g["cell_data"]["U"]["values"]), &gas_u, "vti U");
    assert_close(
        &as_f64s(&g["field_data"]["TIME"]["values"]),
        &[1.5e-3],
        "vti TIME",
    );

    // --- the .pvd series ---
    let s = &j["pvd"];
    assert_eq!(s["root_type"], "Collection");
    let sets = s["datasets"].as_array().unwrap();
    assert_eq!(sets.len(), 5);
    let expect = [
        (0.0, 0, "particles/p_0000.vtu", n),
        (0.0, 1, "gas/g_0000.vti", nc),
        (1.5e-3, 0, "particles/p_0001.vtu", n),
        (1.5e-3, 1, "gas/g_0001.vti", nc),
        (3e-3, 0, "particles/p_0002.vtu", n),
    ];
    for (e, (t, part, file, count)) in sets.iter().zip(expect) {
        assert_eq!(e["file"], file);
        assert_eq!(e["part"], part);
        assert_eq!(e["exists"], true, "{file} missing");
        assert_close(&[e["timestep"].as_f64().unwrap()], &[t], "pvd timestep");
        assert_close(&[e["TIME"].as_f64().unwrap()], &[t], "referenced file TIME");
        assert_eq!(e["n"], count);
    }
}
