#!/usr/bin/env python3
"""Read a grainbox run's VTK snapshot series with VTK's own reader and check it.

usage: check_vtk.py RUN_DIR

Reads RUN_DIR/snapshots/particles.pvd and contacts.pvd and every .vtp they list with the `vtk`
Python package (Debian: python3-vtk9), and checks them against the run's own CSV files:
- the collections list one dataset per tracks.csv frame, with time values (εs) increasing and
  equal to the frames' deviatoric_strain;
- each particle file has one cell per particle of the frame (a vertex cell per disk, a polygon
  per polygon), the ids of the frame, one point per disk and per polygon vertex, every polygon
  counter-clockwise with `sides` vertices and its area centroid at the particle centre of tracks.csv, and the cell arrays
  id, size_class, sides, radius, rotation_deg, angle_deg, velocity (3 components), spin;
  rotation_deg is the tracks.csv rotation in degrees;
- each contact file has one line per contacts.csv row of the frame and the normal_force
  array equal to its fn column;
- final_state.vtp and analysis_band.vtp (when present) are readable, the band file with a 0/1
  `band` array.
Prints one line per file checked and a closing "N passed, N failed" line; exits 1 on a failure.
"""
import csv
import math
import sys
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

try:
    import vtk
except ImportError:
    sys.exit("check_vtk.py needs the vtk Python package (apt-get install -y python3-vtk9)")

CELL_ARRAYS = {
    "id": 1, "size_class": 1, "sides": 1, "radius": 1,
    "rotation_deg": 1, "angle_deg": 1, "velocity": 3, "spin": 1,
}


def vtk_to_list(a):
    """The values of a VTK array (the first component of each tuple)."""
    return [a.GetComponent(i, 0) for i in range(a.GetNumberOfTuples())]


class Failure(Exception):
    pass


def expect(cond, msg):
    if not cond:
        raise Failure(msg)


def read_vtp(path):
    expect(path.is_file(), f"{path} is missing")
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    expect(r.GetErrorCode() == 0, f"{path}: the VTK reader reports error {r.GetErrorCode()}")
    pd = r.GetOutput()
    expect(pd is not None and pd.GetNumberOfPoints() > 0, f"{path}: no points")
    return pd


def collection(path):
    expect(path.is_file(), f"{path} is missing")
    root = ET.parse(path).getroot()
    expect(root.get("type") == "Collection", f"{path}: not a VTK collection")
    sets = root.findall("./Collection/DataSet")
    times = [float(d.get("timestep")) for d in sets]
    expect(all(b > a for a, b in zip(times, times[1:])), f"{path}: time values not increasing")
    return [(t, path.parent / d.get("file")) for t, d in zip(times, sets)]


def tracks_frames(run):
    frames = defaultdict(dict)
    strain = {}
    with open(run / "tracks.csv", newline="") as f:
        for row in csv.DictReader(f):
            k = int(row["frame"])
            strain[k] = float(row["deviatoric_strain"])
            frames[k][int(row["id"])] = row
    return [(k, strain[k], frames[k]) for k in sorted(frames)]


def contact_forces(run):
    fn = defaultdict(list)
    with open(run / "contacts.csv", newline="") as f:
        for row in csv.DictReader(f):
            fn[int(row["frame"])].append(float(row["fn"]))
    return fn


def arrays(pd, path):
    cd = pd.GetCellData()
    out = {}
    for name, comps in CELL_ARRAYS.items():
        a = cd.GetArray(name)
        expect(a is not None, f"{path}: no cell array {name}")
        expect(a.GetNumberOfComponents() == comps, f"{path}: {name} has {a.GetNumberOfComponents()} components")
        expect(a.GetNumberOfTuples() == pd.GetNumberOfCells(), f"{path}: {name} is not one value per cell")
        out[name] = vtk_to_list(a)
    if pd.GetNumberOfVerts() > 0:
        expect(pd.GetPointData().GetArray("radius") is not None, f"{path}: no point array radius")
    return out


def centroid(p):
    """The area centroid of a polygon (its one point for a disk)."""
    if len(p) == 1:
        return p[0][0], p[0][1]
    a = cx = cy = 0.0
    for (x0, y0, _), (x1, y1, _) in zip(p, p[1:] + p[:1]):
        w = x0 * y1 - x1 * y0
        a += w
        cx += (x0 + x1) * w
        cy += (y0 + y1) * w
    expect(a > 0, "a polygon is not counter-clockwise")
    return cx / (3 * a), cy / (3 * a)


