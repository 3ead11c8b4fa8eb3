#!/usr/bin/env bash
# tdm-eval end to end on point2d runs of each kind: a TDM run in two modes with --trace, a
# model-free baseline with its policy (and a TDM mode refused, naming what is expected), and
# a model-based run through the dynamics model in its checkpoint, and a video of a TDM run.
#   eval_test.sh BUILD_DIR SOURCE_DIR
set -uo pipefail
build=$1 src=$2
out=$(mktemp -d /tmp/tdm_eval_XXXX)
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL (eval): $*"; exit 1; }
train() {  # NAME STEPS OVERRIDES...
  local name=$1 steps=$2; shift 2
  local sets=(--set "run.output_dir=$out" --set "run.name=$name" --set "run.env_steps=$steps" --set eval.every_env_steps=0)
  for s in "$@"; do sets+=(--set "$s"); done
  "$build/apps/tdm-train" --config "$src/deploy/configs/point2d.pbtxt" "${sets[@]}" --log-level warn ||
    fail "tdm-train $name exit $?"
}
evaluate() { "$build/apps/tdm-eval" --run "$out/$1" --episodes 3 --set planner.threads=1 "${@:2}" 2>&1; }

train tdm 200
train ddpg 200 algorithm=DDPG relabel.tau_max=0 relabel.strategy=ROLLOUT relabel.rollout_goal_fraction=1 optim.discount=0.99
train mb 600 algorithm=MODEL_BASED relabel.tau_max=0 control.mode=MODEL_BASED eval_control.mode=MODEL_BASED \
  updates_per_env_step=1 planner.model_sequences=64 planner.threads=1

got=$(evaluate tdm --modes direct,goal_sampling --trace "$out/trace.csv") || fail "tdm run: $got"
[[ $(echo "$got" | grep -c "^mode=") == 2 ]] || fail "tdm run, two modes expected: $got"
[[ $(head -n 1 "$out/trace.csv") == mode,episode,step,tau,stage,reached_0,reached_1,goal_0,goal_1,distance,obs_0,obs_1,obs_2,obs_3 ]] ||
  fail "trace header: $(head -n 1 "$out/trace.csv")"
# 2 modes x 3 episodes x 25 steps (point2d has no terminal)
[[ $(tail -n +2 "$out/trace.csv" | wc -l) == 150 ]] || fail "trace rows: $(tail -n +2 "$out/trace.csv" | wc -l)"
# the observation columns are the state after the step: point2d's goal is its position (obs 0-1)
python3 -c 'import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
assert all(len(r) == len(rows[0]) for r in rows), "ragged rows"
for r in csv.DictReader(open(sys.argv[1])):
    assert r["obs_0"] == r["reached_0"] and r["obs_1"] == r["reached_1"], r' "$out/trace.csv" ||
  fail "trace observation columns disagree with the reached position"
