#!/usr/bin/env python3
"""Evaluates a trained run with its policy (eq. 9) on fresh goals, and shows the TDM's f.

    PYTHONPATH=build/python python3 python/examples/evaluate_run.py runs/point2d [--episodes 20]
"""
import argparse

import numpy as np

import tdm

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("run")
p.add_argument("--episodes", type=int, default=20)
args = p.parse_args()

run = tdm.load_run(args.run)
env = run.make_env()  # the task as the run's config built it (its horizon and task switches)
horizon = env.spec["horizon"]
distances = []
for episode in range(args.episodes):
    obs = env.reset(seed=10_000 + episode)
    goal = env.sample_goal(seed=20_000 + episode)
    env.set_goal(goal)
    start = obs
    for t in range(horizon):
        tau = min(run.tau_max, horizon - 1 - t)
        obs, _, terminated, truncated, _ = env.step(run.act(obs, goal, tau))
        if terminated or truncated:
            break
    distances.append(env.final_distance(obs, goal))
    if episode == 0:
        a = run.act(start, goal, run.tau_max)
        print("episode 0: f(s0, pi(s0), g, tau_max) =", np.round(run.f(start, a, goal, run.tau_max), 3),
              " goal =", np.round(goal, 3))
print("%s (%s, %d env steps, %d updates): final distance %.4f +- %.4f over %d episodes" %
      (run.spec["name"], run.algorithm, run.env_steps, run.updates, np.mean(distances), np.std(distances),
       len(distances)))
