#!/usr/bin/env python3
"""Learning curves of an experiment folder (deploy/experiment.py) as a PNG, like the paper's
Fig. 2: per label, the mean over seeds with a shaded +-1 std band, one colour per label, and
the paper's curves dashed in the same colour (docs/paper_curves.json), each point at the env
steps its evaluated policy had taken (the paper's first is after 1k steps, so its curves start
at 1k where ours start at 0, before training).

  deploy/plot.py OUT [--png docs/reacher7dof.png] [--title TEXT] [--paper reacher]
                 [--paper-labels TDM,DDPG] [--ylabel TEXT] [--xmax STEPS]
  deploy/plot.py RUN_DIR [RUN_DIR ...] --png curves.png     # run folders of tdm-train / tdm-run

OUT is an experiment folder (its summary.csv). Given run folders instead (each with its
progress.csv), each is one curve named after its folder, with the run's own evaluation std
as the band, and the task read from its config.pbtxt.

--health PNG also draws the learner's health (the health columns of progress.csv, see the
README) as a 3x3 grid: for an experiment folder one panel line per label, the median over
its seeds with the band from the lowest to the highest seed; for run folders one line each.

--paper names the figure in docs/paper_curves.json (default: from the task in the folder
name: reacher7dof -> reacher, pusher2d -> pusher, ...); --paper-labels picks its curves
(default: the ones matching the folder's labels, TDM always). Needs gnuplot.

--filmstrip RUN_DIR puts a row of frames of one evaluation episode of that trained run under
the curve (tdm-eval --video, then ffmpeg picks --frames evenly spaced frames): what the
numbers look like. Needs ffmpeg and tdm-eval (BUILD_DIR/apps, build/apps, or PATH).
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER_KEYS = {"reacher7dof": "reacher", "pusher2d": "pusher", "pusher2d_shaped": "pusher",
              "half_cheetah_vel": "cheetah",
              "ant_pos": "ant_position", "ant_pos_vel": "ant_pos_vel"}
NAMES = {"tdm": "TDM", "ddpg": "DDPG", "her": "HER", "ddpg_sparse": "DDPG-Sparse", "model_based": "Model Based"}
COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]


def gq(text):
    """text as a gnuplot single-quoted string (a quote inside is written twice)."""
    return "'" + str(text).replace("'", "''") + "'"


def norm(name):
    return name.lower().replace(" ", "").replace("-", "").replace("_", "").replace("=", "")


def run_gnuplot(script, path, png):
    """Writes `script` to `path` and runs gnuplot on it; 0 when it wrote `png`, 1 without gnuplot."""
    with open(path, "w") as f:
        f.write(script)
    try:
        subprocess.run(["gnuplot", path], check=True)
    except FileNotFoundError:
        print("plot: gnuplot not found (sudo apt-get install gnuplot-nox)", file=sys.stderr)
        return 1
    print(f"plot: wrote {png}")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", nargs="+")
    p.add_argument("--png", default="")
    p.add_argument("--title", default="")
    p.add_argument("--paper", default="")
    p.add_argument("--paper-labels", default="")
    p.add_argument("--ylabel", default="final distance to goal")
    p.add_argument("--xmax", type=float, default=0)
    p.add_argument("--health", default="", help="also write the learner-health grid to this PNG")
    p.add_argument("--filmstrip", default="", help="a trained run folder: frames of one of its episodes under the curve")
    p.add_argument("--frames", type=int, default=6, help="frames in the filmstrip")
    a = p.parse_args()
    if a.health:
        code = plot_health(a.out, a.health, a.title)
        if code:
            return code

    series, seed_counts = {}, {}
    task = ""
    runs = [d for d in a.out if os.path.exists(os.path.join(d, "progress.csv"))]
    if runs and len(runs) == len(a.out):
        # run folders: one curve each
        for d in runs:
            label = os.path.basename(os.path.normpath(d))
            with open(os.path.join(d, "progress.csv")) as f:
                for row in csv.DictReader(f):
                    try:
                        point = (float(row["env_steps"]), float(row["eval_final_distance_mean"]),
                                 float(row["eval_final_distance_std"]))
                    except (KeyError, ValueError):
                        continue
                    series.setdefault(label, []).append(point)
                    seed_counts.setdefault(label, []).append(1)
            config = os.path.join(d, "config.pbtxt")
            if not task and os.path.exists(config):
                for line in open(config):
                    if line.strip().startswith("name:") and "task" not in line:
                        task = line.split(":", 1)[1].strip().strip('"')
                        break
        a.out = os.path.dirname(os.path.normpath(runs[0])) or "."
    elif len(a.out) != 1:
        print("plot: give one experiment folder, or run folders that each hold progress.csv", file=sys.stderr)
        return 2
    else:
        a.out = a.out[0]
        summary = os.path.join(a.out, "summary.csv")
        if not os.path.exists(summary):
            print(f"plot: {summary} missing; run deploy/experiment.py first (or give run folders)", file=sys.stderr)
            return 2
        with open(summary) as f:
            for row in csv.DictReader(f):
                series.setdefault(row["label"], []).append(
                    (float(row["env_steps"]), float(row["mean"]), float(row["std"])))
                seed_counts.setdefault(row["label"], []).append(int(row.get("seeds") or 1))
    if not series:
        print(f"plot: {summary} holds no evaluations yet", file=sys.stderr)
        return 2
    # a point where some seeds have not arrived yet would be a mean over fewer seeds than the
    # rest of its curve: left out, and said
    for label in series:
        full = max(seed_counts[label])
        kept = [p for p, n in zip(series[label], seed_counts[label]) if n == full]
        if len(kept) < len(series[label]):
            print(f"plot: {label}: {len(series[label]) - len(kept)} point(s) with fewer than {full} seeds left out")
        series[label] = kept
    task = task or os.path.basename(os.path.normpath(a.out))
    paper_key = a.paper or PAPER_KEYS.get(task, "")
    with open(os.path.join(ROOT, "docs", "paper_curves.json")) as f:
        figures = json.load(f)["figures"]
    paper = {}
    if paper_key in figures:
        fig = figures[paper_key]
        wanted = [norm(x) for x in a.paper_labels.split(",") if x] or \
            [norm(NAMES.get(l, l)) for l in series] + [norm("TDM")]
        for name, ys in fig["curves"].items():
            if norm(name) in wanted:
                paper[name] = [(1000 * x, y) for x, y in zip(fig["x_k_steps"], ys) if y is not None]

    tmp = tempfile.mkdtemp(prefix="tdm_plot_")
    plots = []
    # the algorithms in the paper's order (so TDM keeps its colour whichever ran first), then
    # any other labels (variants) as the summary lists them
    order = list(NAMES)
    labels = sorted(series, key=lambda l: (order.index(l) if l in order else len(order), list(series).index(l)))
    for i, label in enumerate(labels):
        colour = COLOURS[i % len(COLOURS)]
        path = os.path.join(tmp, f"{i}.dat")
        with open(path, "w") as f:
            for x, m, s in sorted(series[label]):
                f.write(f"{x} {m} {max(0.0, m - s)} {m + s}\n")
        name = NAMES.get(label, label)
        plots.append(f"'{path}' using 1:3:4 with filledcurves fc rgb '{colour}' fs transparent solid 0.2 noborder notitle")
        plots.append(f"'{path}' using 1:2 with lines lw 2 lc rgb '{colour}' title {gq(name + ' (ours)')}")
    for j, (name, points) in enumerate(paper.items()):
        match = next((i for i, l in enumerate(labels) if norm(NAMES.get(l, l)) == norm(name)), None)
        colour = COLOURS[match % len(COLOURS)] if match is not None else COLOURS[(len(labels) + j) % len(COLOURS)]
        path = os.path.join(tmp, f"paper{j}.dat")
        with open(path, "w") as f:
            for x, y in points:
                if not a.xmax or x <= a.xmax * 1.05:
                    f.write(f"{x} {y}\n")
        plots.append(f"'{path}' using 1:2 with linespoints dt 2 pt 7 ps 0.5 lw 1.5 lc rgb '{colour}' "
                     f"title {gq(name + ' (paper)')}")
    png = a.png or os.path.join(a.out, f"{task}.png")
    xmax = a.xmax or max(x for s in series.values() for x, _, _ in s)
    script = f"""set terminal pngcairo size 900,600 font 'sans,11' noenhanced
