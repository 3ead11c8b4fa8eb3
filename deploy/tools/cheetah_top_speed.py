#!/usr/bin/env python3
"""How fast can our half_cheetah_vel model run, open loop? CEM over sinusoid gaits.

Each candidate: one frequency, and per joint an amplitude in [0, 1] and a phase; actions
a_j(t) = clip(amp_j * sin(2 pi f t dt + phase_j), -1, 1) for the 99-step episode. Score: the
mean root x velocity (obs[8]) over the second half of the episode, maximised (forward) or
minimised (backward). Prints the best gait's speed per round: a lower bound on what the model
allows (a closed-loop policy does better), to set against the targets U(-6, 6) m/s.
  PYTHONPATH=build/python /usr/bin/python3 deploy/tools/cheetah_top_speed.py [--rounds 25] [--pop 128]
"""
import argparse
import math

import numpy as np
import tdm


def speed(env, params, dt, horizon, seed):
    f = 0.5 + 5.0 * (math.tanh(params[0]) + 1) / 2  # 0.5-5.5 Hz
    amp = (np.tanh(params[1:7]) + 1) / 2
    phase = params[7:13]
    obs = env.reset(seed)
    total, n = 0.0, 0
    for t in range(horizon):
        a = np.clip(amp * np.sin(2 * math.pi * f * t * dt + phase), -1, 1)
        out = env.step(a)
        obs = out[0]
        if t >= horizon // 2:
            total += obs[8]
            n += 1
    return total / n


def cem(env, sign, rounds, pop, dt, horizon, rng):
    mean, std = np.zeros(13), np.ones(13) * 1.5
    best = -1e9
    for r in range(rounds):
        xs = mean + std * rng.standard_normal((pop, 13))
        scores = np.array([sign * speed(env, x, dt, horizon, 3) for x in xs])
        elite = xs[np.argsort(-scores)[: pop // 8]]
        mean, std = elite.mean(0), elite.std(0) + 0.05
        best = max(best, scores.max())
        print(f"  round {r}: best {sign * best:+.2f} m/s", flush=True)
    return sign * best


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--rounds", type=int, default=25)
    p.add_argument("--pop", type=int, default=128)
    a = p.parse_args()
    env = tdm.Env("half_cheetah_vel")
    spec = env.spec
    dt, horizon = spec["control_dt_s"], spec["horizon"]
    rng = np.random.default_rng(0)
    fwd = cem(env, +1, a.rounds, a.pop, dt, horizon, rng)
    bwd = cem(env, -1, a.rounds, a.pop, dt, horizon, rng)
    print(f"half_cheetah_vel open-loop CEM gaits: forward {fwd:+.2f} m/s, backward {bwd:+.2f} m/s "
          f"(targets U(-6, 6) m/s)")


if __name__ == "__main__":
    main()
