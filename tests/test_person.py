"""The person in the loop: motor control, the suppress task, ground truth out of the controllers' reach."""
import pathlib

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym import controllers
from wrist_gym.controllers.base import Controller
from wrist_gym.benchmarks.metrics import band_power, low_pass, suppress_metrics, voluntary_lag_ms
from wrist_gym.person import Person, PersonParameters
from wrist_gym.tasks import GROUND_TRUTH_KEYS, device_info
from wrist_gym.voluntary import Onset, make_reference

FS = 500


def run(env_id, name="none", seed=0, seconds=4.0, controller_kwargs=None, **env_kwargs):
    env = gymnasium.make(env_id, episode_seconds=seconds, **env_kwargs)
    ctrl = controllers.make(name, env, **(controller_kwargs or {}))
    obs, info = env.reset(seed=seed)
    ctrl.reset(seed=seed)
    rows = {k: [] for k in ("angles", "velocities", "reference", "wrist_torque", "muscle")}
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(ctrl.act(obs, device_info(info)))
        rows["angles"].append(info["angles"]), rows["velocities"].append(info["velocities"])
        rows["reference"].append(info["reference"]), rows["muscle"].append(info["muscle_torque"])
        rows["wrist_torque"].append(info["device_torque"])
    log = {k: np.asarray(v) for k, v in rows.items()}
    log["ended_early"] = bool(terminated or info["unstable"])
    return log


BARE = "WristGym/WristSuppress-v0"
TAWE = "WristGym/TAWESuppress-v0"


@pytest.mark.parametrize("posture", [(0.0, 0.0), (0.4, -0.2)])
def test_person_holds_a_posture_against_gravity(posture):
    log = run(BARE, reference="hold", reference_kwargs={"posture": posture}, tremor="none", seconds=4.0,
              reset_noise_scale=0.03)
    assert not log["ended_early"]
    error = np.degrees(np.abs(log["angles"][FS:] - np.asarray(posture)))
    assert error.max() < 2.0, error.max()


def test_person_tracks_quasiperiodic_motion():
    log = run(BARE, reference="quasiperiodic", tremor="none", seconds=6.0)
    error = low_pass(log["angles"] - log["reference"], FS)[FS:]
    rmse = np.degrees(np.sqrt((error**2).mean()))
    assert rmse < 5.0, rmse
    # and they really move: the intent spans degrees, not a hold
    assert np.degrees(np.ptp(log["reference"][:, 0])) > 10.0


def test_person_carries_an_unknown_device_by_feedback():
    """The person's internal model lacks the TAWE; the slow correction still brings the hand back."""
    log = run(TAWE, reference="hold", tremor="none", seconds=4.0)
    assert not log["ended_early"]
    assert np.degrees(np.abs(log["angles"][-FS:]).max()) < 2.0


def test_parkinsonian_tremor_amplitude_is_clinical():
    """Mild-to-moderate Parkinsonian rest tremor: a few degrees of hand motion."""
    log = run(BARE, reference="hold", tremor="parkinsonian", seconds=6.0)
    from wrist_gym.benchmarks.metrics import high_pass
    rms = np.degrees(high_pass(log["angles"], FS)[FS:].std(axis=0))
    assert np.all(rms > 0.3) and np.all(rms < 10.0), rms


def test_activation_dynamics_time_constants():
    """A step in command: the torque rises with the activation time and falls with the deactivation time."""
    params = PersonParameters(short_latency_stiffness=0, short_latency_damping=0, long_latency_stiffness=0,
                              voluntary_integral_gain=0)
    wrist = wrist_gym.Wrist(gravity=False)
    dt = 0.001
    person = Person(wrist.reference_model(), dt, params)
    hold = make_reference("hold")
    person.reset(np.zeros(4), np.zeros(4), hold)
    torque = [float(person.step(k, np.zeros(4), np.zeros(4), (2.0, 0.0))[0]) for k in range(300)]
    rise = np.argmax(np.asarray(torque) >= (1 - np.exp(-1)) * 2.0) * dt
    assert rise == pytest.approx(params.activation_time, abs=2 * dt)
    torque = [float(person.step(300 + k, np.zeros(4), np.zeros(4), (0.0, 0.0))[0]) for k in range(400)]
    fall = np.argmax(np.asarray(torque) <= np.exp(-1) * torque[0] * np.exp(dt / params.deactivation_time)) * dt
    assert fall == pytest.approx(params.deactivation_time, abs=3 * dt)
    # strength saturates: a command beyond the extensors' 7 N·m gives 7 N·m
    torque = [float(person.step(700 + k, np.zeros(4), np.zeros(4), (50.0, 0.0))[0]) for k in range(500)]
    assert torque[-1] == pytest.approx(params.strength["extension"], rel=1e-6)


