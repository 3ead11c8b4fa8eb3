#!/usr/bin/env python3
"""Runs {algorithms or variants} x {seeds} on one task with tdm-train, then summarises.

  deploy/experiment.py --task reacher7dof --algorithms tdm,ddpg,her --seeds 0,1,2 \\
      --env-steps 20000 [--eval-every 1000] [--jobs 2] [--out runs/experiments/reacher7dof] \\
      [--variant NAME=field=value[,field=value...]] [--set field=value ...] [--report-at 5000,10000]

* Algorithm A uses deploy/configs/<task>.pbtxt for tdm; other algorithms overlay
  deploy/configs/algorithms/<A>.pbtxt on it (tdm-train --config TASK --config OVERLAY).
  --variant adds a labelled TDM run with overrides (ablations), e.g.
  --variant tau5=relabel.tau_max=5 --variant scalar=critic_structure=SCALAR.
* Runs go to OUT/<label>_s<seed>/ (progress.csv, config.pbtxt, checkpoint.pb, train.log),
  at most --jobs at a time (default: the core count; each run then gets 1 learner thread,
  or 2 when --jobs is 1).
* Stop with Ctrl-C at any time and run the same command again to resume: finished runs
  (progress.csv at the budget) are kept, interrupted ones continue from their last
  checkpoint (tdm-train --resume; run.checkpoint_every_env_steps apart), and a larger
  --env-steps extends finished runs the same way.
* A progress line every --progress-s seconds; at the end OUT/summary.csv (mean, std over
  seeds per label and evaluation point) and OUT/summary.md (the --report-at points beside
  the paper's numbers), over every label with runs in OUT for these seeds; OUT/wall_times.csv
  gains a row per run leg (run, the env steps it started from and reached, wall seconds, exit
  code). Plot with deploy/plot.py OUT.
* The summary's paired differences and its every-evaluation lines compare each label against
  the command's first label (tdm, unless --algorithms leaves it out); --reference LABEL picks
  another, e.g. a variant against the baselines. With every run finished, the same command
  with --reference only rewrites the summary.
* A run folder with a checkpoint but no replay snapshot (an older tdm-train) cannot be
  continued, and the runner refuses to overwrite it (exit 2): move it aside first.
Exit codes: 0 every run finished, 1 a run failed, 2 bad arguments, 130 interrupted.
"""
import argparse
import csv
import functools
import glob
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the source tree's deploy/configs, or the installed package's share/tdm/configs
CONFIGS = os.path.join(ROOT, "deploy", "configs")
if not os.path.isdir(CONFIGS):
    CONFIGS = os.path.join(ROOT, "configs")
PAPER_KEYS = {"reacher7dof": "reacher", "pusher2d": "pusher", "pusher2d_shaped": "pusher",
              "half_cheetah_vel": "cheetah",
              "ant_pos": "ant_position", "ant_pos_vel": "ant_pos_vel"}
PAPER_NAMES = {"tdm": "TDM", "ddpg": "DDPG", "her": "HER", "ddpg_sparse": "DDPG-Sparse",
               "model_based": "Model Based"}


def read_progress(path):
    """Rows of a progress.csv as dicts of floats (missing file: []). A row without every
    column of the header, or with more (a half-written or garbled line), is skipped."""
    if not os.path.exists(path):
        return []
    with open(path) as f:
        reader = csv.DictReader(f)
        rows = []
        for row in reader:
            if None in row or any(v in (None, "") for v in row.values()):
                continue
            try:
                rows.append({k: float(v) for k, v in row.items()})
            except ValueError:
                continue
        return rows


def finished(run_dir, budget):
    rows = read_progress(os.path.join(run_dir, "progress.csv"))
    return bool(rows) and rows[-1]["env_steps"] >= budget


def snapshots(run_dir):
    """The replay snapshots in run_dir (replay.<inserted>.snapshot; replay.snapshot from
    runs written before they were numbered)."""
    return glob.glob(os.path.join(run_dir, "replay.*snapshot"))


