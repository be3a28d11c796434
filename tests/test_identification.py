"""Wrist kinematics identification: c0, kc, l0 and the joint type from a device's sensors."""
import math

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym import identification
from wrist_gym.cli import main
from wrist_gym.identification import identify, patients

SECONDS = 5.0
FAST = dict(frequencies=(0.2, 0.3))        # a 5 s calibration covers the Lissajous once
PATIENTS = patients(4, seed=0)             # one per joint variant, c0/kc/l0 drawn from the population ranges


def make(env_id, patient=None, seconds=SECONDS, **kwargs):
    return gymnasium.make(env_id, tremor="none", episode_seconds=seconds, **(patient or {}), **kwargs)


_CACHE = {}


def tawe_result(index, noise):
    key = (index, noise)
    if key not in _CACHE:
        _CACHE[key] = identify(make("WristGym/TAWE-v1", PATIENTS[index]), seconds=SECONDS, seed=index,
                               sensor_noise=noise, **FAST)
    return _CACHE[key]


def test_population_covers_every_joint_and_range():
    assert sorted(p["joint"] for p in PATIENTS) == sorted(wrist_gym.JOINT_TYPES)
    for p in patients(20, seed=3):
        for key, (low, high) in identification.POPULATION_RANGES.items():
            assert low <= p[key] <= high


@pytest.mark.parametrize("index", range(len(PATIENTS)), ids=[p["joint"] for p in PATIENTS])
def test_tawe_recovers_c0_kc_l0_and_joint_noise_free(index):
    result = tawe_result(index, None)
    truth = PATIENTS[index]
    assert result.truth == {k: pytest.approx(truth[k]) if k != "joint" else truth[k] for k in truth}
    for key, error in result.relative_errors().items():
        assert abs(error) < 0.05, (key, error, result.summary())
    assert result.joint == truth["joint"], result.summary()
    assert result.scores[truth["joint"]] > 0.99
    assert sum(result.scores.values()) == pytest.approx(1.0)
    for key in identification.PARAMETERS:
        assert 0.0 < result.uncertainty[key] < math.inf
    # the paper's r_zθ regression (Eqs. 5-8) orders the variants: 0, +1, −1, +1/2 within the small-angle approx.
    expected = {"ellipsoidal": 0.0, "fe-rud": 1.0, "rud-fe": -1.0, "double-universal": 0.5}[truth["joint"]]
    assert result.twist_coefficient[0] == pytest.approx(expected, abs=0.12)


def test_tawe_realistic_sensors_larger_uncertainty_looser_bound():
    ideal, noisy = tawe_result(0, None), tawe_result(0, "realistic")
    assert noisy.sensor_noise == identification.REALISTIC
    for key in identification.PARAMETERS:
        assert noisy.uncertainty[key] > 3 * ideal.uncertainty[key], key
        error = abs(noisy.estimates[key] - noisy.truth[key])
        assert error < 4 * noisy.uncertainty[key], (key, noisy.summary())
    errors = noisy.relative_errors()
    assert abs(errors["c0"]) < 0.25 and abs(errors["kc"]) < 0.05 and abs(errors["l0"]) < 0.05, noisy.summary()
    assert noisy.joint == noisy.truth["joint"]
    assert noisy.residual["rotation"] > 10 * ideal.residual["rotation"]


def test_wrist_v0_imus_see_joint_and_l0_not_the_centre():
    patient = PATIENTS[3]
    result = identify(make("WristGym/Wrist-v1", patient), seconds=SECONDS, seed=0, **FAST)
    assert result.device == "imu"
    assert result.joint == patient["joint"]
    assert abs(result.relative_errors()["l0"]) < 0.05
    for key in ("c0", "kc"):
        assert math.isnan(result.estimates[key]) and result.uncertainty[key] == math.inf
    assert "not observable" in result.summary()


def test_seeded_determinism():
    def run(seed):
        return identify(make("WristGym/Wrist-v1", seconds=3.0), seconds=3.0, seed=seed, sensor_noise="realistic")
    a, b, c = run(4), run(4), run(5)
    for field in ("estimates", "uncertainty", "scores", "twist_coefficient", "residual"):
        np.testing.assert_equal(getattr(a, field), getattr(b, field))    # bitwise, NaN == NaN
    assert a.estimates["l0"] != c.estimates["l0"]


def test_realistic_encoders_are_quantised_and_seeded():
    env = make("WristGym/TAWE-v1", seconds=1.5)
    sensors = identification.sensor_model("realistic")
    args = (np.array([0.3, 0.1]), np.array([0.0, -0.05]), np.array([0.2, 0.3]), None, 1.0)
    record = identification._record(env, 1.5, 0, sensors, *args)
    counts = record["encoders"] / (2 * np.pi / 2**14)
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    again = identification._record(env, 1.5, 0, sensors, *args)
    assert np.array_equal(record["encoders"], again["encoders"])
    assert np.array_equal(record["torque"], again["torque"])
    ideal = identification._record(env, 1.5, 0, identification.sensor_model(None), *args)
    assert not np.allclose(ideal["encoders"] / (2 * np.pi / 2**14), np.round(ideal["encoders"] / (2 * np.pi / 2**14)))


@pytest.mark.parametrize("kwargs, name", [
    ({"seconds": -1.0}, "seconds"), ({"seconds": float("nan")}, "seconds"), ({"seconds": 60.0}, "seconds"),
    ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
    ({"sensor_noise": "noisy"}, "sensor_noise"), ({"sensor_noise": {"imu_nois": 0.1}}, "sensor_noise"),
    ({"sensor_noise": {"imu_noise": -0.1}}, "imu_noise"), ({"sensor_noise": {"encoder_bits": 2.5}}, "encoder_bits"),
    ({"sensor_noise": 3}, "sensor_noise"), ({"hand_mass": 0.0}, "hand_mass"), ({"amplitude": (2.0, 0.3)}, "amplitude"),
    ({"frequencies": (0.0, 0.1)}, "frequencies"), ({"gains": (float("inf"), 0.1)}, "gains"),
])
def test_bad_input_names_the_parameter(kwargs, name):
    env = make("WristGym/Wrist-v1", seconds=2.0)
    kwargs = {"seconds": 2.0, **kwargs}
    with pytest.raises(ValueError, match=name):
        identify(env, **kwargs)


def test_bad_env():
    with pytest.raises(ValueError, match="env"):
        identify(object())


def test_cli_identify_prints_estimates_and_truth(capsys):
    assert main(["identify", "--env", "WristGym/Wrist-v1", "--joint", "fe-rud", "--l0", "0.09",
                 "--seconds", "3", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert "l0" in out and "±" in out and "truth 90.0000 mm" in out and "joint = fe-rud" in out
    assert main(["identify", "--kc", "0.9", "--seconds", "2"]) == 2
    assert "kc" in capsys.readouterr().err


def test_cli_help_documents_identify(capsys):
    with pytest.raises(SystemExit):
        main(["identify", "--help"])
    out = capsys.readouterr().out
    for word in ("--noise", "--population", "--seconds", "encoders", "IMU"):
        assert word in out
