#!/usr/bin/env python3
"""Where a policy's final distance comes from: tdm-eval --trace files binned by one column.

Each episode of each trace (one mode; the last step is its final distance) falls in the bin of
its value of COLUMN at that step (e.g. goal_3, the pusher's puck goal y). Per bin: the share of
episodes, their mean final distance, that bin's share of the overall mean (the shares sum to
it), and the episodes ending farther than --fail; then each trace's mean per bin. Standard
library only, so it runs beside any build.
  deploy/tools/trace_bins.py --column goal_3 --edges=-1,-0.4,0.2,0.6,1 [--fail 0.5] [--mode M] TRACE...
docs/learning_health.md §7 made its pusher table with this tool.
"""
import argparse
import csv
import sys


def final_rows(path, mode):
    """The last row of each episode of `mode` (the trace's first mode when None)."""
    last = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if mode is None:
                mode = row["mode"]
            if row["mode"] == mode:
                last[int(row["episode"])] = row
    return mode, [last[e] for e in sorted(last)]


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--column", required=True, help="the trace column to bin by (goal_i, reached_i, ...)")
    p.add_argument("--edges", required=True, help="ascending bin edges; a value outside them is counted apart")
    p.add_argument("--fail", type=float, default=0.5, help="a final distance above this counts as a failure")
    p.add_argument("--mode", default=None, help="the plan mode to read (default: each trace's first)")
    p.add_argument("traces", nargs="+")
    args = p.parse_args(argv)
    try:
        edges = [float(x) for x in args.edges.split(",")]
    except ValueError:
        p.error(f"--edges: {args.edges!r} (expected comma-separated numbers)")
    if len(edges) < 2 or any(b <= a for a, b in zip(edges, edges[1:])):
        p.error(f"--edges: {args.edges!r} (expected at least two, strictly ascending)")
    nbins = len(edges) - 1

    def bin_of(v):  # 0..nbins-1, or nbins outside the edges
        for i in range(nbins):
            if edges[i] <= v < edges[i + 1] or (i == nbins - 1 and v == edges[-1]):
                return i
        return nbins

    per_trace = []
    everything = []  # (bin, final distance)
    for path in args.traces:
        mode, rows = final_rows(path, args.mode)
        if not rows:
            p.error(f"{path}: no episodes of mode {mode!r}")
        if args.column not in rows[0]:
            p.error(f"{path}: no column {args.column!r} (has {', '.join(rows[0].keys())})")
        finals = [(bin_of(float(r[args.column])), float(r["distance"])) for r in rows]
        per_trace.append((path, mode, finals))
        everything += finals

    n = len(everything)
    mean = sum(d for _, d in everything) / n
    print(f"{len(args.traces)} trace(s), {n} episodes, mean final distance {mean:.3f}, binned by {args.column}")
    print("| bin | share of episodes | mean final distance | share of the overall mean | ending > %g |" % args.fail)
    print("| --- | --- | --- | --- | --- |")
    labels = [f"[{edges[i]:g}, {edges[i + 1]:g}{']' if i == nbins - 1 else ')'}" for i in range(nbins)] + ["outside"]
    for i, label in enumerate(labels):
        ds = [d for b, d in everything if b == i]
        if not ds:
            continue
        print(f"| {label} | {len(ds) / n:.2f} | {sum(ds) / len(ds):.3f} | {sum(ds) / n:.3f} | "
              f"{sum(d > args.fail for d in ds)} of {len(ds)} |")
    print()
    print("| trace | mean | " + " | ".join(labels[:nbins]) + " |")
    print("| --- | --- | " + " | ".join("---" for _ in range(nbins)) + " |")
    for path, mode, finals in per_trace:
        cells = []
        for i in range(nbins):
            ds = [d for b, d in finals if b == i]
            cells.append(f"{sum(ds) / len(ds):.3f}" if ds else "-")
        print(f"| {path} ({mode}) | {sum(d for _, d in finals) / len(finals):.3f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
