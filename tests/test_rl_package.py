"""The RL package: shipped policies found by what they were trained for, their actions unchanged, the cards'
``trained_for``, the configs as data files with shared defaults, one training command, no import cycle."""
import ast
import json
import pathlib
import shutil

import gymnasium
import numpy as np
import pytest

import wrist_gym
from wrist_gym import controllers
from wrist_gym.rl import trained_for
from wrist_gym.rl.configs import get_config, names
from wrist_gym.rl.policy_file import PolicyFileError, check_card, load_policy
from wrist_gym.rl.shipped import find, find_for, shipped_policies
from wrist_gym.tasks import device_info

ROOT = pathlib.Path(__file__).resolve().parents[1]
RL = ROOT / "wrist_gym" / "rl"
#: recorded before the RL package existed: per shipped policy, its actor on 64 fixed inputs and its actions in
#: 150 closed-loop control steps of its training env (seed 0)
RECORDED = ROOT / "tests" / "data" / "shipped_policy_actions.npz"


def _fitting_id(tf):
    """The registered ids a policy fits (found from the ids' kwargs)."""
    return [i for i in wrist_gym.ENV_IDS if trained_for.fits(tf, trained_for.of_make(i))]


def test_every_shipped_policy_acts_as_recorded_on_the_ids_it_fits():
    """The actor bit for bit; in closed loop within 1e-6 N·m over 150 steps: the plant's last bits follow the CPU's
    SIMD paths (MuJoCo's kernels differ between machines, 1e-8 N·m apart after 150 steps), while a change of a
    policy, its front end or its plant moves the actions far more."""
    recorded = np.load(RECORDED)
    shipped = shipped_policies()
    assert sorted(shipped) == sorted({k.split("/")[0] for k in recorded})
    folder = pathlib.Path(wrist_gym.__file__).parent / "policies"
    for name, card in shipped.items():
        policy = load_policy(folder / f"{name}.pt")
        x = np.random.default_rng(0).standard_normal((64, policy.actor.input_size)) * 3
        np.testing.assert_array_equal(np.array([policy.actor(v) for v in x]), recorded[f"{name}/actor"])
        ids = _fitting_id(card["trained_for"])
        assert ids, name
        for env_id in ids:                 # e.g. Wrist-v1: the Wrist-v0 + passive impedance it was trained on
            env = gymnasium.make(env_id, episode_seconds=0.3, **card["env_kwargs"])
            ctrl = controllers.make(card["algo"], env, **card["controller_kwargs"])
            assert ctrl.policy.path.name == f"{name}.pt"
            obs, info = env.reset(seed=0)
            ctrl.reset(seed=0)
            actions = []
            for _ in range(150):
                actions.append(ctrl.act(obs, device_info(info) if card["task"] == "suppress" else info))
                obs, *_, info = env.step(actions[-1])
            np.testing.assert_allclose(np.array(actions), recorded[f"{name}/closed_loop"], rtol=0, atol=1e-6,
                                       err_msg=env_id)


def _assert_command_reproduces(training):
    """The card's command, parsed as the CLI parses it, gives the run's config, seed, budget and envs."""
    import shlex

    from wrist_gym.cli import build_parser
    words = shlex.split(training["command"])
    assert words[:2] == ["wrist-gym", "train"]
    args = build_parser().parse_args(words[1:])
    config = get_config(args.config)
    assert config == training["config"] and args.seed == training["seed"]
    assert (args.steps or config["steps"]) == training["budget"]["steps"]
    assert (args.wall_s or config["wall_s"]) == training["budget"]["wall_s"]
    if config["algo"] != "ars":
        assert (args.n_envs or config.get("n_envs", 1)) == training["n_envs"]
        assert (args.vec or config.get("vec", "batched")) == training.get("vec", args.vec or "batched")


