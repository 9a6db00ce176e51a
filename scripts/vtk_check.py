"""Reads a run's ParaView output back with VTK and checks it against the run's own files.

    /usr/bin/python3 scripts/vtk_check.py OUTDIR

OUTDIR is a `dem-validate run --vtk S` output folder. Every file in OUTDIR/vtk
is read with VTK's own XML readers (vtkXMLUnstructuredGridReader,
vtkXMLPolyDataReader) and checked: the .pvd index names every frame file and
only existing ones, times rise; each particle frame holds the particles the
run still had at that time (summary.json's particles_at_start less the
discharges of discharge_events.csv up to then, by id), every array with its
components, ids unique, radius positive, unit orientations, layers in
-1..5, material indices naming a material, polyhedra as VTK_POLYHEDRON cells
within their bounding radius; walls present, and a wall with `removed_at`
(the gate) present before and absent after. Prints one line per check group
and exits 1 on the first failure.

With `--fields` output (OUTDIR/fields), every coarse-grained frame is read with
vtkXMLImageDataReader: the arrays with their components, a solid fraction in
[0, 1), and the density integrated over the grid (its sum times the cell
volume) equal to the mass the particles of that time carry, within 1 % (the
kernel's cut-off jump costs a few 1e-4, docs/OUTPUT.md).
"""
import csv
import json
import math
import os
import sys
import xml.etree.ElementTree as ET

import vtk
from vtk.util.numpy_support import vtk_to_numpy

ARRAYS = {
    "id": 1, "material": 1, "radius": 1, "velocity": 3, "angular_velocity": 3,
    "orientation": 4, "force": 3, "torque": 3, "contact_count": 1,
    "initial_layer": 1, "initial_position": 3,
}
VTK_VERTEX, VTK_POLYHEDRON = 1, 42


def fail(msg):
    print("vtk_check: FAIL: " + msg)
    sys.exit(1)


def strings(field, name):
    a = field.GetAbstractArray(name)
    if a is None:
        fail("field data lacks %s" % name)
    return [a.GetValue(i) for i in range(a.GetNumberOfValues())]


def read(reader_class, path):
    r = reader_class()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        fail("%s: VTK cannot read it (error %d)" % (path, r.GetErrorCode()))
    return r.GetOutput()


