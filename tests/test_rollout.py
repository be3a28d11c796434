"""The one rollout loop (wrist_gym.controllers.rollout): what a controller sees, the action rule, its clock."""
from __future__ import annotations

import sys
import time
import types

import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401
from wrist_gym import controllers
from wrist_gym.controllers.base import Controller
from wrist_gym.controllers.rollout import rollout
from wrist_gym.tasks import DEVICE_INFO_KEYS


def _manual(env_id, name, seed, steps_fields):
    """The loop written out by hand: the reference the rollout must reproduce to the bit."""
    env = gymnasium.make(env_id, episode_seconds=0.3)
    ctrl = controllers.make(name, env)
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    suppress = env.unwrapped.task.name == "suppress"
    rows = {k: [] for k in steps_fields}
    done = False
    while not done:
        seen = {k: info[k] for k in DEVICE_INFO_KEYS if k in info} if suppress else info
        action = ctrl.act(obs, seen)
        obs, _, terminated, truncated, info = env.step(action)
        for key, source in steps_fields.items():
            rows[key].append(action if source == "action" else info[source])
        done = terminated or truncated
    return {k: np.asarray(v, float) for k, v in rows.items()}


@pytest.mark.parametrize("env_id, name", [("WristGym/WristSuppress-v0", "damping"), ("WristGym/Wrist-v1", "pd"),
                                          ("WristGym/TAWESuppress-v0", "bmflc")])
def test_rollout_is_the_loop_written_out(env_id, name):
    fields = {"angles": "angles", "action": "action", "applied": "applied_torque"}
    env = gymnasium.make(env_id, episode_seconds=0.3)
    episode = rollout(env, controllers.make(name, env), seed=3, fields=fields)
    expected = _manual(env_id, name, 3, fields)
    for key in fields:
        np.testing.assert_array_equal(episode.log[key], expected[key])
    assert episode.steps == len(expected["angles"]) == 150 and episode.truncated and not episode.terminated
    assert episode.compute_s.shape == (150,) and np.all(episode.compute_s >= 0)


class _Spy(Controller):
    """Records the info keys it is given; overrides act() itself and sleeps in it."""

    name = "spy"
    tasks = ("assist", "suppress")

    def __init__(self, env, sleep=0.0, action=(0.0, 0.0)):
        super().__init__(env)
        self.seen, self.sleep, self.action = set(), sleep, action

    def act(self, obs, info=None):              # bypasses Controller.act's own timing on purpose
        self.seen.update(info)
        time.sleep(self.sleep)
        return np.asarray(self.action)


def test_a_suppress_controller_sees_only_what_a_device_knows():
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.05)
    spy = _Spy(env)
    rollout(env, spy, seed=0)
    assert spy.seen and spy.seen <= set(DEVICE_INFO_KEYS)
    env = gymnasium.make("WristGym/Wrist-v1", episode_seconds=0.05)
    spy = _Spy(env)
    rollout(env, spy, seed=0)
    assert {"reference", "tremor_torque"} <= spy.seen                 # assist: the reference is the task's


def test_the_clock_runs_around_act_whatever_the_controller_overrides():
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.02)
    episode = rollout(env, _Spy(env, sleep=0.01), seed=0)
    assert episode.steps == 10 and episode.compute_s.min() >= 0.009


@pytest.mark.parametrize("action", [(np.nan, 0.0), (np.inf, 0.0), (0.0, 0.0, 0.0)])
def test_a_bad_action_fails_the_episode_naming_the_controller(action):
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.02)
    with pytest.raises(ValueError, match="controller 'spy'"):
        rollout(env, _Spy(env, action=action), seed=0)


def test_on_step_false_ends_the_episode():
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=1.0)
    calls = []
    episode = rollout(env, controllers.make("none", env), seed=0,
                      on_step=lambda obs, info: calls.append(info["time"]) or len(calls) < 7)
    assert episode.steps == 7 and episode.truncated and not episode.terminated


def test_the_viewer_steps_through_the_rollout_until_its_seconds(monkeypatch):
    """``wrist-gym view`` with a stand-in for MuJoCo's passive viewer (no display here)."""
    from wrist_gym import viewer
    synced = []

    class Handle:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):
            return True

        def sync(self):
            synced.append(1)

    fake = types.ModuleType("mujoco.viewer")
    fake.launch_passive = lambda model, data: Handle()
    monkeypatch.setitem(sys.modules, "mujoco.viewer", fake)
    monkeypatch.setattr("mujoco.viewer", fake, raising=False)
    monkeypatch.setattr(viewer, "has_display", lambda: True)
    env = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.02)   # 10 steps an episode
    viewer.view(env, seconds=0.05, controller="damping")
    assert len(synced) == 25                     # 0.05 s at 500 Hz, over three episodes


class _Preparing(_Spy):
    """Counts its prepare() calls and sleeps in them."""

    def __init__(self, env, sleep=0.0):
        super().__init__(env)
        self.prepared, self.prepare_sleep = 0, sleep

    def prepare(self, obs, info=None):
        self.prepared += 1
        time.sleep(self.prepare_sleep)


def test_prepare_runs_once_at_reset_on_the_rollouts_clock():
    """The first step computed at reset runs once per episode (not once per copy of the call), and its time is
    the episode's prepare_s, apart from the loop's compute_s."""
    env = gymnasium.make("WristGym/WristSuppress-v1", episode_seconds=0.02)
    ctrl = _Preparing(env, sleep=0.02)
    episode = rollout(env, ctrl, seed=0)
    assert ctrl.prepared == 1
    assert episode.prepare_s >= 0.019 and episode.compute_s.max() < 0.019
    assert rollout(env, controllers.make("none", env), seed=0).prepare_s < 0.019
