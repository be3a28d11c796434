"""The tuning harness (``wrist-gym tune``, :mod:`wrist_gym.benchmarks.tuning`) and the tuning cards that
``controllers.make`` reads: the budget in env steps is counted and never exceeded, a resumed study continues
without restarting or counting twice, the objective pays for distortion and resistance beyond the caps, the
tuning scenarios are not the benchmark's, and a card's parameters are the defaults an explicit kwarg overrides."""
from __future__ import annotations

import copy
import json

import gymnasium
import numpy as np
import pytest

import wrist_gym  # noqa: F401
from wrist_gym import cli, controllers
from wrist_gym.benchmarks import suites, tuning
from wrist_gym.controllers import tuned
from wrist_gym.controllers.base import Controller
from wrist_gym.tasks import DEVICE_INFO_KEYS

pytest.importorskip("optuna")

ENV = "WristGym/WristSuppress-v1"
#: one scenario, one seed, 1 s (500 steps): a trial costs 500 env steps, the reference runs 1000
TINY = '''
name = "tune-tiny"
version = 1
task = "suppress"
seeds = 1
first_seed = 1000
device = "realistic"
plant_model = "nominal"

[scenarios]
envs = ["WristGym/WristSuppress-v1"]
motions = [["hold", "narrowband-parkinsonian"]]
episode_seconds = 1.0
'''
TRIAL, REFERENCES = 500, 1000


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tune-tiny.toml"
    path.write_text(TINY)
    return str(path)


def _trial_steps(out):
    import optuna
    from optuna.storages.journal import JournalFileBackend, JournalStorage
    storage = JournalStorage(JournalFileBackend(str(out / f"damping@{ENV.replace('/', '_')}" / "study.journal")))
    study = optuna.load_study(study_name=f"damping@{ENV}", storage=storage)
    return [t.user_attrs["steps"] for t in study.trials]


def test_the_budget_is_counted_in_env_steps_and_never_exceeded(tiny, tmp_path):
    result = tuning.tune("damping", suite=tiny, budget=2_900, out=tmp_path / "out", progress=False)
    # the reference runs and every trial's episodes count; a trial starts only if it fits
    assert result.trials == (2_900 - REFERENCES) // TRIAL == 3
    assert result.steps_used == REFERENCES + 3 * TRIAL <= 2_900
    assert _trial_steps(tmp_path / "out") == [TRIAL] * 3
    card = json.loads(result.card_path.read_text())
    assert (card["budget_steps"], card["steps_used"], card["trials"]) == (2_900, 2_500, 3)
    assert card["seeds"] == [1000] and card["suite"]["name"] == "tune-tiny" and card["sampler"] == "tpe"
    # the first trial is the controller's own default, the card holds the best trial
    assert card["objective"]["defaults"]["parameters"] == {"damping": 0.4959}
    assert card["objective"]["value"] >= card["objective"]["defaults"]["value"]
    tuned.check_card(card, "the card", "damping", ENV, controllers.tunable("damping"))
    with pytest.raises(ValueError, match="too small.*at least 1,500"):
        tuning.tune("damping", suite=tiny, budget=1_499, out=tmp_path / "other", progress=False)


def test_a_rerun_continues_the_study_and_counts_the_steps_already_spent(tiny, tmp_path, monkeypatch):
    out = tmp_path / "out"
    first = tuning.tune("damping", suite=tiny, budget=2_000, out=out, progress=False)
    assert (first.trials, first.steps_used) == (2, 2_000)
    played = []
    original = tuning.play_episode
    monkeypatch.setattr(tuning, "play_episode", lambda *a, **k: played.append(a[1]) or original(*a, **k))
    same = tuning.tune("damping", suite=tiny, budget=2_000, out=out, progress=False)
    assert (same.trials, same.steps_used, played) == (2, 2_000, [])         # nothing left: nothing runs
    more = tuning.tune("damping", suite=tiny, budget=3_400, out=out, progress=False)
    # two more trials, not a new study; the reference runs are not run (nor counted) again
    assert (more.trials, more.steps_used) == (4, 3_000)
    assert played == ["damping", "damping"]
    assert _trial_steps(out) == [TRIAL] * 4
    with pytest.raises(ValueError, match="another sampler"):
        tuning.tune("damping", suite=tiny, budget=4_000, out=out, sampler="cmaes", progress=False)
    with pytest.raises(ValueError, match="another caps"):
        tuning.tune("damping", suite=tiny, budget=4_000, out=out, caps=tuning.Caps(distortion_deg=1.0),
                    progress=False)


