"""The human hand, its coupled passive impedance in MuJoCo, the person tuned for it, and the old ids unchanged."""
import pathlib

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym import controllers
from wrist_gym.parameters import (COUPLED_PASSIVE_IMPEDANCE, HUMAN_BODY_MASS, HUMAN_HAND_LENGTH, NOMINAL_PATIENT,
                                  make_parameters, nominal_patient_parameters)
from wrist_gym.tasks import device_info
from wrist_gym.tremor import make_tremor

FS = 500
NEW_IDS = ("WristGym/Wrist-v2", "WristGym/TAWE-v2", "WristGym/WristSuppress-v1", "WristGym/TAWESuppress-v1")


# --- the ids that must not change ---------------------------------------------------------------------------
# Rows (obs, reward, tremor torque, angles, velocities) of 0.5 s episodes, seed 7, written with the code before
# the human-hand versions existed: the paper's-hand ids stay bit for bit (compared to 1e-9 across CPUs).
OLD_GOLDEN = pathlib.Path(__file__).parent / "data" / "old_ids_golden.npz"


def golden_rows(key):
    env_id, reference, tremor, name = key.split("|")
    env = gymnasium.make(env_id, reference=reference, tremor=tremor, episode_seconds=0.5)
    ctrl = controllers.make(name, env)
    obs, info = env.reset(seed=7)
    ctrl.reset(seed=7)
    rows, done = [], False
    while not done:
        obs, reward, terminated, truncated, info = env.step(ctrl.act(obs, device_info(info)))
        rows.append(np.concatenate([obs, [reward], info["tremor_torque"], info["angles"], info["velocities"]]))
        done = terminated or truncated
    return np.asarray(rows)


@pytest.mark.parametrize("key", sorted(np.load(OLD_GOLDEN).files))
def test_paper_hand_ids_are_unchanged(key):
    np.testing.assert_allclose(golden_rows(key), np.load(OLD_GOLDEN)[key], rtol=0, atol=1e-9)


@pytest.mark.parametrize("env_id", ["WristGym/Wrist-v1", "WristGym/WristSuppress-v0"])
def test_old_ids_keep_the_papers_hand(env_id):
    params = gymnasium.make(env_id).unwrapped.wrist.params
    assert params.mass == 1.0 and params.com[2] == 0.10 and not params.coupled


# --- the human hand -----------------------------------------------------------------------------------------
def test_human_hand_inertia_is_anthropometric():
    """Inertia about the wrist 2–4e-3 kg·m² (Davidson & Charles 2017: 3e-3 in FE and RUD), mass 0.61 % of the
    body mass, the gravity moment at neutral 0.25–0.40 N·m (the paper's hand: 0.98)."""
    wrist = wrist_gym.Wrist(hand="human")
    inertia = wrist.reference_model().mass_matrix(np.zeros(2)).diagonal()
    assert np.all((inertia > 2e-3) & (inertia < 4e-3)), inertia
    assert wrist.params.mass == pytest.approx(0.0061 * HUMAN_BODY_MASS)
    assert wrist.params.com[2] == pytest.approx(0.36 * HUMAN_HAND_LENGTH, rel=0.01)
    gravity = -wrist.reference_model().gravity_torque(np.zeros(2))[0]
    assert 0.25 < gravity < 0.40, gravity
    # MuJoCo's own mass matrix, projected onto (q1, q2), is the same hand
    import mujoco
    full = np.zeros((wrist.model.nv, wrist.model.nv))
    mujoco.mj_fullM(wrist.model, wrist.data, full)
    tangent = wrist.tangent_map()
    np.testing.assert_allclose((tangent.T @ full @ tangent).diagonal(), inertia, rtol=1e-3)


def test_human_hand_scales_with_body_mass_and_hand_length():
    base = make_parameters("human")
    heavy = make_parameters("human", body_mass=2 * HUMAN_BODY_MASS)
    long = make_parameters("human", hand_length=1.1 * HUMAN_HAND_LENGTH)
    assert heavy.mass == pytest.approx(2 * base.mass)
    np.testing.assert_allclose(heavy.inertia_matrix, 2 * base.inertia_matrix)
    assert long.com[2] == pytest.approx(1.1 * base.com[2])
    np.testing.assert_allclose(long.inertia_matrix, 1.21 * base.inertia_matrix)
    # the RUD axis (about hand x, the palm's width) has the larger inertia about the centre of mass
    assert base.inertia_matrix[0, 0] > base.inertia_matrix[1, 1] > base.inertia_matrix[2, 2]


