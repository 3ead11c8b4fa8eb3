"""The Python package against the real C++ core: the signed bus over memq:// (and udpm where
a multicast route exists), the generated message types, an lcm-logger log, a run trained by
tdm-train, and the tasks. Run with PYTHONPATH=build/python and TDM_BUILD_DIR=build."""
import math
import os
import struct
import subprocess

import numpy as np
import pytest

import tdm

BUILD = os.environ.get("TDM_BUILD_DIR", "build")
SOURCE = os.environ.get("TDM_SOURCE_DIR", ".")


def keygen(path):
    subprocess.run([os.path.join(BUILD, "apps", "tdm-keygen"), str(path)], check=True, capture_output=True)
    return str(path)


def control(run_id, budget):
    m = tdm.lcmtypes.lcmt_learner_control()
    m.run_id, m.sender, m.step_budget, m.env_steps_received = run_id, "learner", budget, 3
    return m.encode()


def test_signed_messages_reach_handlers_decoded(tmp_path):
    key = keygen(tmp_path / "run.key")
    bus = tdm.Bus("memq://", key=key)
    got = []
    bus.subscribe("TDM_CONTROL", lambda channel, data: got.append((channel, tdm.lcmtypes.lcmt_learner_control.decode(data))))
    bus.publish("TDM_CONTROL", control("my-run", 1234))
    while bus.handle_timeout(50) > 0:
        pass
    assert len(got) == 1
    channel, message = got[0]
    assert channel == "TDM_CONTROL" and message.step_budget == 1234 and message.run_id == "my-run"
    assert bus.drops() == {}


def test_subscribe_takes_a_regex_and_returns_a_subscription(tmp_path):
    bus = tdm.Bus("memq://", key=keygen(tmp_path / "run.key"))
    stats, control_like, exact = [], [], []
    all_stats = bus.subscribe("TDM_STATS_.*", lambda c, d: stats.append(c))
    bus.subscribe("TDM_C.NTROL", lambda c, d: control_like.append(c))
    one = bus.subscribe("TDM_CONTROL", lambda c, d: exact.append(c))
    assert one.channel == "TDM_CONTROL"

    def pump():
        while bus.handle_timeout(20) > 0:
            pass

    for channel in ("TDM_STATS_actor_0", "TDM_STATS_learner", "TDM_CONTROL", "TDM_WEIGHTS"):
        bus.publish(channel, control("r", 1))
    pump()
    assert sorted(stats) == ["TDM_STATS_actor_0", "TDM_STATS_learner"]
    assert control_like == ["TDM_CONTROL"] and exact == ["TDM_CONTROL"]
    assert bus.drops() == {}, "two subscriptions on one channel: the message is checked once"
    one.unsubscribe()
    one.unsubscribe()  # a second time does nothing
    all_stats.unsubscribe()
    bus.publish("TDM_CONTROL", control("r", 2))
    bus.publish("TDM_STATS_actor_0", control("r", 2))
    pump()
    assert exact == ["TDM_CONTROL"] and len(stats) == 2, "unsubscribed handlers hear nothing more"
    assert control_like == ["TDM_CONTROL", "TDM_CONTROL"]
    with pytest.raises(ValueError, match="not a regex"):
        bus.subscribe("TDM_(", lambda c, d: None)


def test_another_keys_messages_are_dropped_and_counted(tmp_path):
    # two buses on one in-process LCM would be one provider per Bus here, so test across keys
    # over udpm when it can run; over memq check the unsigned path instead
    key = keygen(tmp_path / "run.key")
    insecure = tdm.Bus("memq://", insecure=True)
    got = []
    insecure.subscribe("TDM_CONTROL", lambda c, d: got.append(d))
    insecure.publish("TDM_CONTROL", control("r", 1))
    while insecure.handle_timeout(50) > 0:
        pass
    assert len(got) == 1  # --insecure passes messages through unsigned
    with pytest.raises(ValueError, match="no key"):
        tdm.Bus("memq://")
    with pytest.raises(ValueError, match="insecure=True with a key"):
        tdm.Bus("memq://", key=key, insecure=True)
    with pytest.raises(ValueError):
        tdm.Bus("memq://", key=str(tmp_path / "missing.key"))