def test_every_shipped_card_records_what_its_training_config_trains_for_and_the_command_that_trains_it():
    shipped = shipped_policies()
    seen = set()
    for name, card in shipped.items():
        config = card["training"]["config"]
        assert card["trained_for"] == trained_for.of_config(config), name
        assert check_card(card, name) is not None
        assert config["name"] in names() and get_config(config["name"]) == config       # the config it names
        _assert_command_reproduces(card["training"])
        tf = card["trained_for"]
        key = (card["algo"], tf["device"], tf["task"], json.dumps(tf["passive_impedance"]), tf.get("hand", "paper"))
        assert key not in seen, f"two shipped policies for {key}"            # the lookup is unambiguous
        seen.add(key)
    devices = {(c["trained_for"]["device"], c["trained_for"]["task"]) for c in shipped.values()}
    assert devices == {("wrist", "assist"), ("tawe", "assist"), ("wrist", "suppress"), ("tawe", "suppress")}


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")      # checks an old id on purpose
def test_what_an_id_is_without_building_it_is_what_the_built_env_is():
    from wrist_gym.parameters import PASSIVE_IMPEDANCE
    for env_id in wrist_gym.ENV_IDS:
        for kwargs in ({}, dict(PASSIVE_IMPEDANCE), {"stiffness": 0.5}, {"task": "suppress"}):
            env = gymnasium.make(env_id, episode_seconds=0.1, **kwargs)
            assert trained_for.of_make(env_id, kwargs) == trained_for.of_env(env), (env_id, kwargs)
    assert trained_for.of_make("WristGym/Wrist-v0")["passive_impedance"] is None
    assert trained_for.of_make("WristGym/TAWE-v1") == {
        "device": "tawe", "task": "assist", "env_kwargs": {},
        "passive_impedance": {"stiffness": [0.992, 2.92], "damping": [0.028, 0.082]}}


@pytest.mark.filterwarnings("ignore:.*is out of date:DeprecationWarning")      # checks an old id on purpose
def test_the_lookup_follows_the_plant_not_the_id():
    """No passive impedance is refused whatever the id, another impedance (a population's patient) is a patient
    with one; a model view (plant_model="nominal") does not change which policy the patient's env gets."""
    env = gymnasium.make("WristGym/Wrist-v1", episode_seconds=0.1, stiffness=0.0, damping=0.0)
    with pytest.raises(ValueError, match=r"no shipped ars policy fits .*no passive impedance\).*trained for"):
        controllers.make("ars", env)
    assert find_for("ars", "WristGym/Wrist-v1", {"stiffness": 0.0, "damping": (0, 0)}) is None
    other = gymnasium.make("WristGym/Wrist-v1", episode_seconds=0.1, stiffness=(1.9, 5.8))
    assert controllers.make("ars", other).policy.path.name == "ars_Wrist-v0.pt"
    path, card = find("ars", gymnasium.make("WristGym/Wrist-v0", episode_seconds=0.1,
                                            stiffness=(0.992, 2.920), damping=(0.028, 0.082)))
    assert card["trained_for"]["device"] == "wrist" and path.name == "ars_Wrist-v0.pt"
    suppress = gymnasium.make("WristGym/TAWESuppress-v0", episode_seconds=0.1)
    assert controllers.make("sac", suppress, plant_model="nominal").policy.path.name == "sac_TAWESuppress-v0.pt"
    assert controllers.controller_tasks("ars") == ("assist", "suppress")


