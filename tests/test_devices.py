"""What the device really knows and can do: stochastic tremor, sensors, actuator, cuff, nominal models."""
import math
import pathlib

import gymnasium
import numpy as np
import pytest
from scipy.signal import welch

import wrist_gym  # noqa: F401
from wrist_gym import controllers
from wrist_gym.devices import Actuator, Cuff, Sensors
from wrist_gym.parameters import PAPER_NOMINAL_PATIENT as NOMINAL_PATIENT   # the paper-hand ids
from wrist_gym.tasks import device_info
from wrist_gym.tremor import NarrowbandTremor, make_tremor

FS = 500.0
DT = 1 / FS


# --- tremor no estimator is tuned to ---------------------------------------------------------------------
@pytest.mark.parametrize("name", ["narrowband-parkinsonian", "narrowband-essential"])
def test_narrowband_tremor_centre_bandwidth_power(name):
    spec = NarrowbandTremor.PRESETS[name]
    centre = float(np.mean(spec["centre_range"]))
    spectra, rms = [], []
    for seed in range(8):                         # average realisations: one periodogram is too noisy for a width
        tremor = make_tremor(name, drift_hz=0.0, centre_range=(centre, centre))
        tremor.start(np.random.default_rng(seed), 30000, DT)
        x = tremor.block(0, 30001)[1000:]
        f, p = welch(x, fs=FS, nperseg=4096, axis=0)
        spectra.append(p.mean(axis=1))
        rms.append(x.std(axis=0))
    p = np.mean(spectra, axis=0)
    assert f[np.argmax(p)] == pytest.approx(centre, abs=0.15)
    above = f[p > p.max() / 2]
    assert above.max() - above.min() == pytest.approx(tremor.bandwidth, abs=0.25)
    inside = (f >= tremor.band[0]) & (f <= tremor.band[1])
    assert p[inside].sum() / p.sum() > 0.95
    np.testing.assert_allclose(np.mean(rms, axis=0), spec["rms"], rtol=0.1)
    drawn = make_tremor(name)
    drawn.start(np.random.default_rng(0), 10, DT)
    assert spec["centre_range"][0] <= drawn.centre <= spec["centre_range"][1]


def test_narrowband_tremor_is_seeded_and_chunk_independent():
    def draw(seed, cuts):
        tremor = make_tremor("narrowband-parkinsonian")
        tremor.start(np.random.default_rng(seed), 20000, DT)
        parts, start = [], 0
        for stop in cuts:
            parts.append(tremor.block(start, stop))
            start = stop
        return np.concatenate(parts)
    a = draw(1, [20001])
    np.testing.assert_array_equal(a, draw(1, [5000, 8192, 9000, 20001]))
    assert np.abs(a - draw(2, [20001])).max() > 1e-3


def test_multisine_frequencies_are_off_the_grid_by_default():
    tremor = make_tremor("parkinsonian")
    tremor.start(np.random.default_rng(0), 10, DT)
    grid = np.arange(3.0, 6.01, 0.25)                       # BMFLC's grid
    assert np.abs(tremor.frequencies[:, None] - grid[None, :]).min() > 1e-6
    assert np.all((tremor.frequencies >= 3.0) & (tremor.frequencies <= 6.0))
    old = make_tremor("parkinsonian", spacing="grid")
    old.start(np.random.default_rng(0), 10, DT)
    np.testing.assert_array_equal(old.frequencies, np.linspace(3.0, 6.0, 7))
    with pytest.raises(ValueError, match="spacing"):
        make_tremor("parkinsonian", spacing="log")


# --- sensors ----------------------------------------------------------------------------------------------
def _measure(sensors, states, seed=0):
    sensors.reset(np.random.default_rng(seed), states[0])
    return np.array([sensors.measure(s) for s in states])


def test_imu_sensor_statistics_and_latency():
    n = 20000
    states = np.zeros((n, 4))
    states[:, 0] = np.linspace(0, 1, n)                         # a ramp to see the latency
    sensors = Sensors({"bias_walk": 0.0, "rate_bias": 0.0}, None, DT)
    out = _measure(sensors, states)
    lag = sensors.spec["latency_steps"]
    error = out[lag:, 0] - states[:-lag, 0]
    assert error.std() == pytest.approx(math.radians(0.1), rel=0.05)
    assert abs(error.mean()) < 3 * math.radians(0.1) / math.sqrt(n)
    assert (out[lag:, 2] - states[:-lag, 2]).std() == pytest.approx(math.radians(0.3), rel=0.05)
    np.testing.assert_array_equal(out, _measure(Sensors({"bias_walk": 0.0, "rate_bias": 0.0}, None, DT), states))
    # the bias drifts as a random walk: its spread grows like √t
    drifting = Sensors({"angle_noise": 0.0, "rate_noise": 0.0}, None, DT)
    finals = [(_measure(drifting, np.zeros((2500, 4)), seed)[-1, 0]) for seed in range(60)]
    assert np.std(finals) == pytest.approx(math.radians(0.02) * math.sqrt(2500 * DT), rel=0.3)