def multicast_route():
    return subprocess.run(["ip", "route", "get", "239.255.76.67"], capture_output=True).returncode == 0


@pytest.mark.skipif(not multicast_route(), reason="no route for multicast; add one with: sudo ip route add 224.0.0.0/4 dev lo")
def test_udpm_a_forger_without_the_key_is_dropped(tmp_path):
    url = "udpm://239.255.76.67:7682?ttl=0"
    listener = tdm.Bus(url, key=keygen(tmp_path / "run.key"), sender="listener")
    sender = tdm.Bus(url, key=keygen(tmp_path / "other.key"), sender="forger")
    got = []
    listener.subscribe("TDM_CONTROL", lambda c, d: got.append(d))
    sender.publish("TDM_CONTROL", control("my-run", 7))
    for _ in range(20):
        listener.handle_timeout(50)
    assert got == []
    assert listener.drops().get("TDM_CONTROL/auth_bad_tag") == 1


def test_event_log_reads_lcm_logger_files(tmp_path):
    path = tmp_path / "run.lcmlog"
    payloads = [(b"TDM_CONTROL", control("my-run", 10 + i)) for i in range(3)]
    with open(path, "wb") as f:
        for i, (channel, data) in enumerate(payloads):
            f.write(struct.pack(">IqqII", 0xEDA1DA01, i, 1000 + i, len(channel), len(data)) + channel + data)
        f.write(struct.pack(">IqqII", 0xEDA1DA01, 3, 2000, 11, 500) + b"TDM_CONTROL" + b"\x00" * 10)  # cut short
    events = list(tdm.EventLog(str(path)))
    assert [e.eventnum for e in events] == [0, 1, 2]
    assert [tdm.lcmtypes.lcmt_learner_control.decode(e.data).step_budget for e in events] == [10, 11, 12]
    assert events[1].timestamp == 1001 and events[1].channel == "TDM_CONTROL"
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(b"\x00" * 40)
    with pytest.raises(ValueError, match="offset 0"):
        list(tdm.EventLog(str(bad)))


def test_pusher2d_shaped_steps_with_its_shaped_reward():
    env = tdm.Env("pusher2d_shaped")
    spec = env.spec
    assert spec["goal_indices"] == [8, 9] and spec["shaped_reward"]["hand_indices"] == [6, 7]
    assert spec["model_fingerprint"].startswith("mjb-fnv1a64:")
    assert "shaped_reward" not in tdm.Env("pusher2d").spec
    obs = env.reset(seed=1)
    goal = env.sample_goal(seed=2)
    env.set_goal(goal)
    obs, reward, _, _, _ = env.step(np.zeros(3, dtype=np.float32))
    hand_gap = float(np.linalg.norm(obs[6:8] - obs[8:10]))
    bonus = 2.0 - float(np.linalg.norm(obs[8:10] - goal)) if hand_gap <= 0.1 else 0.0
    assert math.isclose(reward, -hand_gap + bonus, rel_tol=1e-6)  # obs comes back in float32


def test_tasks_step_as_the_actors_do():
    assert "reacher7dof" in tdm.task_names()
    env = tdm.Env("point2d")
    spec = env.spec
    assert (spec["observation_dim"], spec["action_dim"], spec["goal_dim"], spec["horizon"]) == (4, 2, 2, 25)
    obs = env.reset(seed=3)
    assert obs.shape == (4,) and np.all(np.abs(obs) <= np.array(spec["observation_bound"]))
    goal = env.sample_goal(seed=4)
    env.set_goal(goal)
    np.testing.assert_allclose(env.goal, goal)
    steps, truncated = 0, False
    while not truncated:
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, -1.0], dtype=np.float32))
        steps += 1
    assert steps == 25 and info["truncation_reason"] == "time_limit"
    assert math.isclose(reward, -env.final_distance(obs, goal), rel_tol=1e-5)
    # the same seed, the same start
    np.testing.assert_array_equal(env.reset(seed=3), tdm.Env("point2d").reset(seed=3))
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([0.0, 0.0, 0.0], dtype=np.float32))
    with pytest.raises(ValueError):
        tdm.Env("ant_maze")


