#!/usr/bin/env python3
"""Prints every node's stats of a live run, once a second per node.

    PYTHONPATH=build/python python3 python/examples/live_stats.py --key runs/logs/run.key \\
        [--url udpm://239.255.76.67:7667?ttl=0] [--seconds 10]
"""
import argparse
import time

import tdm

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--url", default="")
p.add_argument("--key", required=True, help="the run's run.key (launch.sh writes it in its logs folder)")
p.add_argument("--seconds", type=float, default=10.0)
args = p.parse_args()

bus = tdm.Bus(args.url, key=args.key, sender="live-stats")


def show(channel, data):
    s = tdm.lcmtypes.lcmt_node_stats.decode(data)
    print("%-10s %-9s env steps %8d  updates %8d (%6.0f/s)  replay %7d  final distance %.4f" %
          (s.sender, s.role, s.env_steps, s.updates, s.updates_per_s, s.replay_size, s.eval_final_distance))


bus.subscribe("TDM_STATS_.*", show)  # every node publishes on TDM_STATS_<node>
end = time.time() + args.seconds
while time.time() < end:
    bus.handle_timeout(200)
print("refused:", bus.drops() or "nothing")