def test_every_scenario_of_the_headline_suites_gets_the_policy_of_its_own_plant():
    """Every scenario of the shipped suites on the current (human-hand) ids gets the policy trained on the human
    hand for its device and task (each patient's own impedance and body included), trained on the tuning
    budget; the same scenarios on the paper's-hand ids get the paper's-hand policies, never one of the other."""
    from wrist_gym.benchmarks.suites import get_suite
    paper = {"WristGym/Wrist-v2": "WristGym/Wrist-v1", "WristGym/TAWE-v2": "WristGym/TAWE-v1",
             "WristGym/WristSuppress-v1": "WristGym/WristSuppress-v0",
             "WristGym/TAWESuppress-v1": "WristGym/TAWESuppress-v0"}
    for name in ("default", "suppress", "population"):
        suite = get_suite(name)
        for scenario in suite.scenarios:
            algos = ("ars", "sac") if suite.task == "suppress" else ("ars",)
            for algo in algos:
                env_id, kwargs, _ = scenario.run_spec(algo)
                found = find_for(algo, env_id, kwargs)
                assert found is not None, (name, env_id, algo)
                assert found[1]["trained_for"]["hand"] == "human" and found[1]["task"] == suite.task
                assert found[1]["training"]["control_steps"] == 120_000
                kwargs = {k: v for k, v in kwargs.items() if k not in ("body_mass", "hand_length")}
                old = find_for(algo, paper[env_id], kwargs)
                assert old is not None and old[1]["trained_for"].get("hand", "paper") == "paper", (name, algo)
                made_for, what = old[1]["trained_for"], trained_for.of_make(paper[env_id], kwargs)
                assert made_for["device"] == what["device"] and made_for["task"] == what["task"] == suite.task
    assert find_for("sac", "WristGym/Wrist-v2") is None          # no SAC assist policy on the human hand


def _copy_policy(tmp_path, name="ars_Wrist-v0"):
    folder = pathlib.Path(wrist_gym.__file__).parent / "policies"
    shutil.copy(folder / f"{name}.pt", tmp_path / "p.pt")
    return json.loads((folder / f"{name}.json").read_text())


@pytest.mark.parametrize("edit, field", [
    (lambda tf: tf.update(device="exo9"), "trained_for.device"),
    (lambda tf: tf.update(task="suppress"), "trained_for.task"),
    (lambda tf: tf.pop("env_kwargs"), "trained_for"),
    (lambda tf: tf.update(passive_impedance={"stiffness": [1.0, float("nan")], "damping": [0, 0]}),
     "trained_for.passive_impedance.stiffness"),
    (lambda tf: tf.update(passive_impedance=None), "trained_for"),           # not what its config gives
    (lambda tf: tf.update(device="tawe"), "trained_for"),
])
def test_a_card_whose_trained_for_is_malformed_or_disagrees_with_its_config_is_refused(tmp_path, edit, field):
    card = _copy_policy(tmp_path)
    edit(card["trained_for"])
    (tmp_path / "p.json").write_text(json.dumps(card))
    with pytest.raises(PolicyFileError, match=f"p.json: field '{field}': expected"):
        load_policy(tmp_path / "p.pt")


@pytest.mark.parametrize("config", [[1, 2], {"front_end": {"task": "assist"}, "env_id": 7},
                                    {"front_end": {"task": "assist"}, "env_id": "WristGym/Wrist-v1",
                                     "env_kwargs": {"stiffness": "stiff"}},
                                    {"front_end": {"task": "assist"}, "env_id": "WristGym/Wrist-v1", "env_kwargs": [3]}])
def test_a_hostile_training_config_beside_a_trained_for_never_escapes_as_another_error(tmp_path, config):
    """A card is data: a training config that is not one is not derivable (its ``trained_for`` stands), and
    loading never raises anything but PolicyFileError."""
    card = _copy_policy(tmp_path)
    card["training"]["config"] = config
    (tmp_path / "p.json").write_text(json.dumps(card))
    assert trained_for.of_config(config) is None
    assert load_policy(tmp_path / "p.pt").config["trained_for"] == card["trained_for"]


def test_a_card_without_trained_for_derives_it_from_its_training_config(tmp_path):
    card = _copy_policy(tmp_path)
    expected = card.pop("trained_for")
    (tmp_path / "p.json").write_text(json.dumps(card))
    assert load_policy(tmp_path / "p.pt").config.get("trained_for") is None
    assert trained_for.of_card(card) == expected
    card.pop("training")
    assert trained_for.of_card(card) is None and "unknown" in trained_for.describe(None)