def test_the_objective_pays_for_distortion_and_resistance_beyond_the_caps(tiny, tmp_path):
    caps = tuning.Caps(distortion_deg=2.0, resistance_nm=0.4, penalty_db=20.0)
    assert caps.penalty(2.0, 0.4) == 0.0 and caps.penalty(1.0, 0.1) == 0.0
    assert caps.penalty(3.0, 0.4) == pytest.approx(10.0)          # 50 % over the distortion cap
    assert caps.penalty(4.0, 0.8) == pytest.approx(40.0)
    with pytest.raises(ValueError, match="resistance_nm must be a finite number > 0"):
        tuning.Caps(resistance_nm=0.0)
    suite = suites.get_suite(tiny)
    plan = tuning._plan(suite, ENV, None)
    references = {(s.name, seed): tuple(tuning._reference_log(tmp_path / "refs", s, seed, run)[0]
                                        for run in (suites.NO_DEVICE, suites.INTENT)) for s, seed in plan.episodes}
    loose, parts = tuning.evaluate("damping", {"damping": 1.5}, plan, references, tuning.Caps(1e3, 1e3))
    assert loose == pytest.approx(parts["reduction_db"]) and parts["penalty_db"] == 0.0
    tight_caps = tuning.Caps(distortion_deg=parts["distortion_deg"] / 2, resistance_nm=1e3)
    tight, tight_parts = tuning.evaluate("damping", {"damping": 1.5}, plan, references, tight_caps)
    assert tight_parts["penalty_db"] == pytest.approx(20.0)        # distortion twice its cap: one penalty
    assert tight == pytest.approx(loose - 20.0)


def test_the_search_space_is_the_declared_one_and_a_bad_name_or_range_is_refused():
    assert tuning.search_space("damping") == {"damping": (0.0, 2.0, False)}
    space = tuning.search_space("bmflc")
    assert space["mu"] == (1e-4, 0.05, True) and space["tremor_damping"][2] is False    # > a decade: log
    assert tuning.search_space("wflc-kf")["q"] == (1e-7, 1e-2, True)
    assert tuning.search_space("bmflc", {"mu": (1e-3, 5e-3)}) == {"mu": (1e-3, 5e-3, False)}
    with pytest.raises(ValueError, match=r"'gain' is not a tunable parameter of controller 'damping'; valid: damping"):
        tuning.search_space("damping", {"gain": (0, 1)})
    with pytest.raises(ValueError, match=r"'damping': range \(0, 5\).*declared range \[0, 2\]"):
        tuning.search_space("damping", {"damping": (0, 5)})
    with pytest.raises(ValueError, match="low < high"):
        tuning.search_space("damping", {"damping": (1, 0.5)})
    with pytest.raises(ValueError, match="declares no tunable parameters"):
        tuning.search_space("none")
    assert cli.main(["tune", "damping", "--param", "gain=0:1", "--no-progress"]) == 2


def test_tuning_scenarios_and_seeds_are_not_the_benchmarks():
    tune, bench = suites.get_suite("tune-suppress"), suites.get_suite("suppress")
    pairs = {(s.reference, s.tremor) for s in tune.scenarios}
    assert not pairs & {(s.reference, s.tremor) for s in bench.scenarios}
    tuning_seeds = range(tune.first_seed, tune.first_seed + tune.seeds)
    assert tune.first_seed == 1000 and bench.first_seed == 0 and max(tuning_seeds) >= bench.seeds
    assert not set(tuning_seeds) & set(range(bench.first_seed, bench.first_seed + 100))
    assert {s.env_id for s in tune.scenarios} == {s.env_id for s in bench.scenarios}
    assert tuning.default_suite("damping") == tuning.default_suite("mpc-bmflc") == "tune-suppress"