def resumable(run_dir):
    """Whether tdm-train --resume can continue the run in run_dir."""
    files = ("checkpoint.pb", "progress.csv")
    return all(os.path.exists(os.path.join(run_dir, f)) for f in files) and bool(snapshots(run_dir))


def leg_error(run_dir, offset):
    """': <message>' from the last error line tdm-train logged past `offset` in the run's
    train.log (a resume refused because the config changed, a bad field), or '' if none."""
    stamped = re.compile(r"^\d{4}-\d\d-\d\d \S+ [A-Z] ")
    last, current = [], None
    try:
        with open(os.path.join(run_dir, "train.log"), errors="replace") as f:
            f.seek(offset)
            for line in f:
                if stamped.match(line):
                    current = [line.split("] ", 2)[-1].strip()] if line.split()[2] == "E" else None
                    if current:
                        last = current
                elif current is not None and line.strip():
                    current.append(line.strip())  # a message's continuation lines (config problems)
    except OSError:
        return ""
    return ": " + " ".join(last) if last else ""


def resumed_from(log_path, offset):
    """The env steps a resumed leg started from, read from its train.log past `offset` (where
    the leg's output begins); None if it did not say (it failed before resuming)."""
    try:
        with open(log_path, "rb") as f:
            f.seek(offset)
            text = f.read().decode(errors="replace")
    except OSError:
        return None
    m = re.search(r"resumed from .*?: (\d+) env steps", text)
    return int(m.group(1)) if m else None


def leg_result(proc, start, run_dir):
    """(wall seconds, exit code, env steps reached) of a run leg whose process has ended."""
    rows = read_progress(os.path.join(run_dir, "progress.csv"))
    return time.time() - start, proc.returncode, int(rows[-1]["env_steps"]) if rows else 0


def split_sets(text):
    """'a.b=1,c=2,3' -> ['a.b=1', 'c=2,3']: split before each "field=", so a value may hold
    commas (critic.hidden=400,400)."""
    return re.split(r",(?=[A-Za-z_][\w.]*=)", text)


def step_label(steps):
    """5000 -> '5k', 2500 -> '2.5k', 500 -> '500'."""
    return f"{steps / 1000:g}k" if steps >= 1000 else str(steps)


def labels_in(out, seeds):
    """Labels of the run folders <label>_s<seed> in out for these seeds, sorted."""
    found = set()
    for seed in seeds:
        for path in glob.glob(os.path.join(out, f"*_s{seed}", "progress.csv")):
            found.add(os.path.basename(os.path.dirname(path))[:-len(f"_s{seed}")])
    return sorted(found)


def _paper_name(names, label):
    """The paper's name among `names` for our label ('model_based' -> 'Model Based'), or None."""
    def squash(n):
        return n.lower().replace(" ", "").replace("-", "")

    name = PAPER_NAMES.get(label, label)
    return next((n for n in names if squash(n) == squash(name)), None)


@functools.lru_cache(maxsize=None)
def _paper_figures():
    """docs/paper_curves.json's figures, read once."""
    with open(os.path.join(ROOT, "docs", "paper_curves.json")) as f:
        return json.load(f)["figures"]


def _first_step(figure):
    """The env steps behind the figure's first evaluation: 1000 for Fig. 2, whose first point
    is the policy after one epoch; the paper has no evaluation before training."""
    return 1000 * min(figure["x_k_steps"])


def _clip(figure, lo, hi):
    """Window [lo, hi] k steps as env steps, starting no earlier than the figure's first
    evaluation (the [0, 1k] window holds the paper's 1k point only, and so should ours)."""
    return max(1000 * lo, _first_step(figure)), 1000 * hi


