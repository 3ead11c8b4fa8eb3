#!/usr/bin/env python3
"""How far a policy is from its goal at each tau it was given: tdm-eval --trace files grouped by tau.

The evaluation's tau counts down to 0 and starts again (docs/reference.md §1.6), and the final
distance is taken at the last step. A policy that holds its goal is as close at every tau; one
that only arrives when tau reaches 0 is close at tau = 0 and far elsewhere, and its final
distance then measures a moment, not a state it keeps. Per tau, over every step from --from-step
on: the steps' count and mean distance over all traces, then each trace's mean. Standard library
only, so it runs beside any build.
  deploy/tools/trace_tau.py [--from-step 22] [--mode M] TRACE...
docs/learning_health.md §9 made its cheetah table with this tool.
"""
import argparse
import csv
import sys


def distances_by_tau(path, mode, from_step):
    """({tau: [distance, ...]} over the steps >= from_step of `mode` (the trace's first when None), mode)."""
    by_tau = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if mode is None:
                mode = row["mode"]
            if row["mode"] != mode or int(row["step"]) < from_step:
                continue
            by_tau.setdefault(int(row["tau"]), []).append(float(row["distance"]))
    return by_tau, mode


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--from-step", type=int, default=0, help="skip each episode's steps before this one")
    p.add_argument("--mode", default=None, help="the plan mode to read (default: each trace's first)")
    p.add_argument("traces", nargs="+")
    args = p.parse_args(argv)
    if args.from_step < 0:
        p.error(f"--from-step: {args.from_step} (expected >= 0)")

    per_trace = []
    everything = {}
    for path in args.traces:
        try:
            by_tau, mode = distances_by_tau(path, args.mode, args.from_step)
        except (KeyError, ValueError) as e:
            p.error(f"{path}: not a tdm-eval trace ({e})")
        if not by_tau:
            p.error(f"{path}: no steps of mode {mode!r} from step {args.from_step}")
        per_trace.append((path, mode, by_tau))
        for tau, ds in by_tau.items():
            everything.setdefault(tau, []).extend(ds)

    taus = sorted(everything)
    n = sum(len(ds) for ds in everything.values())
    print(f"{len(args.traces)} trace(s), {n} steps from step {args.from_step}, "
          f"mean distance {sum(sum(ds) for ds in everything.values()) / n:.3f}, grouped by tau")
    print("| tau | steps | mean distance | " + " | ".join(f"{path} ({mode})" for path, mode, _ in per_trace) + " |")
    print("| --- | --- | --- | " + " | ".join("---" for _ in per_trace) + " |")
    for tau in taus:
        ds = everything[tau]
        cells = [f"{sum(t[tau]) / len(t[tau]):.3f}" if tau in t else "-" for _, _, t in per_trace]
        print(f"| {tau} | {len(ds)} | {sum(ds) / len(ds):.3f} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
