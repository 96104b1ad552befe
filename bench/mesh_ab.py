#!/usr/bin/env python3
"""Compares mesh_bench binaries on one simulated scan, interleaved.

    python3 bench/mesh_ab.py --points 31000 --threads 2 --rounds 4 --repeat 5 OLD_BIN NEW_BIN

Each round runs every binary once, in turn, as
`BIN --one POINTS --threads T --repeat R` (a fresh process: its first row is
a cold run, the R rows after it warm ones), so a slow spell on a shared
machine hits every binary alike. Prints, per binary, the median of the warm
rows per stage with the range of the totals, the median first (cold) run,
the peak bytes per point and the mesh fingerprint. A binary that does not
know --repeat (built before it existed) is run without it and its cold rows
stand for warm ones.

With --yardstick TRIANGULATE_BENCH, each round also times CGAL's stock
Delaunay triangulation on the same scan (`triangulate_bench --stock`) and
each binary's total is given as a multiple of it, and scaled to the
issue's machine, where that stock piece took 0.37 s at 500k points: a slow
host slows both alike, so the multiple is what to compare across sessions.
"""
import argparse
import statistics
import subprocess

COLUMNS = ("triangulate", "shadow", "decimate", "statistics", "total", "peak B/pt")
ISSUE_STOCK_500K_S = 0.37  # CGAL Delaunay at 500k points on the issue's machine


def run(binary, points, threads, repeat):
    base = [binary, "--one", str(points), "--threads", str(threads)]
    out = subprocess.run(base + ["--repeat", str(repeat)], capture_output=True, text=True)
    if out.returncode == 2:  # usage: no --repeat in this build
        out = subprocess.run(base, capture_output=True, text=True)
    cold, warm, fingerprint = [], [], None
    for line in out.stdout.splitlines():
        if line.startswith("| one ") or line.startswith("| again "):
            cells = [c.strip() for c in line.split("|")[1:-1]]
            row = [float(cells[i]) for i in (2, 3, 4, 5, 6, 9)]
            (cold if cells[0] == "one" else warm).append(row)
        elif "fingerprint" in line:
            fingerprint = line.split()[-1]
    if not cold:
        raise SystemExit(f"{binary}: no stage row in its output:\n{out.stdout}{out.stderr}")
    return cold, warm, fingerprint


def stock(binary, points, repeat):
    out = subprocess.run([binary, "--one", str(points), "--stock", "--repeat", str(repeat)],
                         capture_output=True, text=True)
    runs = [float(line.split()[3]) for line in out.stdout.splitlines() if line.startswith("stock run ")]
    if out.returncode != 0 or not runs:
        raise SystemExit(f"{binary}: no stock run in its output:\n{out.stdout}{out.stderr}")
    return runs[1:] or runs  # the first run is cold, as the binaries' are


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=31000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--yardstick", metavar="TRIANGULATE_BENCH")
    parser.add_argument("binaries", nargs="+")
    args = parser.parse_args()
    cold = {b: [] for b in args.binaries}
    warm = {b: [] for b in args.binaries}
    prints = {}
    yard = []
    for _ in range(args.rounds):
        if args.yardstick:
            yard += stock(args.yardstick, args.points, args.repeat)
        for b in args.binaries:
            c, w, fp = run(b, args.points, args.threads, args.repeat)
            cold[b] += c
            warm[b] += w
            prints[b] = fp
    for b in args.binaries:
        rows = warm[b] or cold[b]
        med = [statistics.median(r[i] for r in rows) for i in range(len(COLUMNS))]
        totals = [r[4] for r in rows]
        first = statistics.median(r[4] for r in cold[b])
        stages = " / ".join(f"{v:.1f}" for v in med[:5])
        print(f"{b}: {args.points} points, {args.threads} threads; warm median ms "
              f"(triangulate / shadow / decimate / statistics / total) {stages}, total {min(totals):.1f}-"
              f"{max(totals):.1f} over {len(rows)} runs; first run {first:.1f}; peak {med[5]:.0f} B/pt; "
              f"fingerprint {prints[b]}")
        if yard:
            ratio = med[4] / statistics.median(yard)
            scaled = f"; at the issue's {ISSUE_STOCK_500K_S} s, {ratio * ISSUE_STOCK_500K_S:.2f} s" \
                if args.points == 500000 else ""
            print(f"  total = {ratio:.2f} x stock CGAL Delaunay of the same sites{scaled}")
    if yard:
        print(f"stock CGAL Delaunay: warm median {statistics.median(yard):.1f} ms, "
              f"{min(yard):.1f}-{max(yard):.1f} over {len(yard)} runs")


if __name__ == "__main__":
    main()
