#!/usr/bin/env python3
# Summarises bench/run_plan_modes_eval.sh output as a markdown table: per mode and lambda,
# the final distance of each run, the mean and std over runs, and the mean plan time.
import re, sys, statistics as st
rows = {}
order = []
seed = lam = None
for line in open(sys.argv[1]):
    m = re.match(r"== (?:5k )?seed (\S+) lambda (\S+)", line)
    if m:
        seed, lam = m.group(1), m.group(2); continue
    m = re.match(r"mode=(\S+) episodes=\d+ final_distance mean=(\S+) std=\S+ plan_ms mean=(\S+)", line)
    if m:
        key = (m.group(1), lam if m.group(1) != "direct" else "-")
        if key not in rows: rows[key] = []; order.append(key)
        rows[key].append((seed, float(m.group(2)), float(m.group(3))))
for key in order:
    v = rows[key]
    d = [x[1] for x in v]; ms = [x[2] for x in v]
    print(f"| {key[0]} | {key[1]} | " + " | ".join(f"{x:.3f}" for x in d) + f" | **{st.mean(d):.3f} ± {st.pstdev(d):.3f}** | {st.mean(ms):.0f} |")