def test_the_assist_tuning_suite_is_not_the_default_suites_and_is_the_default_for_assist_controllers():
    tune, bench = suites.get_suite("tune-assist"), suites.get_suite("default")
    assert tune.task == bench.task == "assist"
    assert not {(s.reference, s.tremor) for s in tune.scenarios} & {(s.reference, s.tremor) for s in bench.scenarios}
    assert tune.first_seed == 1000 and bench.first_seed == 0
    assert {s.env_id for s in tune.scenarios} == {s.env_id for s in bench.scenarios}
    assert {(s.device, s.plant_model) for s in tune.scenarios} == {(s.device, s.plant_model) for s in bench.scenarios}
    for name in ("pd", "pd-bmflc", "computed-torque", "mpc", "smc"):
        assert tuning.default_suite(name) == "tune-assist"


TINY_ASSIST = TINY.replace('"tune-tiny"', '"tune-tiny-assist"').replace('"suppress"', '"assist"').replace(
    'device = "realistic"\nplant_model = "nominal"\n', "").replace("WristSuppress-v1", "Wrist-v2")


def test_the_assist_objective_is_the_reduction_against_no_control_with_the_tracking_error_capped(tmp_path):
    """In the assist task one reference run (no control) per episode; a stiff PD reduces the tremor, and a PD so
    soft that it tracks worse than the cap pays the penalty for it."""
    path = tmp_path / "tune-tiny-assist.toml"
    path.write_text(TINY_ASSIST)
    result = tuning.tune("pd", suite=str(path), budget=1_500, out=tmp_path / "out", progress=False)
    assert result.trials == 2 and result.steps_used == 500 + 2 * TRIAL        # one reference run: no control
    plan = tuning._plan(suites.get_suite(str(path)), "WristGym/Wrist-v2", None)
    refs = {(s.name, seed): (tuning._reference_log(tmp_path / "out" / "pd@WristGym_Wrist-v2" / "references", s,
                                                    seed, "none")[0],) for s, seed in plan.episodes}
    stiff, parts = tuning.evaluate("pd", {"kp": 50.0, "kd": 1.0}, plan, refs, tuning.SUITE_CAPS)
    assert parts["reduction_db"] > 10.0 and parts["resistance_nm"] == 0.0 and stiff == parts["reduction_db"]
    tight = tuning.Caps(distortion_deg=parts["distortion_deg"] / 2)
    value, tight_parts = tuning.evaluate("pd", {"kp": 50.0, "kd": 1.0}, plan, refs, tight)
    assert tight_parts["penalty_db"] == pytest.approx(tight.penalty_db) and value == pytest.approx(stiff - 20.0)


class Spy(Controller):
    """Records every info it is handed."""

    tasks = ("suppress",)
    tunable = {"gain": (0.0, 1.0, "N·m·s/rad")}
    seen: list = []

    def __init__(self, env, gain=0.5):
        super().__init__(env)
        self.gain = gain

    def _act(self, obs, info):
        Spy.seen.append(set(info))
        return -self.gain * np.asarray(obs[2:4])


def test_the_ground_truth_never_reaches_a_tuned_controller(tiny, tmp_path):
    controllers.register("tune-spy", Spy)
    try:
        tuning.tune("tune-spy", suite=tiny, budget=1_500, out=tmp_path, progress=False)
    finally:
        controllers.unregister("tune-spy")
    assert len(Spy.seen) == TRIAL and set().union(*Spy.seen) <= set(DEVICE_INFO_KEYS)


def _card(**changes):
    card = {"format": 1, "controller": "damping", "env_id": ENV, "parameters": {"damping": 0.8},
            "objective": {"value": 9.0}, "caps": {"distortion_deg": 3.0, "resistance_nm": 0.4, "penalty_db": 20.0},
            "budget_steps": 1000, "steps_used": 900, "trials": 3, "sampler": "tpe", "seed": 0,
            "suite": {"name": "tune-suppress", "version": 1, "hash": "x"}, "seeds": [1000],
            "wrist_gym_version": "0", "command": "wrist-gym tune damping"}
    card.update(changes)
    return card