def test_env_takes_the_configs_task_switches():
    # the whole ant's COM (the authors' goal position) against the torso's own: the same start,
    # the same joints, another position once the legs have moved
    torso, whole = tdm.Env("ant_pos"), tdm.Env("ant_pos", ant_whole_body_com=True)
    a, b = torso.reset(seed=5), whole.reset(seed=5)
    np.testing.assert_array_equal(a[:27], b[:27])
    action = np.full(8, 0.8, dtype=np.float32)
    for _ in range(5):
        a, b = torso.step(action)[0], whole.step(action)[0]
    assert np.abs(a[27:29] - b[27:29]).max() > 1e-4
    with pytest.raises(ValueError, match="ant_whole_body_com"):
        tdm.Env("pusher2d", ant_whole_body_com=True)
    with pytest.raises(ValueError, match="palm_hits_arm"):
        tdm.Env("point2d", palm_hits_arm=True)


@pytest.fixture(scope="module")
def trained_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    subprocess.run([os.path.join(BUILD, "apps", "tdm-train"), "--config",
                    os.path.join(SOURCE, "deploy", "configs", "point2d.pbtxt"), "--set", "run.env_steps=3000",
                    "--set", "run.output_dir=" + str(out)], check=True, capture_output=True)
    return out / "point2d"


@pytest.fixture(scope="module")
def trained_run(trained_dir):
    return tdm.load_run(trained_dir)


def test_the_examples_run(trained_dir, tmp_path):
    env = dict(os.environ)
    examples = os.path.join(SOURCE, "python", "examples")
    out = subprocess.run(["python3", os.path.join(examples, "evaluate_run.py"), str(trained_dir), "--episodes", "5"],
                         check=True, capture_output=True, text=True, env=env).stdout
    assert "point2d (TDM, 3000 env steps" in out and "final distance" in out
    # live_stats on a bus with no run on it: it starts, listens, and says nothing was refused
    out = subprocess.run(["python3", os.path.join(examples, "live_stats.py"), "--url", "memq://", "--key",
                          keygen(tmp_path / "k.key"), "--seconds", "0.3"],
                         check=True, capture_output=True, text=True, env=env).stdout
    assert "refused: nothing" in out


def test_a_trained_policy_reaches_its_goals(trained_run):
    run = trained_run
    assert run.algorithm == "TDM" and run.env_steps == 3000 and run.updates > 0
    env = run.make_env()  # the task as the run's config built it
    assert env.spec["name"] == "point2d" and env.spec["horizon"] == 25
    distances = []
    for episode in range(10):
        obs = env.reset(seed=100 + episode)
        goal = env.sample_goal(seed=200 + episode)
        env.set_goal(goal)
        for t in range(env.spec["horizon"]):
            tau = min(run.tau_max, env.spec["horizon"] - 1 - t)
            obs, _, _, truncated, _ = env.step(run.act(obs, goal, tau))
            if truncated:
                break
        distances.append(env.final_distance(obs, goal))
    # tdm-train's own bar for point2d: under a tenth of a random policy's 0.91
    assert np.mean(distances) < 0.09, distances