def test_encoder_sensor_quantises_and_delays():
    sensors = Sensors("realistic", "tawe", DT)
    quantum = sensors.spec["quantum"]
    states = np.zeros((4000, 4))
    states[:, 0] = 0.3 + 1e-5 * np.arange(4000)
    out = _measure(sensors, states)
    levels = out[:, 0] / quantum
    np.testing.assert_allclose(levels, np.round(levels), atol=1e-9)
    assert np.abs(out[1:, 0] - states[:-1, 0]).max() <= quantum / 2 + 1e-12
    # the rate estimate converges to the true rate (1e-5 rad per step = 5e-3 rad/s)
    assert out[100:, 2].mean() == pytest.approx(5e-3, rel=0.05)


def test_ideal_sensors_return_the_state():
    sensors = Sensors("ideal", None, DT)
    state = np.array([0.1, 0.2, 0.3, 0.4])
    sensors.reset(np.random.default_rng(0), state)
    assert sensors.measure(state) is state


# --- actuator and cuff --------------------------------------------------------------------------------------
def test_actuator_delay_rate_limit_and_lag():
    actuator = Actuator({"rate_limit": 0.0}, DT)
    actuator.reset()
    out = np.array([actuator(np.array([1.0, 0.0])) for _ in range(200)])[:, 0]
    delay, tau = actuator.spec["delay_steps"], actuator.spec["time_constant"]
    assert np.all(out[:delay] == 0.0) and out[delay] > 0
    k63 = np.argmax(out >= 1 - math.exp(-1))
    assert (k63 - delay + 1) * DT == pytest.approx(tau, abs=DT)
    limited = Actuator({"time_constant": 0.0}, DT)
    limited.reset()
    out = np.array([limited(np.array([5.0, 0.0])) for _ in range(50)])[:, 0]
    np.testing.assert_allclose(np.diff(out[1:12]), limited.spec["rate_limit"] * DT)


def test_cuff_stiffness_from_a_step():
    """A torque step on the motor side against a hand held still: the spring winds up by τ/k."""
    cuff = Cuff("realistic", DT)
    held = np.zeros(4)
    cuff.reset(held)
    for _ in range(2000):
        torque = cuff(np.array([1.0, 0.5]), held)
    np.testing.assert_allclose(torque, [1.0, 0.5], rtol=1e-6)
    np.testing.assert_allclose(cuff.theta, np.array([1.0, 0.5]) / cuff.spec["stiffness"], rtol=1e-6)


def test_realistic_envs_run_and_are_seeded():
    for env_id in ("WristGym/Wrist-v1", "WristGym/TAWESuppress-v0"):
        env = gymnasium.make(env_id, sensors="realistic", actuator="realistic", cuff="realistic", episode_seconds=0.5)
        runs = []
        for _ in range(2):
            obs, info = env.reset(seed=4)
            trace = [obs]
            for _ in range(100):
                obs, _, terminated, truncated, info = env.step(np.array([0.3, -0.2]))
                trace.append(obs)
            runs.append(np.array(trace))
        np.testing.assert_array_equal(runs[0], runs[1])
        # the observation is an estimate, not the state; the torque on the wrist is not the command
        assert np.abs(runs[0][-1][:2] - info["angles"]).max() > 0
        assert np.abs(info["device_torque"] - info["applied_torque"]).max() > 1e-3
    with pytest.raises(ValueError, match="sensors"):
        gymnasium.make("WristGym/Wrist-v1", sensors="perfect")
    with pytest.raises(ValueError, match="unknown actuator option"):
        gymnasium.make("WristGym/Wrist-v1", actuator={"bandwidth": 3})


# --- nominal models -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id, name", [("WristGym/Wrist-v1", "mpc"), ("WristGym/TAWESuppress-v0", "damping")])
def test_nominal_controllers_cannot_see_the_patient(env_id, name):
    env = gymnasium.make(env_id, m=0.9, l0=0.11)
    ctrl = controllers.make(name, env, plant_model="nominal")
    true = env.unwrapped.wrist.params
    seen = ctrl.plant.wrist.params
    assert seen.mass == NOMINAL_PATIENT["m"] != true.mass
    assert seen.com[2] == NOMINAL_PATIENT["l0"] != true.com[2]
    assert ctrl.env.plant_kwargs["m"] == NOMINAL_PATIENT["m"]              # what it can read is the nominal
    assert "m" not in ctrl.env.plant_kwargs or ctrl.env.plant_kwargs["m"] != env.unwrapped.plant_kwargs["m"]
    truth = controllers.make(name, env)
    assert truth.plant.wrist.params.mass == true.mass
    with pytest.raises(ValueError, match="unknown plant_model"):
        controllers.make(name, env, plant_model="oracle")
    with pytest.raises(ValueError, match="identified="):
        controllers.make(name, env, plant_model="identified")
    identified = controllers.make(name, env, plant_model="identified", identified={"c0": 0.021, "kc": 1.6, "l0": 0.105})
    assert identified.plant.wrist.params.c0 == 0.021 and identified.plant.wrist.params.com[2] == 0.105


