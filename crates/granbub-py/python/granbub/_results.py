"""Reading run and sweep folders: summary.json, the CSV tables, the VTK series (particles and
gas) and the strip snapshots. Files are read by their headers and names, so columns, keys and
arrays added by later versions of granbub appear without a change here."""

from __future__ import annotations

import json
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Dict, Iterator, List, NamedTuple, Optional, Tuple, Union

import numpy as np

from . import _granbub as _native

PathLike = Union[str, "os.PathLike[str]"]

_VTK_TYPES = {
    "Float64": "<f8",
    "Float32": "<f4",
    "Int8": "i1",
    "UInt8": "u1",
    "Int16": "<i2",
    "UInt16": "<u2",
    "Int32": "<i4",
    "UInt32": "<u4",
    "Int64": "<i8",
    "UInt64": "<u8",
}


def read_csv(path: PathLike, frame: Optional[bool] = None) -> Any:
    """A CSV table by its header: a pandas DataFrame when pandas is installed (or ``frame`` is
    True), else a dict of numpy arrays (float where a column parses as numbers, else str)."""
    p = Path(path)
    if frame is None:
        try:
            import pandas  # noqa: F401

            frame = True
        except ImportError:
            frame = False
    if frame:
        import pandas as pd

        return pd.read_csv(p)
    with p.open(encoding="utf-8") as f:
        lines = [line.rstrip("\r\n") for line in f if line.strip()]
    if not lines:
        raise ValueError(f"{p}: empty file (no header)")
    header = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    cols: Dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        raw = [r[j] if j < len(r) else "" for r in rows]
        try:
            cols[name] = np.array([float(x) if x != "" else np.nan for x in raw], dtype=np.float64)
        except ValueError:
            cols[name] = np.array(raw, dtype=str)
    return cols


def _attrs(text: str) -> Dict[str, str]:
    return dict(re.findall(r'(\w+)="([^"]*)"', text))


