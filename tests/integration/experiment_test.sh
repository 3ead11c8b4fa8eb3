#!/usr/bin/env bash
# The experiment runner and the plot command end to end on point2d: 2 labels x 2 seeds x 300
# env steps, 2 at a time; then the same command again resumes (every run kept); then a
# larger budget extends the TDM runs from their checkpoints; then a PNG.
#   experiment_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1 src=$2
out=$(mktemp -d /tmp/tdm_experiment_XXXX)/point2d
trap 'rm -rf "$(dirname "$out")"' EXIT
fail() { echo "FAIL (experiment): $*"; exit 1; }
run() {
  BUILD_DIR=$build python3 "$src/deploy/experiment.py" --task point2d --algorithms tdm \
    --variant dense=algorithm=DDPG,relabel.tau_max=0,relabel.strategy=ROLLOUT,relabel.rollout_goal_fraction=1,optim.discount=0.99 \
    --seeds 0,1 --env-steps "${1:-300}" --eval-every 150 --jobs 2 --out "$out" --report-at 150,300 --set eval.episodes=3 \
    "${@:2}"
}
first=$(run) || fail "runner exit $?: $first"
for name in tdm_s0 tdm_s1 dense_s0 dense_s1; do
  [[ -f $out/$name/progress.csv ]] || fail "no $name/progress.csv"
  [[ $(tail -n 1 "$out/$name/progress.csv" | cut -d, -f1) == 300 ]] || fail "$name did not reach 300 steps"
done
# summary: 2 labels x 3 evaluation points (0, 150, 300), 2 seeds each
[[ $(grep -c "^tdm," "$out/summary.csv") == 3 ]] || fail "summary.csv: $(cat "$out/summary.csv")"
grep -q "^dense,300,2," "$out/summary.csv" || fail "summary.csv lacks dense at 300 over 2 seeds"
grep -q "| tdm | " "$out/summary.md" || fail "summary.md lacks the tdm row"
# point2d's windows (+-1k, from 0 at the earliest) end past the 300-step runs, and the summary says so
grep -q "The windows \[0k, 1.15k\], \[0k, 1.3k\] end past the runs' 300 and hold only the evaluations up to it; --env-steps 1300 fills them." "$out/summary.md" ||
  fail "summary.md does not name the cut windows: $(grep -o 'The window.*' "$out/summary.md")"
# the paired row: dense minus tdm, seed by seed, each seed's evaluations averaged over the window
# (point2d has no paper window: +-1k around 300 holds the evaluations at 0, 150 and 300)
want=$(python3 - "$out" <<'PY'
import csv, statistics, sys
def w(label, seed):
    rows = csv.DictReader(open(f"{sys.argv[1]}/{label}_s{seed}/progress.csv"))
    return statistics.mean(float(r["eval_final_distance_mean"]) for r in rows)
d = [w("dense", s) - w("tdm", s) for s in (0, 1)]
print(f"{statistics.mean(d):+.3f} ({statistics.stdev(d) / 2 ** 0.5:.3f})")
PY
)
got=$(grep "^| dense - tdm | " "$out/summary.md" | awk -F'|' '{gsub(/^ +| +$/, "", $4); print $4}')
[[ -n $want && $got == "$want" ]] || fail "paired row at 300: got '$got', want '$want'"
grep -q "^| tdm | .*, worst [0-9.]* (seed [01]) |" "$out/summary.md" || fail "summary.md lacks the SE / worst-seed row"
# every evaluation after 0: tdm's mean against dense's, step by step, from the runs' own rows
want=$(python3 - "$out" <<'PY'
import csv, sys
def mean_at(label):
    by = {}
    for seed in (0, 1):
        for r in csv.DictReader(open(f"{sys.argv[1]}/{label}_s{seed}/progress.csv")):
            by.setdefault(int(r["env_steps"]), []).append(float(r["eval_final_distance_mean"]))
    return {x: sum(v) / len(v) for x, v in by.items() if x > 0}
t, d = mean_at("tdm"), mean_at("dense")
behind = [f"{x} ({t[x]:.3f} against {d[x]:.3f})" for x in sorted(t) if not t[x] < d[x]]
print(f"- tdm below dense at {len(t) - len(behind)} of {len(t)} evaluations" + (f"; not at {', '.join(behind)}" if behind else ""))
PY
)
grep -qxF -- "$want" "$out/summary.md" || fail "every-evaluation line: want '$want', got '$(grep "^- tdm below" "$out/summary.md")'"
[[ $want == "- tdm below dense at "*" of 2 evaluations"* ]] || fail "every-evaluation line compares $want"
# --reference turns the comparison round: the same runs (all kept), dense against tdm
again=$(run 300 --reference dense) || fail "runner with --reference dense: exit $?: $again"
[[ $again == *"tdm_s0 already finished, kept"* ]] || fail "--reference reran a finished run: $again"
grep -q "^| tdm - dense | " "$out/summary.md" || fail "--reference dense: no 'tdm - dense' row: $(grep ' - ' "$out/summary.md")"
grep -q "^- dense below tdm at [0-9]* of 2 evaluations" "$out/summary.md" ||
  fail "--reference dense: every-evaluation line: $(grep '^- ' "$out/summary.md")"