def paper_curve(task, label):
    """The paper's curve for this task and label, or None: a dict with 'points', the plotted
    subsample [(env steps the evaluated policy had taken, y)], and 'windows', {(lo, hi) in env
    steps: mean of the full digitised curve over that window, or None} where the figure has
    them (docs/paper_curves.json: the paper's x is its epoch index, stored shifted to matched
    env steps)."""
    figures = _paper_figures()
    key = PAPER_KEYS.get(task)
    if key not in figures:
        return None
    figure = figures[key]
    name = _paper_name(figure["curves"], label)
    if name is None:
        return None
    xs = [1000 * x for x in figure["x_k_steps"]]
    curve = {"points": [(x, y) for x, y in zip(xs, figure["curves"][name]) if y is not None], "windows": {},
             "first": _first_step(figure)}
    windows = figure.get("windows")
    wname = _paper_name(windows["means"], label) if windows else None
    if wname is not None:
        means = windows["means"][wname]
        if len(means) != len(windows["k_steps"]):
            sys.exit(f"docs/paper_curves.json: {key} {wname}: {len(means)} window means for "
                     f"{len(windows['k_steps'])} windows")
        curve["windows"] = {_clip(figure, lo, hi): y for (lo, hi), y in zip(windows["k_steps"], means)}
    return curve


def paper_window(task, steps):
    """The window (lo, hi) in env steps that the paper's numbers for this task use around
    `steps` (docs/reference.md §2: +-1k, +-5k for the ants' far points), cut to start at the paper's
    first evaluation; None where it has none, and before that first evaluation."""
    figure = _paper_figures().get(PAPER_KEYS.get(task), {})
    if not figure or steps < _first_step(figure):
        return None
    for lo, hi in figure.get("windows", {}).get("k_steps", []):
        if 1000 * lo <= steps <= 1000 * hi:
            return _clip(figure, lo, hi)
    return None


def wide_window(steps):
    """+-max(1k, 10%) around `steps`, starting no earlier than 0: our window where the paper
    has none."""
    width = max(1000, 0.1 * steps)
    return max(0, steps - width), steps + width


def our_window(task, steps):
    """Where our evaluations are averaged around `steps`: the paper's window where it has one,
    else wide_window."""
    return paper_window(task, steps) or wide_window(steps)


def seed_cell(values, seeds):
    """'mean +- std' over the seeds' values (with n= when some seeds lack the point)."""
    if not values:
        return ""
    mean = sum(values) / len(values)
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))
    return f"{mean:.3f} +- {std:.3f}" + (f" (n={len(values)})" if len(values) < seeds else "")


def se_cell(by_seed, seeds, signed=False):
    """'mean (SE), worst W (seed s)' over a {seed: value} map; a paired difference (signed)
    gives 'mean (SE)' with its sign. The SE is the sample std / sqrt(n); blank for no value."""
    if not by_seed:
        return ""
    values = list(by_seed.values())
    n = len(values)
    mean = sum(values) / n
    se = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1) / n) if n > 1 else 0.0
    more = f" (n={n})" if n < seeds else ""
    if signed:
        return f"{mean:+.3f} ({se:.3f})" + more
    worst = max(by_seed, key=by_seed.get)
    return f"{mean:.3f} ({se:.3f}), worst {by_seed[worst]:.3f} (seed {worst})" + more


def windows_label(windows):
    """'[19k, 21k], ...': (lo, hi) env-step windows as the summary writes them."""
    return ", ".join(f"[{lo / 1000:g}k, {hi / 1000:g}k]" for lo, hi in windows)


def cut_windows_note(windows, budget):
    """' <note>' naming the windows that end past the runs' budget, which therefore average
    fewer evaluations than the paper's (a 20k run fills [19k, 21k] with 19k and 20k only), or ''."""
    cut = [(lo, hi) for lo, hi in windows if hi > budget]
    if not cut:
        return ""
    spans = windows_label(cut)
    return (f" The window{'s' if len(cut) > 1 else ''} {spans} end{'' if len(cut) > 1 else 's'} past the runs' "
            f"{step_label(budget)} and hold{'' if len(cut) > 1 else 's'} only the evaluations up to it; "
            f"--env-steps {max(hi for _, hi in cut)} fills {'them' if len(cut) > 1 else 'it'}.")