@pytest.mark.parametrize("kwargs, name", [({"body_mass": 5.0}, "body_mass"), ({"hand_length": 1.9}, "hand_length"),
                                          ({"body_mass": float("nan")}, "body_mass"), ({"phi0": 1e-3}, "phi0")])
def test_bad_human_hand_parameters_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        make_parameters("human", **kwargs)


def test_nominal_patient_is_the_human_hand():
    assert NOMINAL_PATIENT["hand"] == "human"
    nominal = nominal_patient_parameters()
    patient = gymnasium.make("WristGym/WristSuppress-v1").unwrapped.wrist.params
    assert nominal == patient


@pytest.mark.parametrize("env_id", NEW_IDS)
def test_new_ids_are_the_human_hand(env_id):
    env = gymnasium.make(env_id, episode_seconds=0.1)
    params = env.unwrapped.wrist.params
    assert params == make_parameters("human", **COUPLED_PASSIVE_IMPEDANCE)
    env.reset(seed=0)
    env.step(np.zeros(2))


# --- the passive impedance with its coupling, in MuJoCo ----------------------------------------------------
@pytest.mark.parametrize("joint", wrist_gym.JOINT_TYPES)
def test_mujoco_passive_force_is_the_coupled_impedance(joint):
    """MuJoCo's passive force on (q1, q2) is −K q − B q̇ with Davidson & Charles' coupled 2×2 matrices."""
    wrist = wrist_gym.Wrist(joint=joint, hand="human", **COUPLED_PASSIVE_IMPEDANCE)
    stiffness = np.array([[0.992, -0.099], [-0.099, 2.920]])
    damping = np.array([[0.028, -0.003], [-0.003, 0.082]])
    np.testing.assert_array_equal(wrist.params.stiffness_matrix, stiffness)
    np.testing.assert_array_equal(wrist.params.damping_matrix, damping)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, dq = rng.uniform(-0.4, 0.4, 2), rng.uniform(-2, 2, 2)
        wrist.set_angles(*q, *dq)
        passive = wrist.tangent_map().T @ (wrist.data.qfrc_spring + wrist.data.qfrc_damper)
        np.testing.assert_allclose(passive, -stiffness @ q - damping @ dq, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wrist.reference_model().passive_torque(q, dq), -stiffness @ q - damping @ dq,
                                   rtol=0, atol=1e-15)
    # a stiffness step of 0.1 rad in FE alone pulls RUD (the coupling has a sign: + FE gives + RUD torque)
    wrist.set_angles(0.1, 0.0)
    passive = wrist.tangent_map().T @ wrist.data.qfrc_spring
    assert passive[1] == pytest.approx(0.0099, rel=1e-9)


def test_reduced_model_follows_mujoco_with_the_coupling():
    wrist = wrist_gym.Wrist(hand="human", gravity=False, **COUPLED_PASSIVE_IMPEDANCE)
    wrist.set_angles(0.2, 0.0)
    for _ in range(300):
        wrist.step()
    states = wrist.reference_model().simulate(np.array([0.2, 0.0]), np.zeros(2), lambda t, q, dq: np.zeros(2),
                                              0.001, 300)
    np.testing.assert_allclose(wrist.angles(), states[-1, :2], atol=2e-4)
    assert abs(wrist.angles()[1]) > 5e-4                  # the FE release moved RUD through the coupling


def test_indefinite_coupling_is_refused():
    with pytest.raises(ValueError, match="stiffness_coupling"):
        make_parameters("human", stiffness=(1.0, 1.0), stiffness_coupling=1.5)
    with pytest.raises(ValueError, match="damping_coupling"):
        make_parameters("human", damping=(0.0, 0.1), damping_coupling=0.01)


# --- the person tuned for the human hand --------------------------------------------------------------------
BARE, TAWE = "WristGym/WristSuppress-v1", "WristGym/TAWESuppress-v1"


def hold(env_id, seconds, torque=None, tremor="none", seed=0, **kwargs):
    """Angles (n, 2) and muscle effort (n,) of a hold at neutral with a device torque ``torque(t)``."""
    env = gymnasium.make(env_id, episode_seconds=seconds, reset_noise_scale=0.0, reference="hold", tremor=tremor,
                         **kwargs)
    env.reset(seed=seed)
    angles, effort = [], []
    for k in range(int(seconds * FS)):
        _, _, terminated, truncated, info = env.step(torque(k / FS) if torque else np.zeros(2))
        angles.append(info["angles"]), effort.append(info["muscle_effort"])
        assert not terminated
    return np.asarray(angles), np.asarray(effort)


def band(x, low, high):
    from scipy.signal import butter, sosfiltfilt
    sos = butter(4, [low, high] if low else high, "bandpass" if low else "lowpass", fs=FS, output="sos")
    return sosfiltfilt(sos, x, axis=0)