bad=$(run 300 --reference nope 2>&1); code=$?
[[ $code == 2 && $bad == *"--reference nope: not a label"*"expected one of dense, tdm"* ]] ||
  fail "--reference nope: exit $code: $bad"
run >/dev/null || fail "runner exit $? rewriting the summary against tdm"
# each run folder holds one replay snapshot, named by its insert count
for name in tdm_s0 dense_s1; do
  snaps=$(cd "$out/$name" && ls replay.*snapshot)
  [[ $snaps =~ ^replay\.[0-9]+\.snapshot$ ]] || fail "$name snapshots: $snaps"
done
# the reader skips a garbled last line; a variant's value may hold commas; 2.5k is "2.5k"
python3 - "$src/deploy" "$out" <<'PY' || fail "runner helpers"
import os, shutil, sys
sys.path.insert(0, sys.argv[1])
import experiment as e
path = os.path.join(sys.argv[2], "garbled.csv")
shutil.copy(os.path.join(sys.argv[2], "tdm_s0", "progress.csv"), path)
rows = e.read_progress(path)
with open(path, "a") as f:
    f.write("450,999,9\n")              # cut short
    f.write(",".join(str(i) for i in range(40)) + "\n")  # too many fields
# compared as text: rows before the first update hold NaN health, and NaN != NaN
assert str(e.read_progress(path)) == str(rows), e.read_progress(path)[-1]
assert e.split_sets("critic.hidden=400,400,relabel.tau_max=5") == ["critic.hidden=400,400", "relabel.tau_max=5"]
assert e.step_label(2500) == "2.5k" and e.step_label(20000) == "20k" and e.step_label(500) == "500"
os.remove(path)
PY
# every evaluation row holds the distance over every step, and plot.py's median band reads it
python3 - "$src/deploy" "$out" <<'PY' || fail "eval_late_distance_mean"
import csv, os, sys, tempfile
sys.path.insert(0, sys.argv[1])
import plot
runs = [os.path.join(sys.argv[2], f"tdm_s{s}") for s in (0, 1)]
rows = [list(csv.DictReader(open(os.path.join(r, "progress.csv")))) for r in runs]
for r in rows[0] + rows[1]:
    v = float(r["eval_late_distance_mean"])
    assert 0 <= v < 10, r  # a distance, at every row (evaluations run at each)
path = os.path.join(tempfile.mkdtemp(), "band.dat")
assert plot.median_band(runs, "eval_late_distance_mean", path)
band = [list(map(float, l.split())) for l in open(path)]
assert len(band) == len(rows[0]), (band, len(rows[0]))
for (x, med, lo, hi), a, b in zip(band, rows[0], rows[1]):
    ys = sorted([float(a["eval_late_distance_mean"]), float(b["eval_late_distance_mean"])])
    assert x == float(a["env_steps"]) and lo == ys[0] and hi == ys[1] and med == ys[1], (x, med, lo, hi, ys)
PY
# refused: two runs in one folder, and no jobs
dup=$(run 300 --variant tdm=relabel.tau_max=2 2>&1); [[ $? == 2 ]] || fail "duplicate label not refused: $dup"
echo "$dup" | grep -q "may appear once" || fail "duplicate label message: $dup"
BUILD_DIR=$build python3 "$src/deploy/experiment.py" --task point2d --env-steps 10 --jobs 0 --out "$out" \
  > /dev/null 2>&1; [[ $? == 2 ]] || fail "--jobs 0 not refused"
# resume: nothing left to do
again=$(run) || fail "second run failed"
echo "$again" | grep -q " 0 run(s) to do" || fail "second run redid work: $again"
[[ $(echo "$again" | grep -c "already finished, kept") == 4 ]] || fail "second run did not keep the 4 runs: $again"
# extend: 450 steps continue every run from its 300-step checkpoint; a --set run.threads wins
# over the runner's one thread per run at --jobs 2
longer=$(run 450 --set run.threads=2) || fail "extending failed: $longer"
[[ $(echo "$longer" | grep -c "resumes from its checkpoint (progress at 300 env steps)") == 4 ]] ||
  fail "the runs did not resume: $longer"
