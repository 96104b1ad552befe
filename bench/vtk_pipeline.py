#!/usr/bin/python3
"""The source work's pipeline as VTK does it, for mesh_bench's side-by-side.

Per scan: crop as ours does, vtkDelaunay2D in (azimuth, elevation), the same
three shadow filters as meshing/pipeline/src/shadow.cpp (numpy, same definitions and
thresholds, passed on the command line), then vtkDecimatePro with an absolute
error. Reads and writes the raw files mesh_bench uses:
  uint32 vertex count, uint32 triangle count, float32 xyz..., uint32 abc...
Writes, per scan i and target t (percent): scan_i_t.full (the mesh after the
shadow filter), scan_i_t.final (decimated), scan_i_t.seconds (Delaunay +
filter + decimation wall time). mesh_bench measures the errors itself.

Runs with Debian's python3-vtk9 (/usr/bin/python3).
"""
import argparse
import os
import struct
import time

import numpy as np
import vtk
from vtk.util import numpy_support


def read_points(path):
    with open(path, "rb") as f:
        n, _ = struct.unpack("<II", f.read(8))
        return np.frombuffer(f.read(12 * n), dtype="<f4").reshape(n, 3).astype(np.float64)


def write_mesh(path, points, triangles):
    with open(path, "wb") as f:
        f.write(struct.pack("<II", len(points), len(triangles)))
        f.write(np.ascontiguousarray(points, dtype="<f4").tobytes())
        f.write(np.ascontiguousarray(triangles, dtype="<u4").tobytes())


def angular(p):
    az = np.arctan2(p[:, 1], p[:, 0])
    el = np.arctan2(p[:, 2], np.hypot(p[:, 0], p[:, 1]))
    return az, el


def shadow_keep(p, tri, max_range_jump, max_incidence_deg, max_edge_factor):
    """Mask of triangles the three filters keep, as meshing/pipeline/src/shadow.cpp
    computes them: angles from chords between unit directions."""
    r = np.linalg.norm(p, axis=1)
    d = p / np.where(r > 0, r, 1.0)[:, None]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]

    def chord(i, j):
        return np.linalg.norm(d[i] - d[j], axis=1)

    e = np.stack([chord(a, b), chord(b, c), chord(c, a)], axis=1)
    # Typical spacing: median over vertices of the shortest incident edge.
    shortest = np.full(len(p), np.inf)
    for k, (i, j) in enumerate([(a, b), (b, c), (c, a)]):
        np.minimum.at(shortest, i, e[:, k])
        np.minimum.at(shortest, j, e[:, k])
    finite = shortest[np.isfinite(shortest)]
    spacing = 2 * np.arcsin(np.minimum(1.0, np.median(finite) / 2)) if len(finite) else 0.0
    theta = 2 * np.arcsin(np.minimum(1.0, e.max(axis=1) / 2))
    rt = np.stack([r[a], r[b], r[c]], axis=1)
    rmin, rmax = rt.min(axis=1), rt.max(axis=1)
    jump = rmax - rmin > max_range_jump * rmin * theta
    n = np.cross(p[b] - p[a], p[c] - p[a])
    centroid = (p[a] + p[b] + p[c]) / 3.0
    scale = np.linalg.norm(n, axis=1) * np.linalg.norm(centroid, axis=1)
    grazing = ~(scale > 0) | (np.abs(np.sum(n * centroid, axis=1)) < np.cos(np.radians(max_incidence_deg)) * scale)
    large = theta > max_edge_factor * spacing if spacing > 0 else np.zeros(len(tri), bool)
    return ~(jump | grazing | large)


def polydata(points, triangles):
    pd = vtk.vtkPolyData()
    pts = vtk.vtkPoints()
    pts.SetData(numpy_support.numpy_to_vtk(np.ascontiguousarray(points), deep=True))
    pd.SetPoints(pts)
    cells = np.hstack([np.full((len(triangles), 1), 3, dtype=np.int64), triangles.astype(np.int64)]).ravel()
    ca = vtk.vtkCellArray()
    ca.SetCells(len(triangles), numpy_support.numpy_to_vtkIdTypeArray(cells, deep=True))
    pd.SetPolys(ca)
    return pd


def triangles_of(pd):
    polys = numpy_support.vtk_to_numpy(pd.GetPolys().GetData()).reshape(-1, 4)
    return polys[:, 1:].astype(np.uint32)


def run(points, target, args):
    t0 = time.perf_counter()
    r = np.linalg.norm(points, axis=1)
    ok = np.isfinite(points).all(axis=1) & (r > 1e-3) & (r <= args.max_range_m)
    p = points[ok]
    az, el = angular(p)
    flat = np.stack([az, el, np.zeros_like(az)], axis=1)
    d2 = vtk.vtkDelaunay2D()
    d2.SetInputData(polydata(flat, np.zeros((0, 3), dtype=np.uint32)))
    d2.Update()
    tri = triangles_of(d2.GetOutput())
    keep = shadow_keep(p, tri, args.max_range_jump, args.max_incidence_deg, args.max_edge_factor)
    tri = tri[keep]
    full = polydata(p, tri)
    dec = vtk.vtkDecimatePro()
    dec.SetInputData(full)
    dec.SetTargetReduction(target)
    dec.PreserveTopologyOn()
    dec.SplittingOff()
    dec.BoundaryVertexDeletionOn()
    dec.SetErrorIsAbsolute(1)
    dec.SetAbsoluteError(args.max_error_m)
    dec.Update()
    seconds = time.perf_counter() - t0
    out = dec.GetOutput()
    out_points = numpy_support.vtk_to_numpy(out.GetPoints().GetData()) if out.GetNumberOfPoints() else np.zeros((0, 3))
    return p, tri, out_points, triangles_of(out) if out.GetNumberOfPolys() else np.zeros((0, 3), np.uint32), seconds


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dir", required=True)
    ap.add_argument("--scans", type=int, required=True)
    ap.add_argument("--targets", required=True)
    ap.add_argument("--max-error-m", type=float, default=0.015)
    ap.add_argument("--max-range-m", type=float, default=50.0)
    ap.add_argument("--max-range-jump", type=float, required=True)
    ap.add_argument("--max-incidence-deg", type=float, required=True)
    ap.add_argument("--max-edge-factor", type=float, required=True)
    args = ap.parse_args()
    targets = [float(t) for t in args.targets.split(",")]
    for i in range(args.scans):
        path = os.path.join(args.dir, "scan_%d.points" % i)
        if not os.path.exists(path):
            continue
        points = read_points(path)
        for t in targets:
            p, tri, out_p, out_tri, seconds = run(points, t, args)
            stem = os.path.join(args.dir, "scan_%d_%d" % (i, int(round(t * 100))))
            write_mesh(stem + ".full", p, tri)
            write_mesh(stem + ".final", out_p, out_tri)
            with open(stem + ".seconds", "w") as f:
                f.write("%.6f\n" % seconds)


if __name__ == "__main__":
    main()