def test_act_and_f_are_batched_and_agree_row_by_row(trained_run):
    run = trained_run
    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.5, 0.5, size=(64, 4)).astype(np.float32)
    goal = rng.uniform(-0.8, 0.8, size=(64, 2)).astype(np.float32)
    actions = run.act(obs, goal, 3)
    assert actions.shape == (64, 2) and np.all(np.abs(actions) <= 1)
    np.testing.assert_allclose(run.act(obs[5], goal[5], 3), actions[5], rtol=1e-5, atol=1e-6)
    predicted = run.f(obs, actions, goal, np.full(64, 3.0, dtype=np.float32))
    assert predicted.shape == (64, 2)
    np.testing.assert_allclose(run.f(obs[7], actions[7], goal[7], 3), predicted[7], rtol=1e-4, atol=1e-5)
    # tau = 0 predicts where one step takes the point: near the start, far from most goals
    step0 = run.f(obs, actions, goal, 0)
    assert np.median(np.linalg.norm(step0 - obs[:, :2], axis=1)) < np.median(np.linalg.norm(goal - obs[:, :2], axis=1))
    with pytest.raises(ValueError, match="obs: rows of 3 values, expected 4"):
        run.act(obs[:, :3], goal, 0)
    with pytest.raises(ValueError, match="not finite"):
        run.act(np.full(4, np.nan, dtype=np.float32), goal[0], 0)
    with pytest.raises(ValueError, match="tau"):
        run.act(obs, goal, -1)


def test_a_bad_run_folder_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="config.pbtxt"):
        tdm.load_run(tmp_path)


def test_make_env_has_gymnasiums_api_with_goal_dicts():
    env = tdm.make_env("point2d")
    assert env.action_space.shape == (2,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    spaces = env.observation_space.spaces
    assert set(spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert spaces["observation"].shape == (4,) and spaces["desired_goal"].shape == (2,)
    obs, info = env.reset(seed=7)
    assert env.observation_space.contains(obs), obs
    np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"][[0, 1]])
    assert info["distance"] == pytest.approx(float(np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"])),
                                             rel=1e-5)
    # the same seed, the same episode start and goal; no seed continues the stream
    again, _ = tdm.make_env("point2d").reset(seed=7)
    for key in obs:
        np.testing.assert_array_equal(obs[key], again[key])
    other, _ = env.reset()
    assert not np.array_equal(other["desired_goal"], obs["desired_goal"])
    # a given goal
    goal = np.array([0.3, -0.2], dtype=np.float32)
    obs, _ = env.reset(seed=1, options={"goal": goal})
    np.testing.assert_array_equal(obs["desired_goal"], goal)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action = env.action_space.sample()
        assert env.action_space.contains(action)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        assert isinstance(reward, float) and reward == pytest.approx(-info["distance"], rel=1e-5)
    assert truncated and steps == env.spec["horizon"]
    with pytest.raises(ValueError, match="goal"):
        env.reset(options={"goal": [1.0, 2.0, 3.0]})
    with pytest.raises(ValueError, match="render_mode"):
        tdm.make_env("point2d", render_mode="human")
    assert env.render() is None  # made without a render mode, as gymnasium's
    env.close()


def test_render_draws_the_state_and_the_goal():
    """rgb_array frames from MuJoCo offscreen (EGL): the size asked for, and they change when
    the point moves or the goal marker does."""
    env = tdm.make_env("point2d", render_mode="rgb_array", render_width=160, render_height=120)
    assert "rgb_array" in env.metadata["render_modes"]
    env.reset(seed=3, options={"goal": np.array([0.5, 0.5], dtype=np.float32)})
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert first.std() > 5, "a blank frame"
    for _ in range(10):
        env.step(np.array([1.0, -1.0], dtype=np.float32))
    moved = env.render()
    assert np.abs(moved.astype(int) - first.astype(int)).sum() > 0, "the point moved; the frame did not"
    env.reset(seed=3, options={"goal": np.array([-0.5, -0.5], dtype=np.float32)})
    regoaled = env.render()
    assert np.abs(regoaled.astype(int) - first.astype(int)).sum() > 0, "the goal moved; the frame did not"
    with pytest.raises(Exception, match="even sizes"):
        tdm.make_env("point2d", render_mode="rgb_array", render_width=161).render()
    env.close()