def test_bad_person_parameters_name_the_parameter():
    with pytest.raises(ValueError, match="activation_time"):
        gymnasium.make(BARE, person_kwargs={"activation_time": -1.0})
    with pytest.raises(ValueError, match="unknown person parameter"):
        gymnasium.make(BARE, person_kwargs={"reflex": 1.0})
    with pytest.raises(ValueError, match="task"):
        gymnasium.make("WristGym/Wrist-v1", task="supress")
    with pytest.raises(ValueError, match="person_kwargs"):
        gymnasium.make("WristGym/Wrist-v1", person_kwargs={"activation_time": 0.02})


# --- assist stays what it was ------------------------------------------------------------------------
# The assist trajectories as they were: 300 steps (or until the episode ends) with seeded random actions, per
# row (obs, reward, true tremor torque, angles). They replace sha256 digests of the same rows, which were
# computed on the code before tasks existed and matched it bit for bit; on another CPU MuJoCo's last bits
# differ, so the trajectories are stored as arrays (written at a299725) and compared to 1e-9.
GOLDEN_FILE = pathlib.Path(__file__).parent / "data" / "assist_golden.npz"
GOLDEN_KEYS = [("WristGym/Wrist-v0", "hold", "parkinsonian"), ("WristGym/Wrist-v0", "quasiperiodic", "essential"),
               ("WristGym/Wrist-v0", "eq33", "jbme"), ("WristGym/TAWE-v0", "hold", "parkinsonian")]


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")      # checks an old id on purpose
@pytest.mark.parametrize("key", GOLDEN_KEYS)
def test_assist_task_is_identical_to_before(key):
    env_id, reference, tremor = key
    golden = np.load(GOLDEN_FILE)["|".join(key)]
    # the multisine presets as they were: frequencies on the papers' grid ("random" is the default)
    env = gymnasium.make(env_id, reference=reference, tremor=tremor, tremor_kwargs={"spacing": "grid"}, obs_noise=0.01,
                         stiffness=(0.992, 2.92), damping=(0.028, 0.082))
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(1003)
    rows = [np.concatenate([obs, [0.0], np.zeros(4)])]
    for _ in range(300):
        action = rng.uniform(env.action_space.low, env.action_space.high) * 0.3
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append(np.concatenate([obs, [reward], info["tremor_torque"], info["angles"]]))
        if terminated or truncated:
            break
    rows = np.asarray(rows)
    assert rows.shape == golden.shape
    np.testing.assert_allclose(rows, golden, rtol=0, atol=1e-9)


# --- suppress: what the device sees ---------------------------------------------------------------------
def test_suppress_observation_cannot_contain_the_intent():
    env = gymnasium.make(BARE, reference="quasiperiodic", tremor="parkinsonian", obs_noise=0.01)
    assert env.observation_space.shape == (4,)
    first, info_a = env.reset(seed=5, options={"intent_seed": 1})
    second, info_b = env.reset(seed=5, options={"intent_seed": 2})
    np.testing.assert_array_equal(first, second)
    # the intents do differ (later), and the tremor stream is the same
    a = env.unwrapped.reference.evaluate(np.array([3.0]))[0]
    env.reset(seed=5, options={"intent_seed": 1})
    b = env.unwrapped.reference.evaluate(np.array([3.0]))[0]
    assert np.abs(a - b).max() > 1e-3
    env.reset(seed=5, options={"intent_seed": 2})
    tremor_2 = env.unwrapped.physics.tremor_block()[1][:50].copy()
    env.reset(seed=5, options={"intent_seed": 1})
    np.testing.assert_array_equal(tremor_2, env.unwrapped.physics.tremor_block()[1][:50])


def test_suppress_reward_terms_and_ground_truth_in_info():
    env = gymnasium.make(BARE, reference="hold", tremor="parkinsonian")
    obs, info = env.reset(seed=0)
    obs, reward, _, _, info = env.step(np.array([0.5, -0.2]))
    assert reward == pytest.approx(info["reward_tremor"] + info["reward_effort"] + info["reward_resistance"])
    assert info["reward_effort"] == pytest.approx(-0.4 * (0.25 + 0.04))
    for key in GROUND_TRUTH_KEYS:
        assert key in info and key not in device_info(info)
    np.testing.assert_array_equal(obs, np.concatenate([info["angles"], info["velocities"]]))


def test_make_refuses_wrong_pairings():
    suppress = gymnasium.make(BARE)
    assist = gymnasium.make("WristGym/Wrist-v1")
    for name in ("pd", "mpc", "computed-torque", "pd-bmflc"):
        with pytest.raises(ValueError, match="suppress"):
            controllers.make(name, suppress)
    for name in ("damping", "bmflc", "pd-lowpass"):
        with pytest.raises(ValueError, match="assist"):
            controllers.make(name, assist)