set output '{png}'
set title {gq(a.title or task)}
set xlabel 'env steps'
set ylabel {gq(a.ylabel)}
set key top right
set grid
set xrange [0:{xmax}]
set yrange [0:*]
plot {', '.join(plots)}
"""
    code = run_gnuplot(script, os.path.join(tmp, "plot.gp"), png)
    if code or not a.filmstrip:
        return code
    return add_filmstrip(png, a.filmstrip, a.frames, tmp)


def find_binary(name):
    for d in (os.path.join(os.environ.get("BUILD_DIR", ""), "apps"), os.path.join(ROOT, "build", "apps")):
        if os.path.exists(os.path.join(d, name)):
            return os.path.join(d, name)
    return name  # from PATH (the installed package)


def add_filmstrip(png, run, frames, tmp):
    """Appends under `png` a row of `frames` frames of one evaluation episode of `run`."""
    if frames < 1:
        print("plot: --frames must be >= 1", file=sys.stderr)
        return 2
    video = os.path.join(tmp, "episode.mp4")
    config = open(os.path.join(run, "config.pbtxt")).read() if os.path.exists(os.path.join(run, "config.pbtxt")) else ""
    mode = "model_based" if "MODEL_BASED" in config.split("control {")[0] else "direct"
    cmd = [find_binary("tdm-eval"), "--run", run, "--modes", mode, "--episodes", "1", "--video", video,
           "--video-size", "320x240"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
    except FileNotFoundError:
        print("plot: --filmstrip needs tdm-eval (build it, or install tdm)", file=sys.stderr)
        return 1
    if done.returncode != 0:
        print(f"plot: --filmstrip: tdm-eval failed: {done.stderr.strip() or done.stdout.strip()}", file=sys.stderr)
        return 1
    count = next((int(w.split("=")[1]) for w in done.stdout.split() if w.startswith("frames=")), 0)
    if count < 1:
        print(f"plot: --filmstrip: tdm-eval wrote no frames: {done.stdout.strip()}", file=sys.stderr)
        return 1
    picks = sorted({round(i * (count - 1) / max(1, frames - 1)) for i in range(frames)})
    select = "+".join(f"eq(n\\,{n})" for n in picks)
    strip = os.path.join(tmp, "strip.png")
    out = os.path.join(tmp, "with_strip.png")
    try:
        subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", video, "-vf",
                        f"select={select},tile={len(picks)}x1", "-frames:v", "1", strip], check=True)
        # the strip scaled to the curve's width, under it
        subprocess.run(["ffmpeg", "-v", "error", "-y", "-i", png, "-i", strip, "-filter_complex",
                        "[1][0]scale2ref=w=iw:h=ow/mdar[s][c];[c][s]vstack", "-frames:v", "1", out], check=True)
    except FileNotFoundError:
        print("plot: --filmstrip needs ffmpeg (sudo apt-get install ffmpeg)", file=sys.stderr)
        return 1
    except subprocess.CalledProcessError as e:
        print(f"plot: --filmstrip: ffmpeg failed ({e})", file=sys.stderr)
        return 1
    os.replace(out, png)
    print(f"plot: put {len(picks)} frames of {run} under {png}")
    return 0


HEALTH = [("eval_final_distance_mean", "final distance (dashed: second halves)"), ("q_min", "min Q"),
          ("target_mean", "mean TD target"), ("critic_grad_norm", "critic gradient norm"),
          ("policy_grad_norm", "policy gradient norm"), ("pre_tanh_saturated", "pre-tanh |z| > 3 (share)"),
          ("actions_at_bound", "actions at a bound (share)"), ("replay_age_mean", "sampled age (transitions)"),
          ("tau_mean", "mean tau")]
# drawn dashed in a panel beside its column: the distance over the second half of each
# evaluation episode beside the final one (a policy that only passes through its goal at the
# end has the first far above the second; docs/learning_health.md §9)
HEALTH_COMPANIONS = {"eval_final_distance_mean": "eval_late_distance_mean"}


def median_band(runs, column, path):
    """Writes 'x median min max' over the runs' `column` to `path`, at the steps every run has
    (NaN, missing and unreadable values left out); returns whether any line was written."""
    by_step = {}
    for run in runs:
        with open(os.path.join(run, "progress.csv")) as f:
            for row in csv.DictReader(f):
                try:
                    x, y = float(row["env_steps"]), float(row[column])
                except (KeyError, ValueError, TypeError):
                    continue
                if y == y:  # not NaN (no updates yet, or an older file)
                    by_step.setdefault(x, []).append(y)
    written = False
    with open(path, "w") as f:
        for x in sorted(by_step):
            ys = sorted(by_step[x])
            if len(ys) == len(runs):
                f.write(f"{x} {ys[len(ys) // 2]} {ys[0]} {ys[-1]}\n")
                written = True
    return written


def health_runs(paths):
    """{label: [run folder, ...]}: an experiment folder's runs grouped by label (<label>_s<seed>),
    or each run folder as its own label."""
    groups = {}
    for path in paths:
        if os.path.exists(os.path.join(path, "progress.csv")):
            groups.setdefault(os.path.basename(os.path.normpath(path)), []).append(path)
            continue
        for name in sorted(os.listdir(path)):
            run = os.path.join(path, name)
            if "_s" in name and os.path.exists(os.path.join(run, "progress.csv")):
                groups.setdefault(name.rsplit("_s", 1)[0], []).append(run)
    return groups


def plot_health(paths, png, title):
    groups = health_runs(paths)
    if not groups:
        print("plot: --health found no progress.csv", file=sys.stderr)
        return 2
    tmp = tempfile.mkdtemp(prefix="tdm_health_")
    panels = []
    for k, (column, name) in enumerate(HEALTH):
        plots = []
        for i, (label, runs) in enumerate(sorted(groups.items())):
            path = os.path.join(tmp, f"{k}_{i}.dat")
            median_band(runs, column, path)
            colour = COLOURS[i % len(COLOURS)]
            plots.append(f"'{path}' using 1:3:4 with filledcurves fc rgb '{colour}' fs transparent solid 0.15 "
                         "noborder notitle")
            plots.append(f"'{path}' using 1:2 with lines lw 1.5 lc rgb '{colour}' "
                         f"title {gq(label + (f' ({len(runs)} seeds)' if len(runs) > 1 else ''))}")
            companion = os.path.join(tmp, f"{k}_{i}_companion.dat")
            if column in HEALTH_COMPANIONS and median_band(runs, HEALTH_COMPANIONS[column], companion):
                plots.append(f"'{companion}' using 1:2 with lines lw 1.5 dt 2 lc rgb '{colour}' notitle")
        key = "set key top right font ',8'" if k == 0 else "unset key"
        panels.append(f"set title {gq(name)}\n{key}\nplot {', '.join(plots)}")
    script = (f"set terminal pngcairo size 1500,1000 font 'sans,9' noenhanced\nset output '{png}'\n"
              f"set multiplot layout 3,3 title {gq(title or 'learner health: median over seeds, band min-max')}\n"
              "set grid\nset xlabel 'env steps'\n" + "\n".join(panels) + "\nunset multiplot\n")
    return run_gnuplot(script, os.path.join(tmp, "health.gp"), png)


if __name__ == "__main__":
    sys.exit(main())
