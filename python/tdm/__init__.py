"""tdm from Python: the signed LCM bus, the message types, lcm-logger logs, trained runs, tasks.

    import tdm
    bus = tdm.Bus("udpm://239.255.76.67:7667?ttl=0", key="runs/point2d/run.key")
    bus.subscribe("TDM_STATS_.*", lambda channel, data: print(channel, tdm.lcmtypes.lcmt_node_stats.decode(data).env_steps))
    while True:
        bus.handle_timeout(1000)

    run = tdm.load_run("runs/point2d")           # a run folder: config.pbtxt + checkpoint.pb
    env = tdm.make_env(run.spec["name"])
    obs = env.reset(seed=0); goal = env.sample_goal(seed=1); env.set_goal(goal)
    action = run.act(obs, goal, tau=0)           # rows of numpy arrays in, rows out
    predicted = run.f(obs, action, goal, tau=5)  # the TDM's f(s, a, g, tau)

Bus keeps lcm-python's method names (publish, subscribe, handle, handle_timeout); subscribe takes
a channel name or PREFIX.* (each node's stats are on TDM_STATS_<node>); a message
that fails authentication or comes from another run never reaches a handler and is counted
in bus.drops().
"""
from ._tdm import Bus, Env, Run, __version__, task_names
from . import lcmtypes
from .eventlog import EventLog, Event

__all__ = ["Bus", "Env", "Run", "EventLog", "Event", "lcmtypes", "load_run", "make_env", "task_names",
           "__version__"]


def load_run(path):
    """The trained run in folder `path` (its config.pbtxt and checkpoint.pb)."""
    return Run(str(path))


def make_env(name, horizon=0):
    """Task `name` (see task_names()); horizon 0 keeps the task's own."""
    return Env(name, horizon)
