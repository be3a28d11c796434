"""Named, versioned scenario suites for ``wrist-gym bench``, defined in TOML files.

The shipped suites (``suppress``, ``suppress-smoke``, ``default``, ``smoke``, ``population``) are the files in
``benchmarks/suite_files/``; ``--suite path/to/my.toml`` runs your own. A file (every key but ``scenarios``
optional, defaults shown)::

    name = "my-suite"          # results are keyed  name@vVERSION|scenario|controller|seed
    version = 1
    task = "assist"            # or "suppress"
    seeds = 3                  # default --seeds
    controllers = ["none", "pd"]               # default --controllers

    [scenarios]
    envs = ["WristGym/Wrist-v0"]
    tasks = [["hold", "parkinsonian"]]         # [reference, tremor] pairs
    episode_seconds = 5.0

    [env_kwargs]               # fixed kwargs of every scenario's env ("tremor_kwargs.drift_hz" = 1.0 works too)
    obs_noise = [0.001, 0.01]

    [grid]
    mode = "cross"             # "cross": every combination of the values; "sample": n draws
    n = 100                    # sample only: how many
    seed = 0                   # sample only: the draws' seed
    [grid.params]              # a list of values, or {range = [low, high], num = 3, log = false}
    hand_mass = [0.8, 1.2]                     # crossed: the values; sampled: one of them at random
    tremor_rms = {range = [0.05, 0.2], num = 3}  # crossed: num points (log-spaced if log); sampled: uniform

A grid parameter is a patient parameter (:data:`PATIENT_PARAMS`) or any env kwarg, dotted into dict kwargs
(``person_kwargs.activation_time``). Every scenario gives the wrist the Charles-lab passive impedance (a
person's wrist is not a free hinge, and without it the no-control baseline falls out of the ROM) and gravity.

**The realism rule** (issue 12): the tremor of every suite is one no estimator is tuned to (the narrow-band
stochastic presets, the multisine presets with random frequencies, or the limit-cycle oscillator); the
suppress suites, and every suite added from now on, run the device as it really is — ``device = "realistic"``
(sensors, actuator and cuff of ``wrist_gym.devices``) and ``model = "nominal"`` (controllers on the
population-average ``wrist_gym.parameters.NOMINAL_PATIENT``, never the patient's parameters). The assist suites
``default`` and ``smoke`` keep the MPC paper's idealisation (ideal device, true model) for comparison with the
paper, with the new tremor.

A suite's **content hash** (``Suite.content_hash``) is taken over the file's parsed content except
``description``, ``controllers`` and ``seeds`` (which choose what runs, not what an episode is); every record
stores it and a bench refuses an ``--out`` holding records of the same name and version with another hash,
so a changed file never mixes with old results: bump ``version`` (or use another ``--out``).
"""
from __future__ import annotations

import dataclasses
import hashlib
import importlib.resources
import itertools
import json
import pathlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import os
    from importlib.abc import Traversable
    from typing import Any

try:
    import tomllib
except ModuleNotFoundError:                      # Python 3.10
    import tomli as tomllib

import numpy as np

from wrist_gym.parameters import PASSIVE_IMPEDANCE

DEFAULT_CONTROLLERS = ("none", "pd", "computed-torque", "mpc", "mpc-bmflc", "pd-bmflc", "smc")
SUPPRESS_CONTROLLERS = ("none", "damping", "bmflc", "pd-lowpass", "mpc-bmflc")
#: the suppress task's reference runs, per scenario and seed, on the bare wrist (no device worn):
#: the same person with their tremor, and the same person without tremor (their own voluntary motion)
NO_DEVICE, INTENT = "no-device", "intent"
BARE_SUPPRESS_ENV = "WristGym/WristSuppress-v0"
SHIPPED = ("suppress", "suppress-smoke", "default", "smoke", "population")

#: patient parameters of a grid: name -> (unit, what it sets). Other names are env kwargs.
PATIENT_PARAMS = {
    "hand_mass": ("kg", "the hand's mass m (paper hand)"),
    "hand_inertia": ("kg·m²", "the hand's principal inertia phi0 (paper hand; the axial one is kphi·phi0)"),
    "tremor_rms": ("N·m", "the tremor's RMS per axis (tremor_kwargs.rms)"),
    "tremor_hz": ("Hz", "the centre of the tremor band, the preset's width kept (tremor_kwargs.band)"),
    "stiffness_scale": ("×", "the passive stiffness, × the Charles-lab values"),
    "damping_scale": ("×", "the passive damping, × the Charles-lab values"),
}