@pytest.mark.parametrize("axis", [0, 1])
def test_a_torque_pulse_rings_at_most_two_cycles(axis):
    """0.5 N·m for 20 ms: at most four extrema above 10 % of the peak, settled within 0.5 s."""
    def pulse(t):
        u = np.zeros(2)
        u[axis] = 0.5 if 0.5 <= t < 0.52 else 0.0
        return u
    angles, _ = hold(BARE, 1.5, pulse, person_kwargs={"motor_noise": 0.0})
    x = angles[int(0.5 * FS):, axis] - angles[int(0.45 * FS), axis]
    peak = np.abs(x).max()
    extrema = [i for i in range(1, len(x) - 1) if abs(x[i]) > 0.1 * peak and (x[i] - x[i - 1]) * (x[i + 1] - x[i]) <= 0]
    assert len(extrema) <= 4, len(extrema)
    assert np.flatnonzero(np.abs(x) > 0.1 * peak)[-1] / FS < 0.5


def test_holding_stiffness_and_load_correction():
    """A 0.5 N·m step load: the stiffness before the voluntary reaction (mean deflection 0.10–0.15 s) 1–10 N·m/rad,
    rising several-fold with co-contraction at an effort cost; the deflection corrected to 1/e and to within 1°
    within 0.5 s (a person corrects a sustained load in 0.3–0.5 s)."""
    def load(t):
        return np.array([0.5, 0.0]) if t >= 0.5 else np.zeros(2)
    results = {}
    for level in (None, 0.5):
        kwargs = {"motor_noise": 0.0, **({"cocontraction": level} if level else {})}
        angles, effort = hold(BARE, 3.0, load, person_kwargs=kwargs)
        base, _ = hold(BARE, 3.0, person_kwargs=kwargs)
        x = (angles - base)[int(0.5 * FS):, 0]
        peak = int(np.argmax(np.abs(x)))
        back = np.flatnonzero(np.abs(x[peak:]) < np.exp(-1) * abs(x[peak]))
        outside = np.flatnonzero(np.abs(x) > np.radians(1.0))
        within = outside[-1] + 1 if outside.size else 0
        stiffness = 0.5 / abs(x[int(0.10 * FS):int(0.15 * FS) + 1].mean())
        results[level] = (stiffness, (peak + back[0]) / FS, within / FS, effort[: int(0.5 * FS)].mean())
    stiffness, correction, within, effort = results[None]
    assert 1.0 < stiffness < 10.0, stiffness
    assert correction < 0.5 and within < 0.5, (correction, within)
    assert results[0.5][0] > 2 * stiffness and results[0.5][3] > 3 * effort


def test_person_holds_inside_tawe_within_a_degree():
    angles, _ = hold(TAWE, 2.0)
    assert np.degrees(np.abs(angles[FS:]).max()) < 1.0


def test_tremor_does_not_manufacture_slow_drift():
    """Push-pull around the co-contraction: the activation asymmetry does not rectify the tremor into a
    voluntary-band wander (the paper's-hand person: 0.6° below 2 Hz)."""
    angles, _ = hold(BARE, 6.0, tremor="narrowband-parkinsonian", seed=1)
    slow = np.degrees(band(angles[FS:] - angles[FS:].mean(0), 0, 2.0).std(axis=0))
    assert np.all(slow < 0.2), slow


def test_motor_noise_gives_physiological_tremor():
    """With no pathological tremor, signal-dependent motor noise (Harris & Wolpert 1998) and the central 8–12 Hz
    modulation move the hand by hundredths of a degree, below Elble's rating 1, with the spectrum's peak above
    2 Hz inside 8–12 Hz; seeded; none without either."""
    from scipy.signal import welch
    angles, _ = hold(BARE, 6.0, seed=2)
    physiological = np.degrees(band(angles[FS:], 8, 12).std(axis=0))
    assert np.all((physiological > 0.003) & (physiological < 0.05)), physiological
    f, p = welch(angles[FS:, 0] - angles[FS:, 0].mean(), fs=FS,
                 nperseg=2 * FS)
    above = f > 2.0
    assert 8.0 <= f[above][np.argmax(p[above])] <= 12.0
    again, _ = hold(BARE, 6.0, seed=2)
    np.testing.assert_array_equal(angles, again)
    quiet, _ = hold(BARE, 4.0, seed=2, person_kwargs={"motor_noise": 0.0, "physiological_tremor": 0.0})
    assert np.degrees(band(quiet[FS:], 8, 12).std(axis=0)).max() < 1e-3