def every_evaluation_line(ours, theirs, our_label, their_label):
    """'- A below B at n of m evaluations[; not at 1k (0.950 against 0.900), ...]': curves are
    {env steps: {seed: final distance}}; each evaluation after 0 that both have compares the two
    means over the seeds both have there."""
    compared, behind = 0, []
    for steps in sorted(set(ours) & set(theirs)):
        both = sorted(set(ours[steps]) & set(theirs[steps]))
        if steps <= 0 or not both:
            continue
        compared += 1
        a = sum(ours[steps][s] for s in both) / len(both)
        b = sum(theirs[steps][s] for s in both) / len(both)
        if not a < b:
            behind.append(f"{step_label(steps)} ({a:.3f} against {b:.3f})")
    line = f"- {our_label} below {their_label} at {compared - len(behind)} of {compared} evaluations"
    return line + (f"; not at {', '.join(behind)}" if behind else "")


def summarise(out, labels, seeds, budget, report_at, task):
    """Writes summary.csv and summary.md; returns the summary rows."""
    rows = []
    per_label = {}
    for label in labels:
        curves = {}
        for seed in seeds:
            for r in read_progress(os.path.join(out, f"{label}_s{seed}", "progress.csv")):
                curves.setdefault(int(r["env_steps"]), {})[seed] = r["eval_final_distance_mean"]
        per_label[label] = curves
        for steps in sorted(curves):
            values = [curves[steps][s] for s in seeds if s in curves[steps]]
            mean = sum(values) / len(values)
            std = math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))
            rows.append({"label": label, "env_steps": steps, "seeds": len(values), "mean": mean, "std": std,
                         "values": " ".join(f"{v:.4f}" for v in values)})
    with open(os.path.join(out, "summary.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["label", "env_steps", "seeds", "mean", "std", "values"])
        w.writeheader()
        w.writerows(rows)

    def nearest(curve, steps):
        """The paper at `steps`, as text: the full curve's mean over the window holding `steps`
        (the tables of bench/RESULTS.md quote these); else, marked *, the plotted subsample
        averaged over wide_window, which often holds a single point; '-' where neither has a
        value, and before the paper's first evaluation (after 1k steps)."""
        if steps < curve["first"]:
            return "-"
        y = curve["windows"].get(paper_window(task, steps))
        if y is not None:
            return f"{y:.2f}"
        lo, hi = wide_window(steps)
        ys = [y for x, y in curve["points"] if lo <= x <= hi]
        return f"{sum(ys) / len(ys):.2f}*" if ys else "-"

    lines = [f"# {task}: final distance at the checkpoints, mean +- std over seeds {','.join(map(str, seeds))}", "",
             "| label | " + " | ".join(step_label(s) for s in report_at) + " | paper (windowed) |",
             "| --- | " + " | ".join("---" for _ in report_at) + " | --- |"]
    for label in labels:
        cells = []
        for s in report_at:
            values = [per_label[label].get(s, {}).get(seed) for seed in seeds]
            values = [v for v in values if v is not None]
            cells.append(seed_cell(values, len(seeds)))
        paper = paper_curve(task, label)
        paper_text = " / ".join(nearest(paper, s) for s in report_at) if paper else "n/a"
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {paper_text} |")
    # the same points averaged over the paper's window, per seed: less noisy than one
    # evaluation of 10 episodes, and measured as the paper's numbers are
    windows = [our_window(task, s) for s in report_at]
    lines += ["", "The paper's column: its full digitised curves averaged over its windows, at matched env "
              "steps (its plots' x is the epoch index: the point at x = k is the policy after k + 1 epochs "
              "of 1k steps); * = no window there, the plotted subsample within +-max(1k, 10%) instead; - = "
              "none, or before its first evaluation at 1k.", "",
              "Windowed: each seed's evaluations within " +
              windows_label(windows) +
              " (the paper's windows where it has them, else +-max(1k, 10%)) averaged, then mean +- std "
              "over seeds." + cut_windows_note(windows, budget), "",
              "| label | " + " | ".join(step_label(s) for s in report_at) + " |",
              "| --- | " + " | ".join("---" for _ in report_at) + " |"]
    windowed = {}  # label -> [{seed: that seed's windowed value} per report point]
    for label in labels:
        cells = []
        windowed[label] = []
        for s, (lo, hi) in zip(report_at, windows):
            by_seed = {}
            for seed in seeds:
                ys = [per_label[label][x][seed] for x in per_label[label]
                      if lo <= x <= hi and seed in per_label[label][x]]
                if ys and s in per_label[label] and seed in per_label[label][s]:
                    by_seed[seed] = sum(ys) / len(ys)
            windowed[label].append(by_seed)
            cells.append(seed_cell(list(by_seed.values()), len(seeds)))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "The same windows as bench/RESULTS.md quotes them: mean (standard error) and the worst seed; "
              f"then each label's paired difference from `{labels[0]}` (label minus it, seed by seed, over "
              "the seeds both have): mean (SE).", "",
              "| label | " + " | ".join(step_label(s) for s in report_at) + " |",
              "| --- | " + " | ".join("---" for _ in report_at) + " |"]
    for label in labels:
        lines.append(f"| {label} | " + " | ".join(se_cell(v, len(seeds)) for v in windowed[label]) + " |")
    for label in labels[1:]:
        cells = []
        for ours, ref in zip(windowed[label], windowed[labels[0]]):
            both = sorted(set(ours) & set(ref))
            cells.append(se_cell({seed: ours[seed] - ref[seed] for seed in both}, len(seeds), signed=True))
        lines.append(f"| {label} - {labels[0]} | " + " | ".join(cells) + " |")
    if len(labels) > 1:
        lines += ["", f"Every evaluation after the start (env steps > 0, no windows): where `{labels[0]}`'s mean is "
                  "below each other label's, over the seeds both have at that step.", ""]
        lines += [every_evaluation_line(per_label[labels[0]], per_label[label], labels[0], label)
                  for label in labels[1:]]
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", required=True)
    p.add_argument("--algorithms", default="tdm")
    p.add_argument("--variant", action="append", default=[], help="LABEL=field=value[,field=value...] (a TDM run)")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--env-steps", type=int, required=True)
    p.add_argument("--eval-every", type=int, default=1000)
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", default="")
    p.add_argument("--set", action="append", default=[], dest="sets")
    p.add_argument("--report-at", default="")
    p.add_argument("--progress-s", type=float, default=30.0)
    p.add_argument("--reference", default="", help="the label the paired rows and every-evaluation lines compare against")
    p.add_argument("--build", default=os.environ.get("BUILD_DIR", os.path.join(ROOT, "build")))
    a = p.parse_args()

    train = os.path.join(a.build, "apps", "tdm-train")
    if not os.access(train, os.X_OK) and shutil.which("tdm-train"):
        train = shutil.which("tdm-train")  # the installed package
    if not os.access(train, os.X_OK):
        print(f"experiment: {train} not built; run deploy/setup.sh", file=sys.stderr)
        return 2
    try:
        seeds = [int(s) for s in a.seeds.split(",") if s != ""]
    except ValueError:
        print(f"experiment: --seeds {a.seeds}: expected comma-separated integers", file=sys.stderr)
        return 2
    if not seeds or len(set(seeds)) != len(seeds):
        print(f"experiment: --seeds {a.seeds}: expected distinct seeds", file=sys.stderr)
        return 2
    if a.jobs < 1 or a.env_steps < 1 or a.eval_every < 1:
        print(f"experiment: --jobs {a.jobs}, --env-steps {a.env_steps}, --eval-every {a.eval_every}: "
              "expected each >= 1", file=sys.stderr)
        return 2
    out = a.out or os.path.join(ROOT, "runs", "experiments", a.task)
    os.makedirs(out, exist_ok=True)
    runs = []  # (label, config files, overrides)
    task_config = os.path.join(CONFIGS, a.task + ".pbtxt")
    if not os.path.exists(task_config):
        print(f"experiment: no config {task_config} for task {a.task}", file=sys.stderr)
        return 2
    for algo in [x for x in a.algorithms.split(",") if x]:
        configs = [task_config]
        if algo != "tdm":
            configs.append(os.path.join(CONFIGS, "algorithms", algo + ".pbtxt"))
            if not os.path.exists(configs[-1]):
                known = sorted(f[:-6] for f in os.listdir(os.path.dirname(configs[-1])) if f.endswith(".pbtxt"))
                print(f"experiment: no overlay {configs[-1]} for algorithm {algo} (expected tdm or one of "
                      f"{', '.join(known)})", file=sys.stderr)
                return 2
        runs.append((algo, configs, []))
    for v in a.variant:
        label, _, sets = v.partition("=")
        if not label or not sets:
            print(f"experiment: --variant {v}: expected LABEL=field=value[,field=value]", file=sys.stderr)
            return 2
        runs.append((label, [task_config], split_sets(sets)))
    labels = [r[0] for r in runs]
    if len(set(labels)) != len(labels):
        print(f"experiment: labels {','.join(labels)}: each algorithm and --variant label may appear once "
              "(two runs would share a folder)", file=sys.stderr)
        return 2
    if a.reference:
        known = sorted(set(labels + labels_in(out, seeds)))
        if a.reference not in known:
            print(f"experiment: --reference {a.reference}: not a label of this command and no runs of it in {out} "
                  f"for these seeds (expected one of {', '.join(known)})", file=sys.stderr)
            return 2
    # the learner threads per run, unless --set gives them (a --set run.threads wins, as every --set does)
    threads = [] if any(s.startswith("run.threads=") for s in a.sets) else [f"run.threads={2 if a.jobs == 1 else 1}"]
    queue = []
    stuck = []  # runs with a checkpoint but no snapshot: refused before anything starts
    from_steps = {}  # name -> env steps this leg starts from
    for label, configs, extra in runs:
        for seed in seeds:
            name = f"{label}_s{seed}"
            run_dir = os.path.join(out, name)
            if finished(run_dir, a.env_steps):
                print(f"experiment: {name} already finished, kept")
                continue
            cmd = [train] + [x for c in configs for x in ("--config", c)] + ["--log-level", "info"]
            from_steps[name] = 0
            if os.path.exists(os.path.join(run_dir, "checkpoint.pb")) and not resumable(run_dir):
                stuck.append(name)
                continue
            if resumable(run_dir):
                rows = read_progress(os.path.join(run_dir, "progress.csv"))
                at = int(rows[-1]["env_steps"]) if rows else 0
                from_steps[name] = None  # read from its train.log once it has resumed
                print(f"experiment: {name} resumes from its checkpoint (progress at {at} env steps)")
                cmd.append("--resume")
            elif os.path.exists(os.path.join(run_dir, "progress.csv")):
                print(f"experiment: {name} starts again from 0 (stopped before its first checkpoint)")
            for s in a.sets + extra + [f"seed={seed}", f"run.name={name}", f"run.output_dir={out}",
                                        f"run.env_steps={a.env_steps}", f"eval.every_env_steps={a.eval_every}"] + threads:
                cmd += ["--set", s]
            queue.append((name, run_dir, cmd))
    if stuck:
        print(f"experiment: {', '.join(stuck)} in {out} have a checkpoint but no replay snapshot to resume from "
              "(written by an older tdm-train); starting them again would overwrite their results: move "
              "them aside or delete them first", file=sys.stderr)
        return 2
    total = len(queue)
    print(f"experiment: {a.task}, {len(labels)} label(s) x {len(seeds)} seed(s), {a.env_steps} env steps, "
          f"{total} run(s) to do, {a.jobs} at a time, in {out}")

    running = {}  # name -> (process, start, run_dir)
    failed = []
    walls = {}  # name -> (wall s, exit code, env steps reached)
    log_start = {}  # name -> where this leg's output begins in its train.log
    interrupted = False

    def stop(*_):
        nonlocal interrupted
        interrupted = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    last_progress = time.time()
    while (queue or running) and not interrupted:
        while queue and len(running) < a.jobs:
            name, run_dir, cmd = queue.pop(0)
            os.makedirs(run_dir, exist_ok=True)
            log_path = os.path.join(run_dir, "train.log")
            log = open(log_path, "a" if "--resume" in cmd else "w")
            log_start[name] = log.tell()
            running[name] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT), time.time(), run_dir)
        time.sleep(0.5)
        for name in list(running):
            proc, start, run_dir = running[name]
            if proc.poll() is None:
                continue
            del running[name]
            walls[name] = leg_result(proc, start, run_dir)
            if proc.returncode != 0:
                failed.append(name)
                print(f"experiment: {name} FAILED (exit {proc.returncode}){leg_error(run_dir, log_start[name])}; "
                      f"see {run_dir}/train.log")
            else:
                rows = read_progress(os.path.join(run_dir, "progress.csv"))
                print(f"experiment: {name} done in {walls[name][0]:.0f} s: final distance "
                      f"{rows[-1]['eval_final_distance_mean']:.4f} at {int(rows[-1]['env_steps'])} env steps")
        if time.time() - last_progress >= a.progress_s and running:
            last_progress = time.time()
            parts = []
            for name, (_, start, run_dir) in running.items():
                rows = read_progress(os.path.join(run_dir, "progress.csv"))
                at = int(rows[-1]["env_steps"]) if rows else 0
                d = f" d={rows[-1]['eval_final_distance_mean']:.3f}" if rows else ""
                parts.append(f"{name} {at}/{a.env_steps}{d} ({time.time() - start:.0f} s)")
            done = total - len(queue) - len(running)
            print(f"experiment: [{done}/{total} done] " + "; ".join(parts), flush=True)
    if interrupted:
        for proc, _, _ in running.values():
            proc.send_signal(signal.SIGINT)
        for name, (proc, start, run_dir) in running.items():
            proc.wait()
            walls[name] = leg_result(proc, start, run_dir)
        print("experiment: interrupted; run the same command again to resume (finished runs are kept, "
              "the others continue from their last checkpoint)")
    # one row per leg of a run (a resumed or extended run adds a row), failed legs included
    wall_csv = os.path.join(out, "wall_times.csv")
    header = "run,from_env_steps,to_env_steps,wall_s,exit\n"
    old_lines = open(wall_csv).readlines() if os.path.exists(wall_csv) else []
    if old_lines[:1] != [header]:
        # a new file, or one from before the header (rows "run,wall_s"): written anew with it
        with open(wall_csv, "w") as f:
            f.write(header)
            for line in old_lines:
                parts = line.strip().split(",")
                f.write((f"{parts[0]},,,{parts[1]},\n" if len(parts) == 2 else line.rstrip("\n") + "\n")
                        if line.strip() else "")
    with open(wall_csv, "a") as f:
        for name, (wall, code, reached) in walls.items():
            start = from_steps[name]
            if start is None:
                start = resumed_from(os.path.join(out, name, "train.log"), log_start.get(name, 0))
            f.write(f"{name},{'' if start is None else start},{reached},{wall:.1f},{code}\n")
    report_at = [int(x) for x in a.report_at.split(",") if x] or [a.env_steps]
    # every label with runs in OUT for these seeds, not only this command's
    labels += [label for label in labels_in(out, seeds) if label not in labels]
    if a.reference:  # checked above: a label of this command or of runs already in OUT
        labels = [a.reference] + [label for label in labels if label != a.reference]
    for line in summarise(out, labels, seeds, a.env_steps, report_at, a.task):
        print(line)
    if interrupted:
        return 130
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