@pytest.mark.parametrize("changes, message", [
    ({"parameters": {"gain": 1.0}}, r"'gain' is not a tunable parameter.*valid: damping \[0, 2\]"),
    ({"parameters": {"damping": 2.5}}, r"parameters.damping = 2.5 is outside its declared range \[0, 2\]"),
    ({"parameters": {"damping": "high"}}, "parameters.damping must be a finite number"),
    ({"steps_used": 1001}, r"steps_used \(1001\) exceeds budget_steps \(1000\)"),
    ({"controller": "bmflc"}, "for controller 'bmflc', not 'damping'"),
    ({"env_id": "WristGym/TAWESuppress-v1"}, "for env 'WristGym/TAWESuppress-v1'"),
    ({"sampler": "grid"}, "sampler must be one of tpe, cmaes"),
    ({"extra": 1}, r"unknown key\(s\) \['extra'\]"),
])
def test_a_bad_card_is_a_clear_error(changes, message):
    tuned.check_card(_card(), "card", "damping", ENV, controllers.tunable("damping"))
    with pytest.raises(tuned.TuningCardError, match=message):
        tuned.check_card(_card(**changes), "card", "damping", ENV, controllers.tunable("damping"))
    with pytest.raises(tuned.TuningCardError, match="missing key"):
        card = _card()
        del card["budget_steps"]
        tuned.check_card(card, "card")


def test_every_shipped_card_passes_its_checks_and_shares_one_budget():
    names = tuned.shipped_cards()
    assert names, "no tuning card ships"
    budgets = set()
    for name in names:
        controller, _, env = name[:-5].partition("@")
        card = tuned.read_card(controller, env.replace("_", "/", 1), controllers.tunable(controller))
        assert tuned.card_name(card["controller"], card["env_id"]) == name
        suite = suites.get_suite(card["suite"]["name"])
        assert card["suite"] == {"name": suite.name, "version": suite.version, "hash": suite.content_hash}
        assert card["steps_used"] <= card["budget_steps"]
        budgets.add((card["env_id"], card["budget_steps"], card["sampler"]))
    assert len({b for b in budgets if b[0] == ENV}) == 1, budgets           # one budget per env for all
    assert {b[1] for b in budgets} == {120_000}


@pytest.mark.parametrize("suite_name", ["suppress", "default"])
def test_every_tunable_controller_of_the_headline_suites_ships_a_card_on_every_env(suite_name):
    """A headline table compares tuned controllers only: each one that declares tunable parameters has a card
    from the harness on every env of the suite (an untuned one would be scored on its hand-picked defaults)."""
    suite = suites.get_suite(suite_name)
    envs = sorted({s.env_id for s in suite.scenarios})
    missing = [f"{c}@{e}" for c in suite.controllers if controllers.tunable(c) for e in envs
               if tuned.card_name(c, e) not in tuned.shipped_cards()]
    assert not missing, missing


def test_make_uses_the_card_by_default_and_an_explicit_kwarg_wins():
    env = gymnasium.make(ENV, episode_seconds=0.1)
    card = tuned.read_card("damping", ENV, controllers.tunable("damping"))
    assert card is not None
    tuned_value = card["parameters"]["damping"]
    assert np.allclose(controllers.make("damping", env).damping, tuned_value)
    assert np.allclose(controllers.make("damping", env, damping=0.123).damping, 0.123)
    assert np.allclose(controllers.make("damping", env, tuned=False).damping, 0.4959)    # its own default
    other = gymnasium.make("WristGym/WristSuppress-v0", episode_seconds=0.1)                # no card: own
    assert np.allclose(controllers.make("damping", other).damping, 0.4959)
    with pytest.raises(ValueError, match="tuned must be True"):
        controllers.make("damping", env, tuned="yes")
    broken = copy.deepcopy(card)
    broken["parameters"]["damping"] = 9.0
    with pytest.raises(tuned.TuningCardError, match="outside its declared range"):
        tuned.check_card(broken, "card", "damping", ENV, controllers.tunable("damping"))