def check_particles(path, rows):
    pd = read_vtp(path)
    n = len(rows)
    a = arrays(pd, path)
    expect(pd.GetNumberOfCells() == n, f"{path}: {pd.GetNumberOfCells()} cells for {n} particles")
    ids = [int(i) for i in a["id"]]
    expect(sorted(ids) == sorted(rows), f"{path}: the ids are not those of the tracks frame")
    sides = [int(s) for s in a["sides"]]
    want_points = sum(max(s, 1) for s in sides)
    expect(pd.GetNumberOfPoints() == want_points,
           f"{path}: {pd.GetNumberOfPoints()} points, {want_points} expected from `sides`")
    expect(pd.GetNumberOfVerts() == sides.count(0), f"{path}: vertex cells are not the disks")
    expect(pd.GetNumberOfPolys() == n - sides.count(0), f"{path}: polygon cells are not the polygons")
    ids_list = vtk.vtkIdList()
    worst = 0.0
    for c in range(n):
        pd.GetCellPoints(c, ids_list)
        k = ids_list.GetNumberOfIds()
        expect(k == max(sides[c], 1), f"{path}: cell {c} has {k} points for {sides[c]} sides")
        cx, cy = centroid([pd.GetPoint(ids_list.GetId(v)) for v in range(k)])
        row = rows[ids[c]]
        r = float(row["radius"])
        worst = max(worst, math.hypot(cx - float(row["x"]), cy - float(row["y"])) / r)
        rot = math.degrees(float(row["rotation"]))
        expect(abs(a["rotation_deg"][c] - rot) <= 1e-9 * max(1.0, abs(rot)),
               f"{path}: particle {ids[c]} rotation_deg {a['rotation_deg'][c]} vs tracks {rot}")
    expect(worst < 1e-6, f"{path}: an outline is off its tracks.csv centre by {worst:.2e} radii")
    return n, want_points


def check_contacts(path, forces):
    pd = read_vtp(path)
    expect(pd.GetNumberOfLines() == len(forces),
           f"{path}: {pd.GetNumberOfLines()} lines, contacts.csv has {len(forces)} contacts")
    a = pd.GetCellData().GetArray("normal_force")
    expect(a is not None and a.GetNumberOfTuples() == len(forces), f"{path}: no normal_force per line")
    got = sorted(vtk_to_list(a))
    want = sorted(forces)
    expect(all(abs(g - w) <= 1e-12 * max(1.0, abs(w)) for g, w in zip(got, want)),
           f"{path}: normal_force differs from contacts.csv")
    return len(forces)


def main(run):
    passed, failed = 0, 0

    def check(label, fn):
        nonlocal passed, failed
        try:
            print(f"ok   {label}: {fn()}")
            passed += 1
        except (Failure, ET.ParseError, OSError, ValueError, KeyError) as e:
            print(f"FAIL {label}: {e}")
            failed += 1

    snaps = run / "snapshots"
    frames = tracks_frames(run)
    forces = contact_forces(run)
    for name, per_frame in [("particles.pvd", check_particles), ("contacts.pvd", check_contacts)]:
        try:
            entries = collection(snaps / name)
            expect(len(entries) == len(frames),
                   f"{len(entries)} datasets for {len(frames)} tracks.csv frames")
            for (t, _), (_, es, _) in zip(entries, frames):
                expect(abs(t - es) <= 1e-12, f"time value {t} is not the frame's εs {es}")
            print(f"ok   {name}: {len(entries)} datasets, εs {entries[0][0]:.4g} … {entries[-1][0]:.4g}")
            passed += 1
        except (Failure, ET.ParseError, OSError, ValueError, IndexError) as e:
            print(f"FAIL {name}: {e}")
            failed += 1
            continue
        for (_, path), (k, _, rows) in zip(entries, frames):
            arg = rows if per_frame is check_particles else forces.get(k, [])
            check(path.name, lambda p=path, a=arg, f=per_frame: f(p, a))
    for extra in ["final_state.vtp", "final_state_contacts.vtp"]:
        if (snaps / extra).is_file():
            check(extra, lambda p=snaps / extra: f"{read_vtp(p).GetNumberOfCells()} cells")
    band = snaps / "analysis_band.vtp"
    if band.is_file():
        def band_ok():
            pd = read_vtp(band)
            b = pd.GetCellData().GetArray("band") or pd.GetPointData().GetArray("band")
            expect(b is not None, "no band array")
            vals = set(vtk_to_list(b))
            expect(vals <= {0, 1}, f"band values {vals}")
            return f"{int(sum(vtk_to_list(b)))} of {b.GetNumberOfTuples()} in the band"
        check("analysis_band.vtp", band_ok)
    print(f"check_vtk: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(Path(sys.argv[1])))