#: the content hashes of the shipped suites' files when results had no hash field: records without
#: ``suite_hash`` belong to a suite only if its file still has this hash (tests/test_suites.py checks it)
LEGACY_HASHES = {("default", 1): "e305dd5f9d115a6a", ("smoke", 1): "ae144675bf65bb74",
                 ("suppress", 1): "d8f9f861dac311b5", ("suppress-smoke", 1): "545c242f26c15211"}


def _freeze(value):
    if isinstance(value, dict):
        return tuple((k, _freeze(v)) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return tuple(_freeze(v) for v in value)
    return value


def _thaw_kwargs(pairs):
    return {k: (_thaw_kwargs(v) if _is_pairs(v) else (list(v) if isinstance(v, tuple) else v)) for k, v in pairs}


def _is_pairs(value):
    return isinstance(value, tuple) and value and all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str)
                                                      for p in value)


def _set_path(kwargs, path, value):
    keys = path.split(".")
    target = kwargs
    for key in keys[:-1]:
        target = target.setdefault(key, {})
        if not isinstance(target, dict):
            raise ValueError(f"grid/env_kwargs parameter {path!r}: {key!r} is not a dict kwarg")
    target[keys[-1]] = value


def apply_param(kwargs: dict, name: str, value: Any, tremor: str) -> None:
    """Set one grid parameter (a patient parameter or a dotted env kwarg) in an env's kwargs."""
    if name == "hand_mass":
        kwargs["m"] = float(value)
    elif name == "hand_inertia":
        kwargs["phi0"] = float(value)
    elif name == "tremor_rms":
        _set_path(kwargs, "tremor_kwargs.rms", float(value))
    elif name == "tremor_hz":
        from wrist_gym.tremor import make_tremor
        low, high = make_tremor(tremor).band
        half = (high - low) / 2
        _set_path(kwargs, "tremor_kwargs.band", [float(value) - half, float(value) + half])
    elif name in ("stiffness_scale", "damping_scale"):
        key = name.split("_")[0]
        kwargs[key] = [float(value) * v for v in PASSIVE_IMPEDANCE[key]]
    else:
        _set_path(kwargs, name, value)


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    env_id: str
    tremor: str
    reference: str
    episode_seconds: float = 5.0
    task: str = "assist"
    #: the grid's parameters of this scenario, ((name, value), ...) in the file's order
    params: tuple = ()
    #: the suite file's fixed env kwargs, ((dotted name, value), ...)
    env_overrides: tuple = ()
    #: the scenario's name before the grid's suffix (what a population's patients share)
    group: str = ""
    #: "none", "cross" or "sample"
    grid: str = "none"
    #: sensors, actuator and cuff presets (wrist_gym.devices): "ideal" or "realistic"
    device: str = "ideal"
    #: the controllers' model: "true" (the patient's) or "nominal" (wrist_gym.parameters.NOMINAL_PATIENT)
    model: str = "true"

    def env_kwargs(self) -> dict:
        kwargs = dict(tremor=self.tremor, reference=self.reference, episode_seconds=self.episode_seconds,
                      **PASSIVE_IMPEDANCE)
        for name, value in self.env_overrides:
            _set_path(kwargs, name, _thaw(value))
        for name, value in self.params:
            apply_param(kwargs, name, _thaw(value), self.tremor)
        if self.device != "ideal":
            kwargs.update(sensors=self.device, actuator=self.device, cuff=self.device)
        return kwargs

    def controller_kwargs(self, controller: str) -> dict:
        """What the device is configured with: its model, and the BMFLC band of the diagnosed tremor type
        (a clinician's diagnosis, not the tremor signal)."""
        kwargs = {} if self.model == "true" else {"model": self.model}
        if controller in ("bmflc", "pd-bmflc", "mpc-bmflc"):
            kwargs["bmflc"] = "essential" if "essential" in self.tremor else "parkinsonian"
        return kwargs

    @property
    def band(self) -> tuple[float, ...]:
        """The tremor band (Hz) the metrics integrate: the preset's, or the scenario's tremor_kwargs.band."""
        from .metrics import tremor_band
        band = self.env_kwargs().get("tremor_kwargs", {}).get("band")
        return tuple(float(f) for f in band) if band is not None and self.tremor != "none" else tremor_band(self.tremor)

    def param_dict(self) -> dict:
        return {name: _thaw(value) for name, value in self.params}

    def run_spec(self, controller: str) -> tuple[str, dict[str, Any], str]:
        """(env id, env kwargs, controller actually run) of one episode; the suppress task's reference runs
        (``no-device``, ``intent``) are the zero-torque person on the bare wrist, with the same patient
        parameters (hand, tremor, impedance, person) as the controllers' runs."""
        kwargs = self.env_kwargs()
        if controller in (NO_DEVICE, INTENT):
            for key in ("sensors", "actuator", "cuff"):      # no device worn: nothing of it on the hand
                kwargs.pop(key, None)
            if controller == INTENT:
                kwargs["tremor"] = "none"
                kwargs.pop("tremor_kwargs", None)          # no tremor: its options do not apply
            return BARE_SUPPRESS_ENV, kwargs, "none"
        return self.env_id, kwargs, controller