for name in tdm_s0 dense_s1; do
  grep -q "resumed from" "$out/$name/train.log" || fail "$name did not resume"
  grep "training " "$out/$name/train.log" | tail -n 1 | grep -q " 2 thread(s)" ||
    fail "$name: --set run.threads=2 was not applied: $(grep "training " "$out/$name/train.log" | tail -n 1)"
  [[ $(cut -d, -f1 "$out/$name/progress.csv" | tail -n +2 | tr '\n' ' ') == "0 150 300 450 " ]] ||
    fail "$name progress rows: $(cut -d, -f1 "$out/$name/progress.csv" | tr '\n' ' ')"
done
# one wall-time row per leg: 4 first legs, then 4 extensions from 300 to 450, all exit 0
[[ $(head -n 1 "$out/wall_times.csv") == "run,from_env_steps,to_env_steps,wall_s,exit" ]] ||
  fail "wall_times.csv header: $(head -n 1 "$out/wall_times.csv")"
[[ $(grep -c ",0,300,.*,0$" "$out/wall_times.csv") == 4 && $(grep -c ",300,450,.*,0$" "$out/wall_times.csv") == 4 ]] ||
  fail "wall_times.csv legs: $(cat "$out/wall_times.csv")"
# a resume whose config changed is refused by tdm-train, and the runner says why, naming the
# field, the value asked for and the checkpoint's; the run is left as it was
before=$(md5sum < "$out/tdm_s0/progress.csv")
changed=$(BUILD_DIR=$build python3 "$src/deploy/experiment.py" --task point2d --algorithms tdm --seeds 0 \
  --env-steps 600 --eval-every 150 --out "$out" --set eval.episodes=3 --set planner.constraint_weight=0.5 2>&1)
echo "$changed" | grep -q "tdm_s0 FAILED (exit 2): .*the config differs from the checkpoint's.*constraint_weight: 0.5.*(expected '  constraint_weight: 0')" ||
  fail "changed-config resume: $changed"
[[ $(md5sum < "$out/tdm_s0/progress.csv") == "$before" ]] || fail "the refused resume changed tdm_s0's progress.csv"
# a run with a checkpoint and no snapshot (an older tdm-train) is not overwritten
stuck=$(dirname "$out")/stuck
mkdir -p "$stuck" && cp -r "$out/tdm_s0" "$stuck/" && rm -f "$stuck"/tdm_s0/replay.*snapshot
before=$(md5sum < "$stuck/tdm_s0/progress.csv")
refused=$(BUILD_DIR=$build python3 "$src/deploy/experiment.py" --task point2d --algorithms tdm --seeds 0 \
  --env-steps 600 --eval-every 150 --out "$stuck" 2>&1); [[ $? == 2 ]] || fail "stuck run not refused: $refused"
echo "$refused" | grep -q "no replay snapshot" || fail "stuck run message: $refused"
[[ $(md5sum < "$stuck/tdm_s0/progress.csv") == "$before" ]] || fail "the stuck run's progress.csv changed"
if command -v gnuplot >/dev/null; then
  python3 "$src/deploy/plot.py" "$out" --png "$out/curves.png" > /dev/null || fail "plot failed"
  [[ -s $out/curves.png ]] || fail "no PNG"
  [[ $(head -c 4 "$out/curves.png" | od -An -c | tr -d ' ') == *PNG* ]] || fail "not a PNG"
  # and straight from run folders, one curve each
  python3 "$src/deploy/plot.py" "$out/tdm_s0" "$out/tdm_s1" --png "$out/runs.png" > /dev/null ||
    fail "plot of run folders failed"
  [[ -s $out/runs.png ]] || fail "no PNG from run folders"
  # the health grid, with the distance over every step dashed beside the final one
  python3 "$src/deploy/plot.py" "$out" --health "$out/health.png" --png "$out/curves2.png" > /dev/null ||
    fail "plot --health failed"
  [[ $(head -c 4 "$out/health.png" | od -An -c | tr -d ' ') == *PNG* ]] || fail "--health wrote no PNG"
  # a filmstrip of one episode of a trained run under the curve: the PNG grows by a row
  if command -v ffmpeg >/dev/null; then
    BUILD_DIR=$build python3 "$src/deploy/plot.py" "$out" --png "$out/strip.png" --filmstrip "$out/tdm_s0" \
      > /dev/null || fail "plot --filmstrip failed"
    png_height() { python3 -c "import struct,sys; d=open(sys.argv[1],'rb').read(24); print(struct.unpack('>I', d[20:24])[0])" "$1"; }
    (($(png_height "$out/strip.png") > $(png_height "$out/curves.png") + 100)) ||
      fail "the filmstrip PNG is $(png_height "$out/strip.png") px high, the curve alone $(png_height "$out/curves.png")"
  fi
fi
echo "PASS (experiment): 4 runs, summary, resume, extend$(command -v gnuplot >/dev/null && echo ', plot')"
