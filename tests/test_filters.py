"""wrist_gym.filters: frequency response against scipy.signal, causality, reset, bad input."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter, freqz, lfilter

from wrist_gym.filters import Butterworth2, HighPass1

FS = 500.0


def _response(filt, n=4096):
    """The filter's impulse response from rest, one channel."""
    filt.reset()
    impulse = np.zeros(n)
    impulse[0] = 1.0
    return np.array([filt.step([x])[0] for x in impulse])


@pytest.mark.parametrize("kind", ["lowpass", "highpass"])
@pytest.mark.parametrize("cutoff", [2.0, 20.0])
def test_butterworth2_matches_scipy(kind, cutoff):
    filt = Butterworth2(cutoff, FS, kind)
    b, a = butter(2, cutoff / (FS / 2), btype=kind)
    x = np.random.default_rng(0).normal(size=2000)
    np.testing.assert_allclose([filt.step([v])[0] for v in x], lfilter(b, a, x), rtol=1e-12, atol=1e-12)
    freqs = np.array([cutoff / 4, cutoff, cutoff * 4])
    _, h = freqz(_response(filt), worN=freqs, fs=FS)
    _, h_ref = freqz(b, a, worN=freqs, fs=FS)
    np.testing.assert_allclose(h, h_ref, rtol=1e-6, atol=1e-9)
    gain_db = 20 * np.log10(np.abs(h))
    assert gain_db[1] == pytest.approx(-10 * math.log10(2), abs=1e-6)          # -3 dB at the cutoff
    stop = gain_db[2] if kind == "lowpass" else gain_db[0]                      # two octaves into the stop band
    assert stop < -23.5                                   # 12 dB per octave (steeper near Nyquist: bilinear)


def test_highpass1_response():
    cutoff, dt = 1.5, 1.0 / FS
    filt = HighPass1(cutoff, dt)
    alpha = filt.alpha
    freqs = np.array([cutoff / 10, cutoff, cutoff * 10])
    _, h = freqz(_response(filt), worN=freqs, fs=FS)
    _, h_ref = freqz([alpha, -alpha], [1.0, -alpha], worN=freqs, fs=FS)
    np.testing.assert_allclose(h, h_ref, rtol=1e-6, atol=1e-9)
    gain_db = 20 * np.log10(np.abs(h))
    assert gain_db[1] == pytest.approx(-3.01, abs=0.05)
    assert gain_db[0] == pytest.approx(-20.0, abs=0.5)                          # 6 dB per octave below
    assert gain_db[2] == pytest.approx(0.0, abs=0.2)


def test_highpass1_two_roundings_of_one_coefficient():
    for f in (0.5, 1.0, 1.5, 3.0):
        rc, omega = HighPass1(f, 1 / FS, alpha="rc").alpha, HighPass1(f, 1 / FS, alpha="omega").alpha
        assert abs(rc - omega) <= math.ulp(rc)


def test_steady_start():
    low = Butterworth2(2.0, FS, "lowpass", channels=3, start="steady")
    assert np.array_equal(low.step([1.0, -2.0, 0.5]), [1.0, -2.0, 0.5])   # has seen the first sample forever
    high = Butterworth2(2.0, FS, "highpass", channels=1, start="steady")
    assert high.step([3.0])[0] == pytest.approx(0.0, abs=1e-12)
    hp = HighPass1(1.0, 1 / FS, start="steady")
    assert np.array_equal(hp.step([3.0, -1.0]), [0.0, 0.0])
    assert np.array_equal(HighPass1(1.0, 1 / FS).step([3.0]), [3.0 * HighPass1(1.0, 1 / FS).alpha])


@pytest.mark.parametrize("make", [lambda: Butterworth2(3.0, FS, "highpass", channels=2),
                                  lambda: Butterworth2(3.0, FS, "lowpass", channels=2, start="steady"),
                                  lambda: HighPass1(3.0, 1 / FS), lambda: HighPass1(3.0, 1 / FS, start="steady")])
def test_causal_and_reset_repeats(make):
    x = np.random.default_rng(1).normal(size=(300, 2))
    filt = make()
    first = np.array([filt.step(v) for v in x])
    filt.reset()
    assert np.array_equal(np.array([filt.step(v) for v in x]), first)
    changed = x.copy()
    changed[200:] += 1.0                                   # a change later leaves the earlier outputs alone
    fresh = make()
    again = np.array([fresh.step(v) for v in changed])
    assert np.array_equal(again[:200], first[:200]) and not np.array_equal(again[200:], first[200:])


def test_step_channel_is_step():
    a, b = Butterworth2(2.0, FS, "highpass", channels=2), Butterworth2(2.0, FS, "highpass", channels=2)
    for v in np.random.default_rng(2).normal(size=(100, 2)):
        assert np.array_equal(a.step(v), [b.step_channel(0, float(v[0])), b.step_channel(1, float(v[1]))])


@pytest.mark.parametrize("cutoff", [0.0, -1.0, 250.0, 300.0, math.nan, math.inf])
def test_bad_cutoff_names_the_parameter(cutoff):
    with pytest.raises(ValueError, match="cutoff_hz"):
        Butterworth2(cutoff, FS, "lowpass", name="cutoff_hz")
    with pytest.raises(ValueError, match="^cutoff"):
        Butterworth2(cutoff, FS, "highpass")
    with pytest.raises(ValueError, match="highpass_hz"):
        HighPass1(cutoff, 1 / FS, name="highpass_hz")


@pytest.mark.parametrize("bad", [0.0, -500.0, math.nan, math.inf])
def test_bad_rate_names_the_parameter(bad):
    with pytest.raises(ValueError, match="^fs"):
        Butterworth2(2.0, bad, "lowpass")
    with pytest.raises(ValueError, match="^dt"):
        HighPass1(2.0, bad)


def test_bad_kind_start_alpha_channels():
    with pytest.raises(ValueError, match="kind"):
        Butterworth2(2.0, FS, "bandpass")
    with pytest.raises(ValueError, match="start"):
        Butterworth2(2.0, FS, start="first")
    with pytest.raises(ValueError, match="alpha"):
        HighPass1(2.0, 1 / FS, alpha="tustin")
    with pytest.raises(ValueError, match="channels"):
        Butterworth2(2.0, FS, channels=0)
    with pytest.raises(ValueError, match="x must have 2"):
        Butterworth2(2.0, FS, channels=2).step([1.0])
