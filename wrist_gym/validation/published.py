"""The published human values the validation compares with, each with its source key (docs/references.md).

A value is a closed range [low, high] in the row's unit (a single published number gets the tolerance written
in its text), or no range where the sources give no number: the row then says so and its verdict is ``n/a``.
``verified=False`` marks a value that is commonly quoted but was not read in a source; its verdict is shown
with "(unverified)".
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Published:
    """A published value: its text as shown in the table, the range it stands for (None: no number), the
    source keys and whether the number was read in the source.

    :ivar text: the value as shown in the table
    :ivar low: the range's lower end (None: unbounded below, or no number where ``high`` is None too)
    :ivar high: the range's upper end (None: unbounded above, or no number where ``low`` is None too)
    :ivar source: the source keys of docs/references.md ("" where none was read)
    :ivar verified: whether the number was read in the source
    """

    text: str
    low: float | None = None
    high: float | None = None
    source: str = ""
    verified: bool = True

    def verdict(self, value: float | None) -> str:
        """``yes``/``no`` for a value inside/outside the range, ``n/a`` without a range or a value; unverified
        values add "(unverified)".

        :param value: the simulated value, in the range's unit (None: not measured)
        :returns: the table's "within?" entry
        """
        if self.low is None and self.high is None:
            return "n/a"
        if value is None or not math.isfinite(value):
            return "no" if self.verified else "no (unverified)"
        low = -math.inf if self.low is None else self.low
        high = math.inf if self.high is None else self.high
        answer = "yes" if low <= value <= high else "no"
        return answer if self.verified else f"{answer} (unverified)"


def _passive(f_hz, zeta):
    return (Published(f"{f_hz:g} Hz (±20 %)", 0.8 * f_hz, 1.2 * f_hz, "Davidson2017"),
            Published(f"{zeta:g} (±20 %)", 0.8 * zeta, 1.2 * zeta, "Davidson2017"))


NO_NUMBER = Published("no published number in the sources")

#: passive natural frequency and damping ratio, f = √(K/I)/2π and ζ = B/(2√(KI)) from the Charles-lab
#: inertia 0.003 / 0.003 kg·m², stiffness 0.992 / 2.920 N·m/rad and damping 0.028 / 0.082 N·m·s/rad
PASSIVE = {"FE": _passive(2.9, 0.26), "RUD": _passive(5.0, 0.44)}
HOLDING_STIFFNESS = Published("1–10 N·m/rad", 1.0, 10.0, "deSerres1991")
COCONTRACTION = Published("rises several-fold with co-contraction", 2.0, None, "deSerres1991")
LOAD_CORRECTION = Published("0.3–0.5 s", 0.3, 0.5, "Crago1976; Lee1975", verified=False)
HOLD_ERROR_AFTER_1S = Published("≤ 1° (a load corrected in 0.3–0.5 s)", 0.0, 1.0, "Crago1976; Lee1975",
                                verified=False)
#: wrist flexor (FCR) stretch-reflex latencies as quoted from abstracts of stretch studies; no paper was read
SHORT_LATENCY = Published("20–30 ms (FCR stretch reflex; no paper verified)", 20.0, 30.0, "", verified=False)
LONG_LATENCY = Published("45–55 ms (FCR stretch reflex; no paper verified)", 45.0, 55.0, "", verified=False)
#: Delp et al. 1996, 10 males: mean ± sd, N·m (within: inside mean ± sd)
STRENGTH = {name: Published(f"{mean:g} ± {sd:g} N·m", mean - sd, mean + sd, "Delp1996")
            for name, (mean, sd) in {"flexion": (12.2, 3.7), "extension": (7.1, 2.1), "radial": (11.0, 2.0),
                                     "ulnar": (9.5, 2.2)}.items()}
MIN_JERK_PEAK = Published("1.875 · A / T (ratio 1 ± 0.1)", 0.9, 1.1, "Flash1985")
TRACKING_LAG = Published("no published number in the sources (a visual reaction is 150–200 ms, unverified)")
#: the clinical bands of the presets' tremor classes, Hz
BANDS = {"parkinsonian": Published("3–8 Hz", 3.0, 8.0, "Sensors2019"),
         "essential": Published("4–12 Hz", 4.0, 12.0, "Sensors2019"),
         "pathological": Published("3–12 Hz", 3.0, 12.0, "Kulkarni2024")}
#: physiological tremor, the mechanical-reflex resonance of the hand (the band as in [Sensors2019]; the amplitude
#: quoted from Lakie's work was not read)
PHYSIOLOGICAL_BAND = Published("8–12 Hz", 8.0, 12.0, "Sensors2019")
AMPLITUDE = {"parkinsonian": Published("1–10° (rest, peak-to-peak)", 1.0, 10.0, "", verified=False),
             "essential": Published("0.5–5° (postural, peak-to-peak)", 0.5, 5.0, "", verified=False)}
#: wrist FE tremor acceleration ≈ 13 rad/s² in 3–12 Hz (Rocon et al. 2004 as cited by Kulkarni et al. 2024); a
#: single population number: within a factor of 2
FE_ACCELERATION = Published("≈ 13 rad/s² amplitude (within × 2)", 6.5, 26.0, "Kulkarni2024")
#: the ladder's rungs are placed by Elble's rating rows; the population acceleration is one typical patient's
RATED_ACCELERATION = Published("no published number for a rating (the rating row places it)")
#: Davidson & Charles compile 0.003 kg·m² for FE and RUD about the wrist centre; de Leva's hand about the same
#: centre is checked against it (±20 %)
INERTIA = Published("0.003 kg·m² (±20 %)", 0.0024, 0.0036, "Davidson2017")
#: the ellipsoidal joint turns RUD about a centre (c_b² − c_0²)/c_0 distal to FE's (25 mm for the paper's
#: spheroid), so its effective RUD inertia is below the inertia about the wrist centre
JOINT_INERTIA = Published("no published number (the joint's kinematics: see the wrist-centre row)")
#: inside a device the measured response is the wrist's and the device's: the published numbers are the bare
#: wrist's (compared on the bare-wrist id) and no source gives the worn device's
INSIDE_DEVICE = Published("no published number for the wrist inside the unpowered device (the bare wrist's id "
                          "is compared)")
RATED_INSIDE_DEVICE = Published("no published number: a clinical rating is taken without a device (compared on "
                                "the bare wrist's id)")
FE_OVER_RUD_ESSENTIAL = Published("FE ≥ RUD (ratio ≥ 1)", 1.0, None, "Pigg2020")
ELBLE = Published("log₁₀ T ≈ 0.5 R − 2 (T in cm): the preset gives no rating R", source="Elble2006")
#: the lever that turns Elble's displacement T into a wrist angle (the peak displacement 0.1 m from the wrist, the
#: convention of the severity presets in wrist_gym.tremor)
ELBLE_LEVER = 0.1


def elble(rating: float) -> Published:
    """The FE tremor angle of a clinical rating R: T = 10^(0.5 R − 2) cm (Elble et al. 2006) as a peak displacement
    ``ELBLE_LEVER`` from the wrist, RMS angle T/(√2 · lever); within half a rating point (× 10^(±0.25)).

    :param rating: the 0–4 rating
    :returns: the published value in degrees
    """
    angle = math.degrees(10 ** (0.5 * rating - 2) / 100 / (math.sqrt(2) * ELBLE_LEVER))
    return Published(f"{angle:.2g}° RMS (rating {rating:g} ± 0.5)", angle * 10 ** -0.25, angle * 10 ** 0.25,
                     "Elble2006")
#: compared on the ladder's strongest damper only (B = 5 N·m·s/rad: about 30 times the free wrist's impedance at
#: 5 Hz, a damper that dominates the wrist as the metamaterial damper of [Kulkarni2024] does; the source gives no
#: B, so the weaker rungs have no published number)
VISCOUS_REDUCTION = Published("20–30 dB (a damper dominating the wrist's impedance; B not given)", 20.0, 30.0,
                              "Kulkarni2024")
MONOTONE = Published("reduction rises with B (physics)", 1.0, 1.0, "")
