"""A tdm task with gymnasium's API (gymnasium itself is not needed): reset(seed, options) ->
(obs, info); step(action) -> (obs, reward, terminated, truncated, info); observation_space and
action_space; close(). Every task is goal-conditioned, so observations are dicts as in
gymnasium-robotics' goal environments:

    env = tdm.make_env("point2d")
    obs, info = env.reset(seed=0)          # obs["observation"], obs["achieved_goal"], obs["desired_goal"]
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
    print(info["distance"])                # the task metric's distance to the goal

Actions are normalised to [-1, 1] (the task maps them onto its actuators). The goal is drawn
from the task's own distribution at reset, or given with reset(options={"goal": g}).
With render_mode="rgb_array", render() returns the current state as a height x width x 3 uint8
frame, drawn by MuJoCo offscreen on EGL (no display needed; Debian: libegl-mesa0 and
libgl1-mesa-dri), goal markers included. render_width / render_height (default 480 x 360, even,
at most 640 x 480) set its size.
"""
import numpy as np

from ._tdm import Env
from .spaces import Box, Dict


class GoalEnv:
    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, name, render_mode=None, horizon=0, render_width=480, render_height=360):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")
        self.render_mode = render_mode
        self.render_width, self.render_height = int(render_width), int(render_height)
        self._env = Env(name, horizon)
        spec = self._env.spec
        self.spec = spec
        self._goal_indices = np.asarray(spec["goal_indices"], dtype=np.int64)
        bound = np.asarray(spec["observation_bound"], dtype=np.float32)
        if bound.shape != (spec["observation_dim"],):
            bound = np.full(spec["observation_dim"], np.inf, dtype=np.float32)
        goal_bound = bound[self._goal_indices]
        self.action_space = Box(-1.0, 1.0, (spec["action_dim"],), np.float32)
        self.observation_space = Dict({
            "observation": Box(-bound, bound, (spec["observation_dim"],), np.float32),
            "achieved_goal": Box(-goal_bound, goal_bound, (spec["goal_dim"],), np.float32),
            "desired_goal": Box(-goal_bound, goal_bound, (spec["goal_dim"],), np.float32),
        })
        self._rng = np.random.default_rng()
        self._goal = None
        self._steps = 0

    def _obs(self, observation):
        observation = np.asarray(observation, dtype=np.float32)
        return {"observation": observation, "achieved_goal": observation[self._goal_indices].copy(),
                "desired_goal": self._goal.copy()}

    def reset(self, seed=None, options=None):
        """A new episode. `seed` reseeds the env's random stream (as gymnasium's reset); the
        goal is options["goal"] if given, else drawn from the task."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
            self.action_space.seed(seed)
        options = options or {}
        observation = self._env.reset(seed=int(self._rng.integers(2**63)))
        if "goal" in options:
            goal = np.asarray(options["goal"], dtype=np.float32)
            if goal.shape != (self.spec["goal_dim"],):
                raise ValueError(f"options['goal']: shape {goal.shape}, expected ({self.spec['goal_dim']},)")
        else:
            goal = np.asarray(self._env.sample_goal(seed=int(self._rng.integers(2**63))), dtype=np.float32)
        self._env.set_goal(goal)
        self._goal = goal
        self._steps = 0
        obs = self._obs(observation)
        return obs, {"distance": self.distance(obs)}

    def step(self, action):
        if self._goal is None:
            raise RuntimeError("step() before reset()")
        observation, reward, terminated, truncated, info = self._env.step(np.asarray(action, dtype=np.float32))
        self._steps += 1
        obs = self._obs(observation)
        info = dict(info)
        info["distance"] = self.distance(obs)
        return obs, float(reward), bool(terminated), bool(truncated), info

    def distance(self, obs):
        """The task metric's distance from obs["observation"] to the goal (what the paper plots
        at an episode's last step)."""
        return float(self._env.final_distance(obs["observation"], self._goal))

    def render(self):
        """The current state as a height x width x 3 uint8 frame (render_mode="rgb_array"), or
        None when the env was made without a render mode (as gymnasium's)."""
        if self.render_mode is None:
            return None
        return self._env.render(self.render_width, self.render_height)

    def close(self):
        self._env = None

    @property
    def unwrapped(self):
        return self