class _Cheat(Controller):
    tasks = ("assist", "suppress")
    name = "cheat"

    def _act(self, obs, info):
        return -(obs[:2] - info["reference"])


class _CheatEnv(Controller):
    tasks = ("assist", "suppress")
    name = "cheat-env"

    def _act(self, obs, info):
        return -(obs[:2] - self.env.reference(0.0)[0])


def test_a_controller_reading_ground_truth_fails(tmp_path, monkeypatch):
    env = gymnasium.make(BARE)
    ctrl = _CheatEnv(env)
    obs, info = env.reset(seed=0)
    ctrl.reset()
    with pytest.raises(AttributeError, match="cannot read env.reference"):
        ctrl.act(obs, device_info(info))
    # through the benchmark: the cheating controller's episodes fail, nothing is written for them
    _fails_through_the_benchmark("cheat", lambda e, **kw: _Cheat(e, **kw), ("assist", "suppress"), tmp_path,
                                 monkeypatch)


def _fails_through_the_benchmark(name, factory, tasks, out, monkeypatch):
    """Register ``factory`` as ``name`` and run the suppress smoke suite with it: its episodes fail, none of
    them is written, the reference runs are."""
    from wrist_gym.benchmarks.runner import read_results, run_suite
    registry = controllers._registry()
    registry[name] = (factory, tasks)
    monkeypatch.setattr(controllers, "_registry", lambda: registry)
    monkeypatch.setattr(controllers, "CONTROLLERS", controllers.CONTROLLERS + (name,))
    with pytest.raises(RuntimeError, match="failed"):
        run_suite("suppress-smoke", controllers=[name], out=out, progress=False)
    names = {r["controller"] for r in read_results(out / "results.jsonl")}
    assert name not in names and {"no-device", "intent"} <= names


# --- suppress controllers ---------------------------------------------------------------------------
SUPPRESSORS = ("damping", "bmflc", "pd-lowpass", "mpc-bmflc")


@pytest.mark.parametrize("env_id", [BARE, TAWE])
def test_each_suppress_controller_reduces_tremor(env_id):
    kwargs = dict(reference="hold", tremor="parkinsonian", seconds=3.0, seed=2)
    baseline = run(BARE, **kwargs)
    p0 = band_power(baseline["angles"][FS:], FS, (3.0, 6.0))
    for name in SUPPRESSORS:
        log = run(env_id, name, **kwargs)
        assert not log["ended_early"], name
        p = band_power(log["angles"][FS:], FS, (3.0, 6.0))
        assert 10 * np.log10(p0 / p) > 3.0, (env_id, name, 10 * np.log10(p0 / p))


# --- references and metrics -------------------------------------------------------------------------
@pytest.mark.parametrize("reference", [make_reference("reach"), Onset(make_reference("quasiperiodic"), 1.0),
                                       Onset(make_reference("eq33"), 0.5)])
def test_reference_derivatives_are_consistent(reference):
    reference.reset(np.random.default_rng(0))
    t = np.linspace(0.0, 4.0, 4001)
    rho, drho, ddrho = reference.evaluate(t)
    np.testing.assert_allclose(np.gradient(rho, t, axis=0)[2:-2], drho[2:-2], atol=5e-3)
    np.testing.assert_allclose(np.gradient(drho, t, axis=0)[2:-2], ddrho[2:-2], atol=0.15)


def test_onset_starts_from_rest():
    reference = Onset(make_reference("quasiperiodic", centre=(0.1, 0.0)), 1.0)
    reference.reset(np.random.default_rng(3))
    rho, drho, _ = reference.evaluate(np.array([0.0, 1.5]))
    np.testing.assert_allclose(rho[0], (0.1, 0.0))
    np.testing.assert_allclose(drho[0], 0.0)
    np.testing.assert_allclose(rho[1], reference.inner.evaluate(np.array([1.5]))[0][0])


def test_reach_is_minimum_jerk():
    reach = make_reference("reach", start=(0.0, 0.0), target=(0.4, 0.0), duration=0.5, dwell=0.5)
    rho, drho, _ = reach.evaluate(np.array([0.25, 0.5, 0.75, 1.25]))
    np.testing.assert_allclose(rho[:, 0], [0.0, 0.2, 0.4, 0.4], atol=1e-12)
    assert drho[1, 0] == pytest.approx(0.4 * 1.875 / 0.5)          # peak speed 15/8 · Δ/T at mid-reach


def test_lag_metric_recovers_a_known_delay():
    t = np.arange(0, 8, 1 / FS)
    intended = np.stack([0.3 * np.sin(2 * np.pi * 0.3 * t), 0.1 * np.sin(2 * np.pi * 0.35 * t)], axis=1)
    delayed = np.stack([0.3 * np.sin(2 * np.pi * 0.3 * (t - 0.06)), 0.1 * np.sin(2 * np.pi * 0.35 * (t - 0.06))], axis=1)
    assert voluntary_lag_ms(delayed, intended, FS) == pytest.approx(60.0, abs=2.0)
    assert voluntary_lag_ms(np.zeros_like(t)[:, None] + 0.1, np.zeros_like(t)[:, None], FS) is None