def test_human_person_parameters_name_the_parameter():
    with pytest.raises(ValueError, match="cocontraction"):
        gymnasium.make(BARE, person_kwargs={"cocontraction": 1.5})
    with pytest.raises(ValueError, match="person preset"):
        gymnasium.make(BARE, person_kwargs={"preset": "athlete"})
    assert gymnasium.make(BARE).unwrapped.task.person.params.motor_noise > 0
    assert gymnasium.make("WristGym/WristSuppress-v0").unwrapped.task.person.params.motor_noise == 0


# --- the tremor severity ladder -----------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["parkinsonian", "essential"])
def test_tremor_ladder_follows_elble(kind):
    """mild / severe at ratings 2 / 4 (Elble et al. 2006: 0.41° / 4.1° FE RMS) within a factor 1.6; FE ≥ RUD."""
    targets = {"mild": 0.41, "severe": 4.1}
    for level, target in targets.items():
        angles, _ = hold(BARE, 4.0, tremor=f"{kind}-{level}", seed=1)
        rms = np.degrees(band(angles[FS:], 3, 12).std(axis=0))
        assert target / 1.6 < rms[0] < target * 1.6, (level, rms)
        assert rms[0] >= rms[1], rms


def test_the_human_hand_resizes_the_papers_tremor_torques_and_keeps_fe_above_rud():
    """On the human hand the papers' essential torques are resized to the published kinematics (FE acceleration
    ≈ 13 rad/s², within × 2; 0.5–5° peak-to-peak) with FE ≥ RUD; the paper's hand keeps the papers' torques."""
    assert make_tremor("essential").scale == 0.1 and make_tremor("essential", hand="human").scale == 0.035
    assert make_tremor("essential", hand="human", scale=0.2).scale == 0.2
    with pytest.raises(ValueError, match="valid: paper, tawe, human"):
        make_tremor("essential", hand="robot")
    for preset in ("essential", "narrowband-essential"):
        angles, _ = hold(BARE, 5.0, tremor=preset, seed=3)
        x = band(angles[FS:], 3, 12)
        rms = np.degrees(x.std(axis=0))
        acceleration = np.sqrt(2) * np.gradient(np.gradient(x[:, 0])) .std() * FS ** 2
        assert 6.5 < acceleration < 26.0, (preset, acceleration)
        assert rms[0] >= rms[1], (preset, rms)
        assert 0.5 < np.degrees(np.ptp(x[:, 0])) < 5.0


def test_the_oscillator_varies_across_seeds_around_its_nominal_values_on_the_human_hand():
    """The human hand's oscillator draws its frequency (sd 8 %) and amplitudes (sd 20 %) per episode; the
    paper's hand keeps the nominal oscillator every episode."""
    drawn = []
    for seed in range(40):
        tremor = make_tremor("oscillator", hand="human")
        tremor.start(np.random.default_rng(seed), 10, 0.002)
        drawn.append((tremor.frequencies[0], *tremor.oscillator.amplitude))
    frequency, fe, rud = np.asarray(drawn).T
    assert 0.03 < frequency.std() / 5.0 < 0.13 and abs(frequency.mean() - 5.0) < 0.25
    assert 0.1 < fe.std() / 0.2 < 0.3 and abs(fe.mean() / 0.2 - 1) < 0.15 and abs(rud.mean() / 0.2 - 1) < 0.15
    paper = make_tremor("oscillator")
    paper.start(np.random.default_rng(0), 10, 0.002)
    assert paper.frequencies == (5.0,) and tuple(paper.oscillator.amplitude) == (0.2, 0.1)


# --- shipped policies name their plant ---------------------------------------------------------------------
def test_shipped_policies_run_only_on_the_hand_they_were_trained_on():
    """A human-hand id runs the policy trained on the human hand; where none was (SAC in the assist task) the
    paper's-hand policy is refused, naming both hands."""
    pytest.importorskip("torch")
    for algo, env_id in (("sac", BARE), ("ars", BARE), ("ars", "WristGym/Wrist-v2")):
        ctrl = controllers.make(algo, gymnasium.make(env_id))
        assert ctrl.policy.config["trained_for"]["hand"] == "human", (algo, env_id)
    with pytest.raises(ValueError, match="hand human") as error:
        controllers.make("sac", gymnasium.make("WristGym/Wrist-v2"))
    assert "hand paper" in str(error.value)


def test_nominal_controller_on_the_human_hand_sees_the_nominal_patient():
    env = gymnasium.make(BARE, body_mass=90.0)
    ctrl = controllers.make("damping", env, plant_model="nominal")
    assert ctrl.plant.wrist.params == nominal_patient_parameters()
    assert env.unwrapped.wrist.params.mass > ctrl.plant.wrist.params.mass
