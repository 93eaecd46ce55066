"""The walls of a run folder read back by VTK's own reader (the `vtk` package from PyPI).

A tiny drop (`grainfall run`, about 4 s) writes `vtk/walls.pvd` beside `vtk/particles.pvd`;
every walls snapshot must open in vtkXMLPolyDataReader as one polygon per active wall, lying in
the container the spheres are in. Needs the `grainfall` binary (`cargo build --release`, or
GRAINFALL_BIN) and the `vtk` package; skipped with a message without either.
"""

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

vtk = pytest.importorskip("vtk", reason="the vtk package is not installed (pip install vtk)")
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TINY = Path(__file__).parent / "data" / "tiny.toml"


def grainfall_binary():
    for candidate in (
        os.environ.get("GRAINFALL_BIN"),
        ROOT / "target" / "release" / "grainfall",
        shutil.which("grainfall"),
    ):
        if candidate and Path(candidate).is_file():
            return str(candidate)
    pytest.skip("no grainfall binary (cargo build --release, or set GRAINFALL_BIN)")


def read_vtp(path):
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    assert reader.GetErrorCode() == 0, f"{path}: VTK error {reader.GetErrorCode()}"
    return reader.GetOutput()


def pvd_files(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_walls_series_opens_in_vtk_as_the_container(tmp_path):
    out = tmp_path / "run"
    done = subprocess.run(
        [grainfall_binary(), "run", str(TINY), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    vtk_dir = out / "vtk"
    walls = pvd_files(vtk_dir / "walls.pvd")
    particles = pvd_files(vtk_dir / "particles.pvd")
    # one walls snapshot per spheres snapshot, at the same times
    assert [t for t, _ in walls] == [t for t, _ in particles]
    assert len(walls) >= 2
    for (_, wall_file), (_, sphere_file) in zip(walls, particles):
        w = read_vtp(vtk_dir / wall_file)
        s = read_vtp(vtk_dir / sphere_file)
        assert s.GetNumberOfPoints() == 70
        cells = w.GetCellData()
        n = w.GetNumberOfCells()
        names = cells.GetAbstractArray("name")
        names = [names.GetValue(k) for k in range(names.GetNumberOfValues())]
        # the drop's prism: four side walls and the floor (the top wall and the support are
        # switched off), each a quadrilateral
        assert sorted(names) == ["floor", "x+", "x-", "y+", "y-"], names
        assert n == 5 and w.GetNumberOfPoints() == 20
        for k in range(n):
            assert w.GetCell(k).GetNumberOfPoints() == 4
        normals = vtk_to_numpy(cells.GetArray("normal"))
        assert normals.shape == (5, 3)
        assert vtk_to_numpy(cells.GetArray("force")).shape == (5, 3)
        assert vtk_to_numpy(cells.GetArray("wall")).shape == (5,)
        # each polygon lies in its plane: x- at x = 0, x+ at x = 40 mm, floor at z = 0 ...
        pts = vtk_to_numpy(w.GetPoints().GetData())
        for k, name in enumerate(names):
            ids = w.GetCell(k).GetPointIds()
            corners = pts[[ids.GetId(c) for c in range(ids.GetNumberOfIds())]]
            axis = {"x": 0, "y": 1, "floor": 2}[name.rstrip("+-")]
            at = 0.04 if name.endswith("+") else 0.0
            assert abs(corners[:, axis] - at).max() < 1e-12, (name, corners)
        # ... and the spheres are inside the box the walls make
        x0, x1, y0, y1, z0, z1 = w.GetBounds()
        centres = vtk_to_numpy(s.GetPoints().GetData())
        assert (x0, y0, z0) == (0.0, 0.0, 0.0)
        assert abs(x1 - 0.04) < 1e-12 and abs(y1 - 0.04) < 1e-12
        assert centres[:, 0].min() > x0 and centres[:, 0].max() < x1
        assert centres[:, 2].min() > z0 and centres[:, 2].max() < z1
        t_walls = w.GetFieldData().GetArray("TimeValue").GetValue(0)
        t_spheres = s.GetFieldData().GetArray("TimeValue").GetValue(0)
        assert t_walls == t_spheres