def _thaw(value):
    return list(_thaw(v) for v in value) if isinstance(value, tuple) else value


@dataclasses.dataclass(frozen=True)
class Suite:
    name: str
    version: int
    scenarios: tuple
    controllers: tuple
    seeds: int
    task: str = "assist"
    content_hash: str = ""
    source: str = ""

    @property
    def baselines(self) -> tuple:
        """Reference runs every controller is compared with: ``none`` (assist) or no-device + intent (suppress)."""
        return (NO_DEVICE, INTENT) if self.task == "suppress" else ("none",)

    def accepts(self, record: dict[str, Any]) -> bool:
        """Whether a stored record belongs to this suite's content (its hash; legacy records: the shipped one)."""
        if record.get("suite") != self.name or record.get("suite_version") != self.version:
            return False
        stored = record.get("suite_hash")
        if stored is None:
            return LEGACY_HASHES.get((self.name, self.version)) == self.content_hash
        return stored == self.content_hash


def content_hash(data: dict) -> str:
    content = {k: v for k, v in data.items() if k not in ("description", "controllers", "seeds")}
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _values(name, spec, mode):
    """The crossed values of a grid parameter, or a sampler (rng -> value)."""
    if isinstance(spec, list):
        if not spec:
            raise ValueError(f"grid parameter {name!r}: an empty list")
        if mode == "cross":
            return spec
        return lambda rng: spec[int(rng.integers(len(spec)))]
    if not isinstance(spec, dict) or "range" not in spec:
        raise ValueError(f"grid parameter {name!r} must be a list of values or {{range = [low, high], num = n}}, "
                         f"got {spec!r}")
    unknown = set(spec) - {"range", "num", "log"}
    if unknown:
        raise ValueError(f"grid parameter {name!r}: unknown option(s) {sorted(unknown)}; valid: range, num, log")
    low, high = (float(v) for v in spec["range"])
    log = bool(spec.get("log", False))
    if not (np.isfinite(low) and np.isfinite(high) and low <= high) or (log and low <= 0):
        raise ValueError(f"grid parameter {name!r}: range must be finite [low <= high] (positive if log), "
                         f"got {spec['range']!r}")
    if mode == "cross":
        num = spec.get("num")
        if not (isinstance(num, int) and num >= 1):
            raise ValueError(f"grid parameter {name!r}: a crossed range needs num >= 1, got {num!r}")
        points = np.geomspace(low, high, num) if log else np.linspace(low, high, num)
        return [float(p) for p in points]
    if log:
        return lambda rng: float(np.exp(rng.uniform(np.log(low), np.log(high))))
    return lambda rng: float(rng.uniform(low, high))


def _fmt_value(value):
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "(" + ",".join(_fmt_value(v) for v in value) + ")"
    return str(value)


def _combinations(grid: dict):
    """[(suffix, ((name, value), ...)), ...] of a [grid] table; [("", ())] without one."""
    if not grid:
        return [("", ())], "none"
    unknown = set(grid) - {"mode", "n", "seed", "params"}
    if unknown:
        raise ValueError(f"[grid]: unknown key(s) {sorted(unknown)}; valid: mode, n, seed, params")
    mode = grid.get("mode", "cross")
    params = grid.get("params", {})
    if mode not in ("cross", "sample") or not params:
        raise ValueError(f"[grid] needs mode = 'cross' or 'sample' and a [grid.params] table, got mode={mode!r}")
    names = list(params)
    values = [_values(n, params[n], mode) for n in names]
    if mode == "cross":
        out = []
        for combo in itertools.product(*values):
            pairs = tuple(zip(names, (_freeze(v) for v in combo)))
            out.append(("[" + ",".join(f"{n}={_fmt_value(v)}" for n, v in zip(names, combo)) + "]", pairs))
        return out, mode
    n, seed = grid.get("n"), grid.get("seed", 0)
    if not (isinstance(n, int) and n >= 1) or not isinstance(seed, int):
        raise ValueError(f"[grid] mode = 'sample' needs n >= 1 and an integer seed, got n={n!r}, seed={seed!r}")
    rng = np.random.default_rng(seed)
    width = len(str(n - 1))
    return [(f"#p{i:0{width}d}", tuple((name, _freeze(draw(rng))) for name, draw in zip(names, values)))
            for i in range(n)], mode