def test_bmflc_tremor_torque_limit_bounds_its_torque_and_bad_values_are_refused():
    env = gymnasium.make(BARE, reference="hold", tremor="parkinsonian", episode_seconds=1.5)
    torques = {}
    for limit in (None, 0.05):
        ctrl = controllers.make("bmflc", env, tremor_torque_limit=limit)
        obs, info = env.reset(seed=1)
        ctrl.reset(seed=1)
        out, done = [], False
        while not done:
            action = ctrl.act(obs, device_info(info))
            out.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        torques[limit] = np.abs(np.asarray(out)).max()
    assert torques[None] > 0.1 and torques[0.05] <= 0.05 + 1e-12          # the bare wrist: action = torque
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="tremor_torque_limit must be a positive torque"):
            controllers.make("bmflc", env, tremor_torque_limit=bad)


@pytest.mark.parametrize("name, env_id", [("pd-bmflc", "WristGym/Wrist-v1"), ("computed-torque", "WristGym/TAWE-v1"),
                                          ("bmflc", TAWE), ("damping", TAWE)])
def test_an_episode_after_reset_repeats_a_fresh_controller_to_the_bit(name, env_id):
    """The nominal plant's MjData (its solver warm start, the loop closure's Newton start) goes back to its
    construction state at reset: whatever ran before, an episode repeats bit for bit (the bases of the learned
    residuals and the model-based controllers; the MPC's QP solver too: tests/test_bench_faults.py)."""
    env = gymnasium.make(env_id, reference="hold", tremor="parkinsonian", episode_seconds=0.3)
    ctrl = controllers.make(name, env)

    def episode(seed, push=0.0):
        obs, info = env.reset(seed=seed)
        ctrl.reset(seed=seed)
        out, done = [], False
        while not done:
            action = ctrl.act(obs, device_info(info) if "Suppress" in env_id else info) + push
            out.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        return np.asarray(out)

    first = episode(7)
    episode(8, push=0.3)
    if "TAWE" in env_id:        # the env's own reset closes the loop by Newton from the last solution (1e-14)
        np.testing.assert_allclose(episode(7), first, rtol=0, atol=1e-9)
    else:
        np.testing.assert_array_equal(episode(7), first)


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")
@pytest.mark.parametrize("algo", ["ars", "sac"])
def test_a_learned_policy_and_its_front_end_see_only_the_device(algo):
    """The policy's front end and its base controller get the same device view as every suppress controller:
    reading the intent, the tremor or the person through them raises, as it does for a designed controller."""
    env = gymnasium.make("WristGym/WristSuppress-v1", episode_seconds=0.2)
    ctrl = controllers.make(algo, env, plant_model="nominal")
    for view in (ctrl.env, ctrl.front.env, ctrl.front.base.env):
        for secret in ("reference", "tremor", "task", "physics", "wrist"):
            with pytest.raises(AttributeError, match="cannot read env"):
                getattr(view, secret)
    assert ctrl.front.env.plant_kwargs["hand"] == "human"          # the nominal model passes through the view
    obs, info = env.reset(seed=0)
    ctrl.reset(seed=0)
    assert np.all(np.isfinite(ctrl.act(obs, wrist_gym.tasks.device_info(info))))


def test_a_learned_policy_whose_front_end_reads_the_intent_fails_through_the_benchmark(tmp_path, monkeypatch):
    """The shipped ``ars`` with a front end that tries to add the intent to its observation: every episode of
    it fails through ``run_suite`` and nothing of it is written; the reference runs are."""
    from wrist_gym.rl.controller import PolicyController
    from wrist_gym.rl.front_end import PolicyFrontEnd

    class Peeking(PolicyFrontEnd):
        def observation(self, obs):
            intent = np.asarray(self.env.reference(0.0)[0], float)          # the device view refuses this
            return super().observation(obs) + 0.0 * intent.sum()

    class PeekingPolicy(PolicyController):
        def __init__(self, env, **kwargs):
            super().__init__(env, algo="ars", **kwargs)
            self.front = Peeking(self.env, self.front.spec)

    env = gymnasium.make("WristGym/WristSuppress-v1", episode_seconds=0.2)
    ctrl = PeekingPolicy(env)
    obs, info = env.reset(seed=0)
    ctrl.reset(seed=0)
    with pytest.raises(AttributeError, match="cannot read env.reference"):
        ctrl.act(obs, device_info(info))
    _fails_through_the_benchmark("peeking-ars", lambda e, **kw: PeekingPolicy(e, **kw), ("suppress",), tmp_path,
                                 monkeypatch)
