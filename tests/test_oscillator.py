"""The Van der Pol limit-cycle tremor generator (wrist_gym.oscillator), stepping a Wrist directly."""
import numpy as np
import pytest
from scipy.signal import welch

import wrist_gym
from wrist_gym.oscillator import PRESETS, VanDerPolTremor

DT = 0.001


def drive(preset, seconds=8.0, damping=0.0, seed=0):
    """A horizontal-forearm wrist without gravity but with its passive impedance, driven by the oscillator's
    muscle torque; an optional viscous device −b q̇ through apply_torque. Returns (angles, torques)."""
    wrist = wrist_gym.Wrist(gravity=False, **wrist_gym.PASSIVE_IMPEDANCE)
    tremor = VanDerPolTremor.preset(preset).reset(np.random.default_rng(seed))
    steps = int(round(seconds / DT))
    angles, torques = np.empty((steps, 2)), np.empty((steps, 2))
    torque = tremor.torque()
    for i in range(steps):
        q, dq = wrist.angles(), wrist.velocities()
        wrist.apply_muscle_torque(*torque)
        wrist.apply_torque(*(-damping * dq))
        wrist.step()
        torque = tremor.step(DT, q, dq)
        angles[i], torques[i] = wrist.angles(), torque
    return angles, torques


@pytest.mark.parametrize("preset", list(PRESETS))
def test_in_band_power_of_the_angle(preset):
    angles, torques = drive(preset)
    settled = angles[2000:]
    f, p = welch(settled - settled.mean(axis=0), fs=1 / DT, nperseg=2048, axis=0)
    low, high = PRESETS[preset]["band"]
    above = f > 2.0
    inside = (f >= low) & (f <= high)
    fraction = p[inside].sum(axis=0) / p[above].sum(axis=0)
    peak = f[np.argmax(p[:, 0])]
    amplitude = 0.5 * np.ptp(torques[2000:], axis=0)
    print(f"{preset}: in-band fraction {fraction.round(4)}, peak {peak:.2f} Hz, torque amplitude {amplitude.round(3)} N·m")
    assert np.all(fraction >= 0.9)
    assert abs(peak - PRESETS[preset]["frequency"]) < 1.0
    np.testing.assert_allclose(amplitude, PRESETS[preset]["amplitude"], rtol=0.15)   # calibrated on this wrist


@pytest.mark.parametrize("preset", list(PRESETS))
def test_a_damping_device_lowers_the_tremor(preset):
    free_angles, free_torques = drive(preset, seconds=5.0)
    angles, torques = drive(preset, seconds=5.0, damping=0.5)    # N·m·s/rad, about M ω at 5 Hz
    settled = slice(2000, None)
    free_amp, damped_amp = np.ptp(free_angles[settled], axis=0), np.ptp(angles[settled], axis=0)
    free_tau, damped_tau = np.ptp(free_torques[settled], axis=0), np.ptp(torques[settled], axis=0)
    print(f"{preset}: angle p-p {free_amp.round(4)} -> {damped_amp.round(4)} rad; "
          f"torque p-p {free_tau.round(3)} -> {damped_tau.round(3)} N·m")
    assert np.all(damped_amp < 0.8 * free_amp)
    # the oscillator itself reacts (an additive tremor's torque would not change)
    assert np.all(damped_tau < 0.95 * free_tau)


def test_without_feedback_the_torque_ignores_the_limb():
    rng = np.random.default_rng(3)
    a = VanDerPolTremor.preset("parkinsonian", feedback=0.0).reset(np.random.default_rng(3))
    b = VanDerPolTremor.preset("parkinsonian", feedback=0.0).reset(rng)
    for _ in range(500):
        ta = a.step(DT, np.zeros(2), np.zeros(2))
        tb = b.step(DT, np.zeros(2), np.array([1.0, -1.0]))
    np.testing.assert_allclose(ta, tb)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="valid presets: parkinsonian, essential"):
        VanDerPolTremor.preset("physiological")
    with pytest.raises(ValueError, match="frequency"):
        VanDerPolTremor(frequency=-5.0)
    with pytest.raises(ValueError, match="amplitude"):
        VanDerPolTremor(amplitude=(0.2, 0.1, 0.3))
    tremor = VanDerPolTremor().reset(np.random.default_rng(0))
    with pytest.raises(ValueError, match="dt"):
        tremor.step(0.0, np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="dq"):
        tremor.step(DT, np.zeros(2), np.array([np.nan, 0.0]))
