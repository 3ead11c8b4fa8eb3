"""tdm from Python: the signed LCM bus, the message types, lcm-logger logs, trained runs, tasks.

    import tdm
    bus = tdm.Bus("udpm://239.255.76.67:7667?ttl=0", key="runs/point2d/run.key")
    bus.subscribe("TDM_STATS_.*", lambda channel, data: print(channel, tdm.lcmtypes.lcmt_node_stats.decode(data).env_steps))
    while True:
        bus.handle_timeout(1000)

    run = tdm.load_run("runs/point2d")           # a run folder: config.pbtxt + checkpoint.pb
    env = tdm.make_env("point2d")                # gymnasium's API (tdm/gym.py)
    obs, info = env.reset(seed=0)                # obs: observation, achieved_goal, desired_goal
    action = run.act(obs["observation"], obs["desired_goal"], tau=5)   # numpy rows in, rows out
    obs, reward, terminated, truncated, info = env.step(action)
    predicted = run.f(obs["observation"], action, obs["desired_goal"], tau=5)  # the TDM's f(s, a, g, tau)

tdm.Env(name) is the task itself as the actors step it (reset(seed) -> obs, sample_goal,
set_goal, step, final_distance), for code that wants no wrapper.

Bus keeps lcm-python's method names (publish, subscribe, handle, handle_timeout); subscribe takes
a regex that must match the whole channel name, as lcm-python's does (each node's stats are on
TDM_STATS_<node>: "TDM_STATS_.*"), and returns a Subscription whose unsubscribe() ends it. A
message that fails authentication never reaches a handler and is counted in bus.drops().
"""
from ._tdm import Bus, Env, Run, Subscription, __version__, task_names
from . import lcmtypes
from .eventlog import EventLog, Event
from .gym import GoalEnv
from . import spaces

__all__ = ["Bus", "Env", "GoalEnv", "Run", "Subscription", "EventLog", "Event", "lcmtypes", "load_run", "make_env", "spaces",
           "task_names", "__version__"]


def load_run(path):
    """The trained run in folder `path` (its config.pbtxt and checkpoint.pb)."""
    return Run(str(path))


def make_env(name, render_mode=None, horizon=0, **render_size):
    """Task `name` (see task_names()) with gymnasium's API (tdm.gym.GoalEnv); horizon 0 keeps
    the task's own. render_mode="rgb_array" makes render() return frames (render_width,
    render_height)."""
    return GoalEnv(name, render_mode=render_mode, horizon=horizon, **render_size)