def test_identified_model_comes_from_identify():
    """The identified kinematics reach the controller's plant (on a free hinge: with the passive stiffness the
    holding-torque fit of l0 is biased low by about 8 %, a limit of the identification, not of this plumbing)."""
    from wrist_gym.identification import identify
    env = gymnasium.make("WristGym/TAWE-v1", joint="rud-fe", c0=0.022, kc=1.7, l0=0.11, stiffness=(0.0, 0.0),
                         damping=(0.0, 0.0))
    result = identify(env, seconds=5.0, seed=0)
    ctrl = controllers.make("pd", env, plant_model="identified", identified=result)
    params = ctrl.plant.wrist.params
    assert ctrl.plant.wrist.joint == "rud-fe"
    assert params.c0 == pytest.approx(0.022, rel=0.05) and params.kc == pytest.approx(1.7, rel=0.05)
    assert params.com[2] == pytest.approx(0.11, rel=0.05)
    assert params.mass == result.nuisance["hand_mass"]     # the mass the device was told, with which l0 was fitted
    assert params.stiffness == pytest.approx(env.unwrapped.wrist.params.stiffness, abs=0.3)


def test_tawe_angles_come_from_the_encoders_forward_kinematics():
    """Unquantised, undelayed encoders through the exo's own kinematics give the wrist angles (ellipsoidal)."""
    env = gymnasium.make("WristGym/TAWE-v1", sensors={"quantum": 0.0, "latency_steps": 0})
    obs, info = env.reset(seed=0)
    errors = []
    for k in range(150):
        obs, _, _, _, info = env.step(np.array([3 * np.sin(k / 30), -2 * np.cos(k / 20)]))
        errors.append(np.abs(obs[:2] - info["angles"]).max())
    assert max(errors) < 2e-4                      # the weld's compliance, not the estimator
    quantised = gymnasium.make("WristGym/TAWE-v1", sensors={"latency_steps": 0})
    obs, info = quantised.reset(seed=0)
    assert 0 < np.abs(obs[:2] - info["angles"]).max() < 2e-3        # a few encoder counts through J_u


#: every 10th of 1500 control steps under the realistic sensors, actuator and cuff (obs, reward, device and
#: delivered torque) of each id; regenerate with ``python tests/test_devices.py`` only where the device models are
#: meant to change. A tolerance, not the bits: the last bits follow the CPU's SIMD paths (MuJoCo's and numpy's
#: kernels differ between machines), while a change of the arithmetic moves the trajectory far more (a 1e-15
#: change of the initial posture moves these rows by 2e-12 at most)
DEVICE_GOLDEN = pathlib.Path(__file__).parent / "data" / "device_golden.npz"
DEVICE_IDS = ("WristGym/Wrist-v2", "WristGym/WristSuppress-v1", "WristGym/TAWESuppress-v1")


def device_rows(env_id):
    env = gymnasium.make(env_id, episode_seconds=3.0, sensors="realistic", actuator="realistic", cuff="realistic",
                         tremor="narrowband-parkinsonian", reference="quasiperiodic")
    suppress = "Suppress" in env_id
    ctrl = controllers.make("damping" if suppress else "pd", env, tuned=False)
    obs, info = env.reset(seed=3)
    ctrl.reset(seed=3)
    rows = []
    for _ in range(1500):
        obs, reward, terminated, truncated, info = env.step(ctrl.act(obs, device_info(info) if suppress else info))
        rows.append(np.concatenate([np.ravel(obs), [reward], info["device_torque"], info["delivered_torque"]]))
        if terminated or truncated:
            break
    return np.array(rows)[::10]


@pytest.mark.parametrize("env_id", DEVICE_IDS)
def test_the_realistic_device_chain_keeps_its_trajectory(env_id):
    """The device models' arithmetic (per axis, in floats) gives the trajectories it gave over (2,) arrays."""
    golden = np.load(DEVICE_GOLDEN)[env_id]
    rows = device_rows(env_id)
    assert rows.shape == golden.shape
    np.testing.assert_allclose(rows, golden, rtol=0, atol=1e-9)


if __name__ == "__main__":
    np.savez_compressed(DEVICE_GOLDEN, **{env_id: device_rows(env_id) for env_id in DEVICE_IDS})
