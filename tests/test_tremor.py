"""Tremor generators: in-band power, seeding, overrides, the recorded replay, bad input."""
import numpy as np
import pytest
from scipy.signal import welch

from wrist_gym.tremor import PRESETS, make_tremor

FS = 500.0
N = int(60 * FS)


def in_band_fraction(torque, band, widen=0.0):
    """Fraction of Welch-PSD power inside band ± (widen + the Hann main-lobe half-width of 2 bins)."""
    f, p = welch(torque, fs=FS, nperseg=int(10 * FS), axis=0)
    df = f[1] - f[0]
    inside = (f >= band[0] - widen - 2 * df) & (f <= band[1] + widen + 2 * df)
    return p[inside].sum(axis=0) / p.sum(axis=0)


@pytest.mark.parametrize("name,band", [("parkinsonian", (3, 6)), ("essential", (4, 12)), ("jbme", (4, 8))])
def test_presets_put_95_percent_of_power_in_their_band(name, band):
    tremor = make_tremor(name)
    assert tremor.band == band
    torque = tremor.reset(np.random.default_rng(1), N, 1 / FS)
    fraction = in_band_fraction(torque, band)
    rms = np.sqrt((torque**2).mean(axis=0))
    print(f"{name}: in-band power {fraction.round(4)}, RMS {rms.round(3)} N·m")
    assert np.all(fraction >= 0.95)
    assert np.all(rms > 0.05)


def test_published_amplitudes():
    """RA-L: 7 coefficients U(±0.1) → about 0.15 N·m RMS; J. Biomech. Eng.: about 0.34 N·m RMS."""
    rng = np.random.default_rng(0)
    rms = lambda name: np.mean([np.sqrt((make_tremor(name).reset(rng, 5000, 0.002) ** 2).mean())
                                for _ in range(40)])
    assert 0.11 < rms("parkinsonian") < 0.20
    assert 0.28 < rms("jbme") < 0.42


def test_options_rms_ratio_band_and_components():
    tremor = make_tremor("essential", rms=(0.3, 0.2), n_components=5, band=(5.0, 7.0))
    torque = tremor.reset(np.random.default_rng(2), N, 1 / FS)
    np.testing.assert_allclose(np.sqrt((torque**2).mean(axis=0)), [0.3, 0.2], rtol=0.02)
    assert len(tremor.frequencies) == 5
    assert np.all(in_band_fraction(torque, (5.0, 7.0)) >= 0.95)
    ratio = make_tremor("parkinsonian", rud_ratio=0.5).reset(np.random.default_rng(3), N, 1 / FS)
    r = np.sqrt((ratio**2).mean(axis=0))
    assert r[1] / r[0] == pytest.approx(0.5, rel=0.02)


def test_modulation_and_drift_stay_near_the_band():
    am = make_tremor("parkinsonian", am_depth=0.5, am_hz=0.2).reset(np.random.default_rng(4), N, 1 / FS)
    envelope = np.abs(am[:N, 0]).reshape(-1, 500).max(axis=1)          # per-second peaks vary
    assert envelope.max() > 1.4 * envelope.min()
    assert np.all(in_band_fraction(am, (3, 6), widen=0.2) >= 0.95)
    drift = make_tremor("parkinsonian", drift_hz=1.5, drift_period=10.0)
    torque = drift.reset(np.random.default_rng(5), N, 1 / FS)
    assert np.all(in_band_fraction(torque, (3, 6), widen=1.5) >= 0.95)
    assert np.any(in_band_fraction(torque, (3, 6)) < 0.95)           # it really moved


def test_same_generator_state_gives_the_same_tremor():
    a = make_tremor("jbme").reset(np.random.default_rng(11), 1000, 0.002)
    b = make_tremor("jbme").reset(np.random.default_rng(11), 1000, 0.002)
    c = make_tremor("jbme").reset(np.random.default_rng(12), 1000, 0.002)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_none_is_zero():
    assert not make_tremor("none").reset(np.random.default_rng(0), 100, 0.002).any()


def test_recorded_replays_and_resamples(tmp_path):
    t = np.arange(0, 2.0, 0.001)
    fe, rud = 0.3 * np.sin(2 * np.pi * 5 * t), 0.1 * np.cos(2 * np.pi * 4 * t)
    path = tmp_path / "tremor.csv"
    np.savetxt(path, np.column_stack([t, fe, rud]), delimiter=",", header="time,fe,rud", comments="")
    tremor = make_tremor("recorded", path=path)
    torque = tremor.reset(np.random.default_rng(0), 1500, 0.002)        # 3 s: wraps after 2 s
    times = np.arange(1501) * 0.002
    np.testing.assert_allclose(torque[:900, 0], 0.3 * np.sin(2 * np.pi * 5 * times[:900]), atol=2e-4)
    np.testing.assert_allclose(torque[1000:1100], torque[0:100], atol=2e-3)


def test_bad_names_and_options():
    with pytest.raises(ValueError, match="valid tremors: " + ", ".join(PRESETS)):
        make_tremor("cerebellar")
    with pytest.raises(ValueError, match="unknown tremor option"):
        make_tremor("parkinsonian", amplitude=1.0)
    with pytest.raises(ValueError, match="band"):
        make_tremor("essential", band=(8.0, 4.0))
    with pytest.raises(ValueError, match="path"):
        make_tremor("recorded")