# --- configs -------------------------------------------------------------------------------------------------
def test_named_configs_are_their_files_over_the_shared_defaults(tmp_path):
    from wrist_gym.rl.configs import tomllib
    defaults = tomllib.loads((RL / "configs" / "defaults.toml").read_text())
    for name in names():
        own = tomllib.loads((RL / "configs" / f"{name}.toml").read_text())
        config = get_config(name)
        assert config == {**defaults["all"], **defaults["task"][own["front_end"]["task"]],
                          **defaults["algo"].get(own["algo"], {}), **own, "name": name}
        get_config(name)["eval"]["seeds"].append(1)            # a fresh copy each call
        assert get_config(name) == config
        path = tmp_path / f"{name}.json"                       # a full config as a file gives itself
        path.write_text(json.dumps(config))
        assert get_config(str(path)) == config
    assert get_config("smoke")["reward_scale"] == 1.0 and get_config("assist-residual-sac")["reward_scale"] == 0.01
    assert get_config("assist-residual-ars")["hyperparameters"]["step_size"] == 0.2         # the ars defaults


def test_a_config_file_with_an_unknown_or_missing_key_is_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('algo = "sac"\nwall-s = 3\n[front_end]\ntask = "assist"\n')
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['wall-s'\]"):
        get_config(str(bad))
    bad.write_text('algo = "sac"\n[front_end]\ntask = "assist"\n')
    with pytest.raises(ValueError, match="missing key.*description.*env_id"):
        get_config(str(bad))
    with pytest.raises(ValueError, match="unknown training config 'nope'; valid: assist-residual-ars"):
        get_config("nope")


def test_train_has_one_command_form():
    from wrist_gym.cli import build_parser
    args = build_parser().parse_args(["train", "smoke", "--steps", "5", "--wall-s", "3", "--seed", "2", "--resume",
                                      "--out", "o", "--n-envs", "2", "--vec", "subproc", "--no-progress"])
    assert (args.config, args.steps, args.wall_s, args.seed, args.resume, args.out, args.n_envs, args.vec) == (
        "smoke", 5, 3.0, 2, True, "o", 2, "subproc")
    for legacy in (["train", "--algo", "sac"], ["train", "smoke", "--env", "WristGym/Wrist-v0"],
                   ["train", "--config", "smoke"]):
        with pytest.raises(SystemExit):
            build_parser().parse_args(legacy)


def test_ars_refuses_n_envs(tmp_path):
    from wrist_gym.rl.train import train
    with pytest.raises(ValueError, match="n_envs does not apply"):
        train("assist-residual-ars", out=tmp_path, n_envs=4)
    assert not (tmp_path / "assist-residual-ars").exists()


# --- the package's structure ------------------------------------------------------------------------------------
TRAINERS = {"sb3", "ars", "train"}


def _imports(module):
    """The wrist_gym.rl modules ``module`` imports (anywhere in it, function bodies included)."""
    tree = ast.parse((RL / f"{module}.py").read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1:
                found |= {node.module.split(".")[0]} if node.module else {a.name for a in node.names}
            elif node.module and node.module.startswith("wrist_gym.rl."):
                found.add(node.module.split(".")[2])
            elif node.module == "wrist_gym.rl":
                found |= {a.name for a in node.names}
    return found - {module}


def test_the_rl_package_has_no_import_cycle_and_shared_modules_never_import_a_trainer():
    modules = {p.stem for p in RL.glob("*.py")} - {"__init__"}
    graph = {m: _imports(m) & modules for m in modules}
    for module in modules - TRAINERS:
        assert not graph[module] & TRAINERS, (module, graph[module])
    state = {}

    def visit(m, path):
        state[m] = "open"
        for n in graph[m]:
            assert state.get(n) != "open", f"import cycle {' -> '.join(path + [n])}"
            if n not in state:
                visit(n, path + [n])
        state[m] = "done"
    for m in sorted(modules):
        if m not in state:
            visit(m, [m])
    init = ast.parse((RL / "__init__.py").read_text())
    assert all(isinstance(n, (ast.ImportFrom, ast.Assign, ast.Expr)) for n in init.body)     # re-exports only
    for old in ("learning.py", "ars.py", "rl.py"):
        assert not (ROOT / "wrist_gym" / old).exists()