def main(out):
    folder = os.path.join(out, "vtk")
    summary = json.load(open(os.path.join(out, "summary.json")))
    with open(os.path.join(out, "discharge_events.csv")) as f:
        events = [(float(r["time_s"]), int(r["id"])) for r in csv.DictReader(f)]
    start = summary["particles_at_start"]

    entries = ET.parse(os.path.join(folder, "run.pvd")).getroot().find("Collection")
    parts = {"0": [], "1": []}
    for d in entries:
        parts[d.get("part")].append((float(d.get("timestep")), d.get("file")))
    frames, walls = parts["0"], parts["1"]
    if not frames or len(frames) != len(walls):
        fail("run.pvd: %d particle and %d wall entries" % (len(frames), len(walls)))
    times = [t for t, _ in frames]
    if any(b <= a for a, b in zip(times, times[1:])):
        fail("run.pvd: times do not rise: %s" % times)
    named = {f for _, f in frames} | {f for _, f in walls}
    on_disk = {f for f in os.listdir(folder) if f.endswith((".vtu", ".vtp"))}
    if named != on_disk:
        fail("run.pvd names %s, the folder holds %s" % (sorted(named ^ on_disk), sorted(on_disk)))
    print("index: %d frames from t = %g to %g s, %d files" % (len(frames), times[0], times[-1], len(on_disk)))

    # Every particle file.
    polyhedra_seen = 0
    for t, name in frames:
        g = read(vtk.vtkXMLUnstructuredGridReader, os.path.join(folder, name))
        n = g.GetNumberOfCells()
        gone = {i for (te, i) in events if te <= t + 1e-9}
        expected = set(range(start)) - gone
        time_value = vtk_to_numpy(g.GetFieldData().GetArray("TimeValue"))[0]
        if abs(time_value - t) > 1e-9 * max(1.0, t):
            fail("%s: TimeValue %g, the index says %g" % (name, time_value, t))
        types = vtk_to_numpy(g.GetCellTypesArray()) if n else []
        spheres_only = all(x == VTK_VERTEX for x in types) and g.GetNumberOfPoints() == n
        data = g.GetPointData() if spheres_only else g.GetCellData()
        for a, comps in ARRAYS.items():
            arr = data.GetArray(a)
            if arr is None:
                fail("%s: no array %s" % (name, a))
            if arr.GetNumberOfComponents() != comps or arr.GetNumberOfTuples() != n:
                fail("%s: %s has %d x %d values, want %d x %d" % (
                    name, a, arr.GetNumberOfTuples(), arr.GetNumberOfComponents(), n, comps))
        ids = list(vtk_to_numpy(data.GetArray("id"))) if n else []
        if len(set(ids)) != len(ids):
            fail("%s: ids repeat" % name)
        if set(int(i) for i in ids) != expected:
            fail("%s: %d particles at t = %g s, the run's discharge log leaves %d" % (name, n, t, len(expected)))
        if n == 0:
            continue
        radius = vtk_to_numpy(data.GetArray("radius"))
        if not (radius > 0).all():
            fail("%s: a radius is not positive" % name)
        q = vtk_to_numpy(data.GetArray("orientation"))
        if abs((q * q).sum(axis=1) - 1.0).max() > 1e-5:
            fail("%s: an orientation is not a unit quaternion" % name)
        layer = vtk_to_numpy(data.GetArray("initial_layer"))
        if layer.min() < -1 or layer.max() > 5:
            fail("%s: layers %d..%d" % (name, layer.min(), layer.max()))
        materials = strings(g.GetFieldData(), "material_names")
        m = vtk_to_numpy(data.GetArray("material"))
        if m.min() < 0 or m.max() >= len(materials):
            fail("%s: material index beyond %s" % (name, materials))
        if (vtk_to_numpy(data.GetArray("contact_count")) > 64).any():
            fail("%s: a contact count above 64" % name)
        for k in range(n):
            if types[k] == VTK_POLYHEDRON:
                polyhedra_seen += 1
                cell = g.GetCell(k)
                if cell.GetNumberOfFaces() < 4:
                    fail("%s: polyhedron %d has %d faces" % (name, ids[k], cell.GetNumberOfFaces()))
                pts = vtk_to_numpy(cell.GetPoints().GetData()).astype(float)
                centre = pts.mean(axis=0)
                reach = math.sqrt(((pts - centre) ** 2).sum(axis=1).max())
                if reach > 2.0 * radius[k] * (1 + 1e-5):
                    fail("%s: polyhedron %d reaches %g m, its bounding radius is %g m" % (name, ids[k], reach, radius[k]))
    last = read(vtk.vtkXMLUnstructuredGridReader, os.path.join(folder, frames[-1][1]))
    if last.GetNumberOfCells() != summary["particles_left"]:
        fail("the last frame has %d particles, summary.json %d" % (last.GetNumberOfCells(), summary["particles_left"]))
    print("particles: %d frames read, counts and ids as the discharge log, %d polyhedron cells" % (len(frames), polyhedra_seen))

    # Every wall file; the gate there before its removal only.
    gate_time = summary.get("gate_open_time_s")
    for t, name in walls:
        w = read(vtk.vtkXMLPolyDataReader, os.path.join(folder, name))
        names = strings(w.GetFieldData(), "wall_names")
        present = {names[i] for i in vtk_to_numpy(w.GetCellData().GetArray("wall"))} if w.GetNumberOfCells() else set()
        if "gate" in names and gate_time is not None:
            if t < gate_time - 1e-9 and "gate" not in present:
                fail("%s: no gate at t = %g s, before it opens at %g s" % (name, t, gate_time))
            if t >= gate_time - 1e-9 and "gate" in present:
                fail("%s: the gate is still there at t = %g s, after %g s" % (name, t, gate_time))
        if not present - {"gate"}:
            fail("%s: no wall at t = %g s" % (name, t))
    print("walls: %d entries, %d files, gate %s" % (
        len(walls), len({f for _, f in walls}), "present then gone" if gate_time is not None else "none"))
    fields(out, summary, events)
    print("vtk_check: OK")


FIELD_ARRAYS = {"solid_fraction": 1, "density": 1, "velocity": 3, "kinetic_stress": 9}


def fields(out, summary, events):
    folder = os.path.join(out, "fields")
    if not os.path.isdir(folder):
        return
    entries = ET.parse(os.path.join(folder, "fields.pvd")).getroot().find("Collection")
    frames = [(float(e.get("timestep")), e.get("file")) for e in entries]
    fill = summary["fill_mass_kg"]
    masses = []
    for t, name in frames:
        grid = read(vtk.vtkXMLImageDataReader, os.path.join(folder, name))
        data = grid.GetPointData()
        for a, comps in FIELD_ARRAYS.items():
            arr = data.GetArray(a)
            if arr is None or arr.GetNumberOfComponents() != comps:
                fail("%s: array %s missing or not of %d components" % (name, a, comps))
            if arr.GetNumberOfTuples() != grid.GetNumberOfPoints():
                fail("%s: %s has %d tuples for %d points" % (name, a, arr.GetNumberOfTuples(), grid.GetNumberOfPoints()))
        nu = vtk_to_numpy(data.GetArray("solid_fraction"))
        if nu.min() < 0 or nu.max() >= 1:
            fail("%s: solid fraction from %g to %g" % (name, nu.min(), nu.max()))
        h = grid.GetSpacing()
        mass = float(vtk_to_numpy(data.GetArray("density")).sum()) * h[0] * h[1] * h[2]
        gone = sum(m for (te, _), m in zip(events, masses_of(out)) if te <= t + 1e-12)
        want = fill - gone
        if abs(mass - want) > 0.01 * want:
            fail("%s: the density integrates to %g kg, the particles hold %g" % (name, mass, want))
        masses.append(mass)
    print("fields: %d frames, density integrates to the particles' mass (last %.4e kg)" % (len(frames), masses[-1]))


def masses_of(out):
    with open(os.path.join(out, "discharge_events.csv")) as f:
        return [float(r["mass_kg"]) for r in csv.DictReader(f)]


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python3 scripts/vtk_check.py OUTDIR")
    main(sys.argv[1])