# deploy/tools/trace_bins.py reads the trace back: the direct mode's 3 final distances, binned by
# the goal's x in two bins that split them, average to tdm-eval's own mean, and the bins' shares
# of the mean add up to it
direct_mean=$(echo "$got" | sed -n 's/^mode=direct episodes=3 final_distance mean=\([0-9.]*\).*/\1/p')
[[ -n $direct_mean ]] || fail "no direct mean in: $got"
split=$(python3 -c 'import csv, sys
last = {r["episode"]: float(r["goal_0"]) for r in csv.DictReader(open(sys.argv[1])) if r["mode"] == "direct"}
v = sorted(last.values()); print(f"{(v[0] + v[1]) / 2:.9g}")' "$out/trace.csv")
bins=$(python3 "$src/deploy/tools/trace_bins.py" --mode direct --column goal_0 --edges="-1e9,$split,1e9" "$out/trace.csv") ||
  fail "trace_bins: $bins"
echo "$bins" | grep -q "^1 trace(s), 3 episodes, mean final distance " || fail "trace_bins head: $bins"
python3 - "$direct_mean" <<PY || fail "trace_bins disagrees with tdm-eval ($direct_mean): $bins"
import sys
lines = '''$bins'''.splitlines()
mean = float(lines[0].rsplit("mean final distance ", 1)[1].split(",")[0])
rows = [l.split("|") for l in lines[3:] if l.startswith("| [")]
assert len(rows) == 2, rows
assert sum(int(r[5].split(" of ")[1]) for r in rows) == 3, rows
assert abs(mean - float(sys.argv[1])) < 2e-3, (mean, sys.argv[1])
assert abs(sum(float(r[4]) for r in rows) - mean) < 3e-3, (rows, mean)
PY
# the late distance that tdm-eval prints is the trace's: each episode's mean over the second
# half of its steps, then the mean over episodes
step_mean=$(echo "$got" | sed -n 's/^mode=direct episodes=3 .* late_distance mean=\([0-9.]*\).*/\1/p')
[[ -n $step_mean ]] || fail "no direct late_distance in: $got"
python3 - "$out/trace.csv" "$step_mean" <<'PY' || fail "late_distance $step_mean disagrees with the trace"
import csv, sys
eps = {}
for r in csv.DictReader(open(sys.argv[1])):
    if r["mode"] == "direct":
        eps.setdefault(r["episode"], []).append(float(r["distance"]))
want = sum(sum(d[len(d) // 2:]) / len(d[len(d) // 2:]) for d in eps.values()) / len(eps)
assert len(eps) == 3 and abs(want - float(sys.argv[2])) < 2e-4, (want, sys.argv[2])
PY
# deploy/tools/trace_tau.py groups the direct mode's steps from step 5 by their tau: each tau's
# count and mean distance are the trace's own, and a negative --from-step is refused
taus=$(python3 "$src/deploy/tools/trace_tau.py" --mode direct --from-step 5 "$out/trace.csv") || fail "trace_tau: $taus"
python3 - "$out/trace.csv" <<PY || fail "trace_tau disagrees with the trace: $taus"
import csv, sys
want = {}
for r in csv.DictReader(open(sys.argv[1])):
    if r["mode"] == "direct" and int(r["step"]) >= 5:
        want.setdefault(int(r["tau"]), []).append(float(r["distance"]))
lines = '''$taus'''.splitlines()
assert lines[0].startswith(f"1 trace(s), {sum(map(len, want.values()))} steps from step 5, "), lines[0]
rows = {int(l.split("|")[1]): l.split("|") for l in lines[3:]}
assert sorted(rows) == sorted(want) and len(want) > 1, (sorted(rows), sorted(want))
for tau, ds in want.items():
    assert int(rows[tau][2]) == len(ds), (tau, rows[tau], len(ds))
    assert abs(float(rows[tau][3]) - sum(ds) / len(ds)) < 6e-4, (tau, rows[tau], sum(ds) / len(ds))
PY
refused=$(python3 "$src/deploy/tools/trace_tau.py" --from-step -1 "$out/trace.csv" 2>&1); rc=$?
((rc == 2)) && [[ $refused == *"--from-step: -1 (expected >= 0)"* ]] || fail "trace_tau and --from-step -1: $rc $refused"

got=$(evaluate ddpg --modes direct) || fail "ddpg direct: $got"
echo "$got" | grep -q "^mode=direct episodes=3 final_distance mean=" || fail "ddpg direct: $got"
got=$(evaluate ddpg --modes goal_sampling)
[[ $? == 2 ]] || fail "ddpg goal_sampling should be refused with exit 2: $got"
echo "$got" | grep -q "mode goal_sampling cannot evaluate this model-free baseline run (expected direct)" ||
  fail "ddpg goal_sampling message: $got"

# a NORM critic (Q = -|f|) predicts no state: direct evaluates, a planning mode is refused by name
train norm 200 critic_structure=NORM
got=$(evaluate norm --modes direct) || fail "norm direct: $got"
echo "$got" | grep -q "^mode=direct episodes=3 final_distance mean=" || fail "norm direct: $got"
got=$(evaluate norm --modes direct,goal_sampling)
[[ $? == 2 ]] || fail "norm goal_sampling should be refused with exit 2: $got"
echo "$got" | grep -q "mode goal_sampling cannot evaluate this run: its critic_structure is NORM" ||
  fail "norm goal_sampling message: $got"

got=$(evaluate mb --modes model_based) || fail "model-based: $got"
echo "$got" | grep -q "^mode=model_based episodes=3 final_distance mean=" || fail "model-based: $got"
# --set takes planner.* and the tau schedule only, with the config's own names and ranges
got=$(evaluate tdm --modes goal_sampling --set planner.num_candidates=64) || fail "--set planner.num_candidates: $got"
got=$(evaluate tdm --modes direct --set run.env_steps=5)
[[ $? == 2 ]] || fail "--set run.env_steps should be refused with exit 2: $got"
echo "$got" | grep -q "tdm-eval takes planner.\*, eval_control.rollout_tau_max and eval.tau_one_step_lag only" ||
  fail "--set run.env_steps message: $got"
# and the evaluation's tau schedule: tau 0 at every step, or the authors' one-step lag
got=$(evaluate tdm --modes direct --set eval_control.rollout_tau_max=0 --trace "$out/tau0.csv") || fail "tau 0: $got"
[[ $(tail -n +2 "$out/tau0.csv" | cut -d, -f4 | sort -u) == 0 ]] || fail "rollout_tau_max=0 left taus $(tail -n +2 "$out/tau0.csv" | cut -d, -f4 | sort -u | tr '\n' ' ')"
got=$(evaluate tdm --modes direct --set eval.tau_one_step_lag=true --trace "$out/lag.csv") || fail "lag: $got"
[[ $(awk -F, '$2 == 0 && $3 < 3 {printf "%s ", $4}' "$out/lag.csv") == "10 10 9 " ]] ||
  fail "the lag's first taus: $(awk -F, '$2 == 0 && $3 < 3 {printf "%s ", $4}' "$out/lag.csv")"
got=$(evaluate tdm --modes direct --set eval_control.rollout_tau_max=11)
[[ $? == 2 ]] || fail "--set eval_control.rollout_tau_max=11 should be refused with exit 2: $got"
echo "$got" | grep -q "eval_control.rollout_tau_max: 11" || fail "--set eval_control.rollout_tau_max=11 message: $got"
got=$(evaluate tdm --modes direct --set planner.threads=7)
[[ $? == 2 ]] || fail "--set planner.threads=7 should be refused with exit 2: $got"
echo "$got" | grep -q "planner.threads: 7" || fail "--set planner.threads=7 message: $got"
# --video: MuJoCo offscreen (EGL) through ffmpeg; the file decodes, one frame per step, frames change
got=$(evaluate tdm --modes direct --episodes 2 --video "$out/eval.mp4" --video-size 320x240) || fail "--video: $got"
echo "$got" | grep -q "^video=$out/eval.mp4 frames=50 size=320x240" || fail "--video line: $got"
probe=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames,width,height \
  -of csv=p=0 "$out/eval.mp4") || fail "ffprobe cannot read the video: $probe"
[[ $probe == "320,240,50" ]] || fail "the video is $probe, expected 320,240,50 (width, height, frames)"
distinct=$(ffmpeg -v error -i "$out/eval.mp4" -f framemd5 - | grep -v '^#' | awk -F, '{print $NF}' | sort -u | wc -l)
((distinct > 10)) || fail "only $distinct distinct frames of 50: the video does not move"
got=$(evaluate tdm --modes direct --video "$out/bad.mp4" --video-size 333x240)
[[ $? == 2 ]] || fail "--video-size 333x240 should be refused with exit 2: $got"
echo "$got" | grep -q "expected even sizes" || fail "--video-size message: $got"
echo "PASS (eval): tdm modes + trace (and trace_bins.py, trace_tau.py on it), ddpg direct and refusal, NORM refusal, model-based MPC, --set planner.*, --video"