def read_vtk(path: PathLike) -> Dict[str, Any]:
    """Reads a granbub VTK XML file (``.vtu`` or ``.vti``, appended raw binary, UInt64
    headers). Returns {"type", "attrs" (of the dataset element), "piece" (its attributes),
    "points", "point_data", "cell_data", "field_data"} with numpy arrays by array name."""
    p = Path(path)
    data = p.read_bytes()
    start = data.find(b"<AppendedData")
    head = (data if start < 0 else data[:start]).decode("utf-8")
    base = -1
    if start >= 0:
        base = data.index(b"_", start) + 1
    out: Dict[str, Any] = {
        "type": None,
        "attrs": {},
        "piece": {},
        "points": None,
        "point_data": {},
        "cell_data": {},
        "field_data": {},
        "cells": {},
    }
    section: List[str] = []
    for m in re.finditer(r"<(/?)(\w+)([^>]*?)(/?)>", head):
        closing, tag, rest, selfclose = m.groups()
        if closing:
            if section and section[-1] == tag:
                section.pop()
            continue
        a = _attrs(rest)
        if tag == "VTKFile":
            out["type"] = a.get("type")
            if a.get("header_type", "UInt32") != "UInt64" or a.get("compressor"):
                raise ValueError(f"{p}: not a granbub VTK file (header type or compression)")
        elif tag in ("UnstructuredGrid", "ImageData", "PolyData"):
            out["attrs"] = a
        elif tag == "Piece":
            out["piece"] = a
        elif tag == "DataArray":
            if a.get("format") != "appended" or base < 0:
                raise ValueError(f"{p}: DataArray {a.get('Name')!r} is not appended raw data")
            off = base + int(a["offset"])
            nbytes = int.from_bytes(data[off : off + 8], "little")
            dtype = np.dtype(_VTK_TYPES[a["type"]])
            arr = np.frombuffer(data, dtype=dtype, count=nbytes // dtype.itemsize, offset=off + 8)
            ncomp = int(a.get("NumberOfComponents", "1"))
            if ncomp > 1:
                arr = arr.reshape(-1, ncomp)
            arr = arr.astype(dtype.newbyteorder("="))
            where = section[-1] if section else ""
            name = a.get("Name", "")
            if where == "Points":
                out["points"] = arr
            elif where == "PointData":
                out["point_data"][name] = arr
            elif where == "CellData":
                out["cell_data"][name] = arr
            elif where == "FieldData":
                out["field_data"][name] = arr
            elif where == "Cells":
                out["cells"][name] = arr
        if not selfclose and tag != "DataArray":
            section.append(tag)
    return out


def read_pvd(path: PathLike) -> List[Tuple[float, int, Path]]:
    """The (time, part, file) entries of a ``.pvd`` collection, files relative to it resolved."""
    p = Path(path)
    root = ET.parse(p).getroot()
    return [
        (float(ds.get("timestep", "nan")), int(ds.get("part", "0")), p.parent / ds.get("file", ""))
        for ds in root.iter("DataSet")
    ]


class Frame(NamedTuple):
    """The particles of one VTK frame (SI units)."""

    time: float
    #: (n, 3) positions [m].
    position: np.ndarray
    #: (n,) radii [m].
    radius: np.ndarray
    #: (n,) phase: 0 bulk, 1 cluster.
    phase: np.ndarray
    #: (n, 3) velocities [m/s].
    velocity: np.ndarray
    #: Every point array of the file by name (radius, diameter, velocity, omega, phase, id, ...).
    arrays: Dict[str, np.ndarray]
    file: Path


class GasFrame(NamedTuple):
    """The gas fields of one frame on the uniform grid (cell centred, SI units).

    ``fields[name]`` has shape (nz, ny, nx) for scalars (eps, p, U_star) and (nz, ny, nx, 3) for
    vectors (u), so ``fields["eps"][k, j, i]`` is cell (i, j, k); ``x``, ``y``, ``z`` are the
    cell-centre coordinates."""

    time: float
    origin: np.ndarray
    spacing: np.ndarray
    #: Cells per axis (nx, ny, nz).
    cells: Tuple[int, int, int]
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    fields: Dict[str, np.ndarray]
    file: Path

    def __getitem__(self, name):  # type: ignore[override]
        if isinstance(name, str):
            return self.fields[name]
        return tuple.__getitem__(self, name)


class Strip(NamedTuple):
    """A strip snapshot: the central 0.375 W cut-out of the bed (Figs. 1b, 5)."""

    time: float
    x: np.ndarray
    y: np.ndarray
    radius: np.ndarray
    phase: np.ndarray


class Run:
    """A run folder (``granbub run --out DIR``)."""

    def __init__(self, dir: PathLike):
        self.dir = Path(dir)
        if not self.dir.is_dir():
            raise ValueError(f"dir: {self.dir} is not a folder")
        if not (self.dir / "case.toml").is_file():
            raise ValueError(f"dir: {self.dir} has no case.toml (is it a run folder?)")

    def __repr__(self) -> str:
        s = self._summary_or_none()
        what = f"{s.get('regime')}, state {s.get('state_hash')}" if s else "not finished"
        return f"<granbub.Run {str(self.dir)!r}: {what}>"

    def _summary_or_none(self) -> Optional[Dict[str, Any]]:
        try:
            return self.summary
        except ValueError:
            return None

    @property
    def summary(self) -> Dict[str, Any]:
        """summary.json as a dict (every key the running granbub wrote)."""
        p = self.dir / "summary.json"
        try:
            return json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ValueError(
                f"{p}: no summary (the run did not finish; `granbub.resume` it)"
            ) from None
        except json.JSONDecodeError as e:
            raise ValueError(f"{p}: not valid JSON: {e}") from None

    @property
    def case(self):
        """The run's resolved case."""
        from ._casefile import Case

        return Case.load(self.dir / "case.toml")

    @property
    def clusters(self) -> Any:
        """cluster.csv (the cluster metrics per frame): a pandas DataFrame when pandas is
        installed, else a dict of numpy arrays, with the columns of the file's header."""
        return read_csv(self.dir / "cluster.csv")

    @property
    def gas_profile(self) -> Any:
        """gas_profile.csv: U* along the horizontal line through the cluster centre (Fig. 2d)."""
        return read_csv(self.dir / "gas_profile.csv")

    @property
    def gas_map(self) -> Any:
        """gas_map.csv: the superficial gas velocity eps u/U per cell (Fig. 2a-b)."""
        return read_csv(self.dir / "gas_map.csv")

    def _series(self, part: int) -> List[Tuple[float, Path]]:
        pvd = self.dir / "vtk" / "series.pvd"
        if not pvd.is_file():
            return []
        return sorted((t, f) for t, pt, f in read_pvd(pvd) if pt == part)

    @property
    def times(self) -> np.ndarray:
        """Times [s] of the VTK particle frames."""
        return np.array([t for t, _ in self._series(0)], dtype=np.float64)

    def frames(self) -> Iterator[Frame]:
        """The particle frames of the VTK series, in time order."""
        for t, f in self._series(0):
            v = read_vtk(f)
            pd = v["point_data"]
            yield Frame(
                time=t,
                position=v["points"],
                radius=pd.get("radius"),
                phase=pd.get("phase"),
                velocity=pd.get("velocity"),
                arrays=pd,
                file=f,
            )

    def gas(self, t: Optional[float] = None) -> GasFrame:
        """The gas fields of the frame nearest to time ``t`` [s] (default: the last frame)."""
        series = self._series(1)
        if not series:
            raise ValueError(f"{self.dir}: no gas frames (gas.enabled = false, or no frame yet)")
        if t is None:
            tt, f = series[-1]
        else:
            tt, f = min(series, key=lambda e: abs(e[0] - float(t)))
        v = read_vtk(f)
        ext = [int(x) for x in v["attrs"]["WholeExtent"].split()]
        n = (ext[1] - ext[0], ext[3] - ext[2], ext[5] - ext[4])
        origin = np.array([float(x) for x in v["attrs"]["Origin"].split()])
        spacing = np.array([float(x) for x in v["attrs"]["Spacing"].split()])
        fields = {}
        for name, a in v["cell_data"].items():
            shape = (n[2], n[1], n[0]) + (() if a.ndim == 1 else (a.shape[1],))
            fields[name] = a.reshape(shape)
        x, y, z = (origin[i] + spacing[i] * (np.arange(n[i]) + 0.5) for i in range(3))
        return GasFrame(tt, origin, spacing, n, x, y, z, fields, f)

    def strips(self) -> List[Strip]:
        """The strip snapshots (strip/strip_NNN.bin) in time order."""
        out = []
        for f in sorted((self.dir / "strip").glob("strip_*.bin")):
            t, x, y, r, ph = _native.read_strip(str(f))
            out.append(
                Strip(
                    t,
                    np.frombuffer(x, "<f8").copy(),
                    np.frombuffer(y, "<f8").copy(),
                    np.frombuffer(r, "<f8").copy(),
                    np.frombuffer(ph, "u1").copy(),
                )
            )
        return sorted(out, key=lambda s: s.time)

    @property
    def checkpoints(self) -> List[Path]:
        """The checkpoint files (checkpoints/)."""
        d = self.dir / "checkpoints"
        return sorted(d.glob("*.ckpt")) if d.is_dir() else []


def open_run(dir: PathLike) -> Run:
    """A run folder written by ``granbub run`` or :func:`granbub.run`."""
    return Run(dir)


class Sweep:
    """A sweep folder (``granbub sweep plan S --out DIR``)."""

    def __init__(self, dir: PathLike):
        self.dir = Path(dir)
        if not (self.dir / "manifest.json").is_file():
            raise ValueError(f"dir: {self.dir} has no manifest.json (is it a sweep folder?)")

    def __repr__(self) -> str:
        return f"<granbub.Sweep {str(self.dir)!r}: {len(self.manifest.get('points', []))} points>"

    @property
    def manifest(self) -> Dict[str, Any]:
        """manifest.json as a dict."""
        return json.loads((self.dir / "manifest.json").read_text(encoding="utf-8"))

    def collect(self) -> Path:
        """Collects the sweep as ``granbub sweep collect``: writes results.csv and the maps."""
        return Path(_native.collect_sweep(str(self.dir)))

    @property
    def results(self) -> Any:
        """results.csv as a DataFrame (dict of numpy arrays without pandas); collected first
        when the folder has none yet."""
        p = self.dir / "results.csv"
        if not p.is_file():
            p = self.collect()
        return read_csv(p)

    def run(self, name: str) -> Run:
        """The run folder of one point (by its name in the manifest)."""
        return Run(self.dir / "points" / name)


def open_sweep(dir: PathLike) -> Sweep:
    """A sweep folder (planned with ``granbub sweep plan``)."""
    return Sweep(dir)