def suite_from_dict(data: dict, source: str = "") -> Suite:
    """A suite from a parsed TOML file (see the module docstring for the format)."""
    where = f" in {source}" if source else ""
    unknown = set(data) - {"name", "version", "task", "seeds", "controllers", "description", "scenarios",
                           "env_kwargs", "grid", "device", "model"}
    if unknown:
        raise ValueError(f"suite file{where}: unknown key(s) {sorted(unknown)}; valid: name, version, task, seeds, "
                         f"controllers, description, scenarios, env_kwargs, grid, device, model")
    device, model = data.get("device", "ideal"), data.get("model", "true")
    if device not in ("ideal", "realistic"):
        raise ValueError(f"suite file{where}: device must be 'ideal' or 'realistic', got {device!r}")
    if model not in ("true", "nominal"):
        raise ValueError(f"suite file{where}: model must be 'true' or 'nominal', got {model!r}")
    name = data.get("name")
    if not isinstance(name, str) or not name or any(c in name for c in "|@/"):
        raise ValueError(f"suite file{where}: name must be a non-empty string without | @ /, got {name!r}")
    version, seeds, task = data.get("version", 1), data.get("seeds", 1), data.get("task", "assist")
    if not (isinstance(version, int) and version >= 1) or not (isinstance(seeds, int) and seeds >= 1):
        raise ValueError(f"suite file{where}: version and seeds must be integers >= 1")
    if task not in ("assist", "suppress"):
        raise ValueError(f"suite file{where}: task must be 'assist' or 'suppress', got {task!r}")
    spec = data.get("scenarios") or {}
    envs, tasks = spec.get("envs"), spec.get("tasks")
    if not envs or not tasks or any(len(t) != 2 for t in tasks):
        raise ValueError(f"suite file{where}: [scenarios] needs envs = [...] and tasks = [[reference, tremor], ...]")
    seconds = float(spec.get("episode_seconds", 5.0))
    overrides = tuple((k, _freeze(v)) for k, v in (data.get("env_kwargs") or {}).items())
    combos, mode = _combinations(data.get("grid") or {})
    scenarios = []
    for env in envs:
        for reference, tremor in tasks:
            group = f"{env.split('/')[-1]}:{reference}+{tremor}"
            for suffix, params in combos:
                scenario = Scenario(group + suffix, env, tremor, reference, seconds, task, params, overrides, group,
                                    mode, device, model)
                if "|" in scenario.name:
                    raise ValueError(f"suite file{where}: scenario name {scenario.name!r} may not contain '|'")
                scenarios.append(scenario)
    controllers = tuple(data.get("controllers") or ("none",))
    return Suite(name, version, tuple(scenarios), controllers, seeds, task, content_hash(data), source)


def load_suite(path: str | os.PathLike[str]) -> Suite:
    path = pathlib.Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ValueError(f"cannot read suite file {path}: {error}") from None
    return suite_from_dict(data, str(path))


def shipped_suite_path(name: str) -> Traversable:
    return importlib.resources.files("wrist_gym.benchmarks").joinpath("suite_files", f"{name}.toml")


def _shipped():
    folder = importlib.resources.files("wrist_gym.benchmarks").joinpath("suite_files")
    found = {p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")}
    return [n for n in SHIPPED if n in found] + sorted(found - set(SHIPPED))


class _Suites(dict):
    """``SUITES[name]``: the shipped suites, loaded from their files on first use."""

    def __missing__(self, name):
        if name not in _shipped():
            raise KeyError(name)
        path = shipped_suite_path(name)
        suite = suite_from_dict(tomllib.loads(path.read_text()), f"wrist_gym/benchmarks/suite_files/{name}.toml")
        self[name] = suite
        return suite

    def __contains__(self, name):
        return name in _shipped()

    def __iter__(self):
        return iter(_shipped())

    def keys(self):
        return _shipped()


SUITES = _Suites()


def get_suite(name: str) -> Suite:
    """A shipped suite by name, or a suite file by path (``*.toml``)."""
    if isinstance(name, Suite):
        return name
    text = str(name)
    if text.endswith(".toml") or "/" in text:
        return load_suite(text)
    if text not in SUITES:
        raise ValueError(f"unknown suite {text!r}; valid suites: {', '.join(SUITES)} (or a path to a .toml file)")
    return SUITES[text]
