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

With --prove-last, the last binary runs with --prove (both directions of
the bound, issue 18's gate): each round is then a pair, and the median of
the rounds' ratios (last binary's warm median total over the first's) is
printed.

With --yardstick, each binary also times CGAL's stock Delaunay
triangulation of the same sites right after each of its runs
(`mesh_bench --yardstick`), and its warm totals are given as a median
multiple of that, and scaled to the issue's machine, where that stock piece
took 0.37 s at 500k points: a pair run seconds apart sees the same host, so
the multiple is what to compare across sessions and hosts.
"""
import argparse
import statistics
import subprocess

COLUMNS = ("triangulate", "shadow", "decimate", "statistics", "total", "peak B/pt")
ISSUE_STOCK_500K_S = 0.37  # CGAL Delaunay at 500k points on the issue's machine


def run(binary, points, threads, repeat, yardstick, extra_args=()):
    base = [binary, "--one", str(points), "--threads", str(threads), *extra_args]
    out = None
    for extra in ([["--repeat", str(repeat), "--yardstick"]] if yardstick else []) + [["--repeat", str(repeat)], []]:
        out = subprocess.run(base + extra, capture_output=True, text=True)
        if out.returncode != 2:  # 2: usage, an option this build does not know
            break
    cold, warm, multiples, fingerprint = [], [], [], None
    for line in out.stdout.splitlines():
        if line.startswith("| one ") or line.startswith("| again "):
            cells = [c.strip() for c in line.split("|")[1:-1]]
            row = [float(cells[i]) for i in (2, 3, 4, 5, 6, 9)]
            (cold if cells[0] == "one" else warm).append(row)
        elif line.startswith("stock_delaunay_ms ") and warm:  # the pair of a warm run
            multiples.append(float(line.split()[3]))
        elif "fingerprint" in line:
            fingerprint = line.split()[-1]
    if not cold:
        raise SystemExit(f"{binary}: no stage row in its output:\n{out.stdout}{out.stderr}")
    return cold, warm, multiples, fingerprint


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=31000)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--yardstick", action="store_true")
    parser.add_argument("--prove-last", action="store_true",
                        help="run the last binary with --prove and print the pairs' ratio")
    parser.add_argument("binaries", nargs="+")
    args = parser.parse_args()
    cold = {b: [] for b in args.binaries}
    warm = {b: [] for b in args.binaries}
    multiples = {b: [] for b in args.binaries}
    prints = {}
    pair_ratios = []
    for _ in range(args.rounds):
        round_totals = []
        for k, b in enumerate(args.binaries):
            last = k == len(args.binaries) - 1
            extra = ("--prove",) if args.prove_last and last else ()
            c, w, m, fp = run(b, args.points, args.threads, args.repeat, args.yardstick, extra)
            cold[b] += c
            warm[b] += w
            multiples[b] += m
            prints[b] = fp
            round_totals.append(statistics.median(r[4] for r in (w or c)))
        pair_ratios.append(round_totals[-1] / round_totals[0])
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
        if multiples[b]:
            m = statistics.median(multiples[b])
            scaled = f"; at the issue's {ISSUE_STOCK_500K_S} s, {m * ISSUE_STOCK_500K_S:.2f} s" \
                if args.points == 500000 else ""
            print(f"  warm total = median {m:.2f} x the stock CGAL Delaunay run after it "
                  f"({min(multiples[b]):.2f}-{max(multiples[b]):.2f} over {len(multiples[b])}){scaled}")
    if args.prove_last and len(args.binaries) > 1:
        print(f"last (with --prove) / first, warm median totals, per round: median "
              f"{statistics.median(pair_ratios):.2f} ({min(pair_ratios):.2f}-{max(pair_ratios):.2f} "
              f"over {len(pair_ratios)} pairs)")


if __name__ == "__main__":
    main()
