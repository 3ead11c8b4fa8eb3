# Writes the baseline configs (DDPG, DDPG-sparse, HER) of a task from its TDM config:
#   python3 deploy/tools/make_baseline_configs.py TASK SPARSE_THRESHOLD UNIT
#   e.g. python3 deploy/tools/make_baseline_configs.py reacher7dof 0.05 m
import re, sys
task = sys.argv[1]          # reacher7dof | pusher2d
thr = sys.argv[2]           # sparse threshold, metric units
unit = sys.argv[3]          # text for the comment
base = open(f'deploy/configs/{task}.pbtxt').read()
body = base[base.index('task {'):]
def setf(text, block, field, value, comment):
    c = ('  # ' + comment) if comment else ''
    if block:
        start = text.index(block + ' {'); end = text.index('\n}', start)
        seg = text[start:end]
        seg2, n = re.subn(r'(\n\s+%s:)\s*[^\n#]*(#[^\n]*)?(\n\s{8,}#[^\n]*)*' % field, lambda m: '%s %s%s' % (m.group(1), value, c), seg, count=1)
        assert n == 1, (block, field)
        return text[:start] + seg2 + text[end:]
    text2, n = re.subn(r'(^|\n)(%s:)\s*[^\n#]*(#[^\n]*)?(\n\s{8,}#[^\n]*)*' % field, lambda m: '%s%s %s%s' % (m.group(1), m.group(2), value, c), text, count=1)
    assert n == 1, field
    return text2
common = [('relabel', 'tau_max', '0', 'baselines have no horizon input'),
          ('optim', 'batch_size', '128', 'appendix A: 128'),
          ('optim', 'discount', '0.99', 'not published; rlkit DDPG default'),
          ('optim', 'reward_scale', '1', 'grid-searched in the paper, the choice not published'),
          ('optim', 'target_update', 'POLYAK', 'appendix A: soft target networks for every baseline'),
          ('critic', 'activation', 'RELU', 'appendix A: ReLU hidden layers'),
          ('control', 'mode', 'DIRECT', 'baselines act with their policy'),
          ('eval_control', 'mode', 'DIRECT', 'baselines act with their policy')]
sparse = [('optim', 'polyak', '0.95', 'appendix A: 0.95 for HER and DDPG-sparse'),
          ('optim', 'policy_pre_activation_weight', '0.01', 'appendix A: pre-tanh penalty, from the {0, 0.01, 1} grid'),
          ('optim', 'sparse_reward_threshold', thr, f'[{unit}] reward 0 within, else -1 (not published)')]
variants = {
    'ddpg': ('DDPG', 'DDPG with the dense task reward (minus the task metric)', [
        (None, 'algorithm', 'DDPG', 'dense task reward on the metric, rollout goals'),
        ('relabel', 'strategy', 'ROLLOUT', 'DDPG keeps the rollout goal'),
        ('relabel', 'rollout_goal_fraction', '1', ''),
        ('optim', 'polyak', '0.999', 'appendix A: 0.999 for DDPG'),
        (None, 'updates_per_env_step', '5', 'from the {1, 5, 10} grid; baselines did not benefit from more')] + common),
    'ddpg_sparse': ('DDPG_SPARSE', 'DDPG with the sparse reward of HER, without relabelling', [
        (None, 'algorithm', 'DDPG_SPARSE', 'sparse reward, rollout goals'),
        ('relabel', 'strategy', 'ROLLOUT', ''),
        ('relabel', 'rollout_goal_fraction', '1', ''),
        (None, 'updates_per_env_step', '5', 'from the {1, 5, 10} grid')] + common + sparse),
    'her': ('HER', 'HER: the sparse reward with future (hindsight) goals', [
        (None, 'algorithm', 'HER', 'sparse reward, hindsight goals'),
        ('relabel', 'strategy', 'FUTURE', 'future goals, k = 4: 80% relabelled'),
        ('relabel', 'rollout_goal_fraction', '0.2', ''),
        (None, 'updates_per_env_step', '10', 'HER did benefit from larger I (appendix A)')] + common + sparse),
    'model_based': ('MODEL_BASED', 'The model-based baseline: a delta-state dynamics MLP (2x300 ReLU) trained one\n# step per env step on batch 128, MPC with 512 random action sequences x 15 steps', [
        (None, 'algorithm', 'MODEL_BASED', 'dynamics MLP + random-shooting MPC'),
        ('relabel', 'strategy', 'ROLLOUT', 'goals are not used by the dynamics'),
        ('relabel', 'rollout_goal_fraction', '1', ''),
        ('relabel', 'tau_max', '0', 'no horizon input'),
        ('optim', 'batch_size', '128', 'appendix A: 128'),
        ('optim', 'loss', 'MSE', 'appendix A: the dynamics regress with MSE'),
        ('optim', 'dynamics_normalization_episodes', '20', 'appendix A: twenty rollouts for the statistics'),
        ('critic', 'activation', 'RELU', 'the dynamics MLP (it takes the critic block\'s widths): ReLU'),
        (None, 'updates_per_env_step', '1', 'appendix A: one gradient step per observed state'),
        ('control', 'mode', 'MODEL_BASED', 'MPC through the learned model, OU noise on top'),
        ('eval_control', 'mode', 'MODEL_BASED', '')]),
}
for name, (algo, desc, edits) in variants.items():
    text = body
    for block, field, value, comment in edits:
        text = setf(text, block, field, value, comment)
    text = re.sub(r'(\nrun \{\n  name: )"%s"' % task, r'\1"%s_%s"' % (task, name), text, count=1)
    header = f'''# tdm: the {algo} baseline on {task} (Fig. 2), in the same learner as TDM.
# {desc}.
# Derived from {task}.pbtxt by deploy/tools/make_baseline_configs.py; the fields that differ
# carry their reason. Paper appendix A: batch 128, polyak 0.999 DDPG / 0.95 HER and
# DDPG-sparse, the pre-tanh penalty for the sparse ones, lr 1e-3 / 1e-4, 2x300 ReLU. Not published: the
# discount (0.99 here) and the sparse threshold; the reward scale and I were grid-searched
# per task ({{0.01, 1, 100, 10000}} x {{1, 5, 10}}) and the chosen values are not known.
'''
    open(f'deploy/configs/{task}_{name}.pbtxt', 'w').write(header + '\n' + text)
    print('wrote', f'deploy/configs/{task}_{name}.pbtxt')
