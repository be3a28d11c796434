"""Training configs: data files, never code.

A config names the algorithm, the env, the policy's front end, the randomisation ranges, the budget (steps
and wall time), the hyperparameters and the evaluation scenario. The named ones are the files
``wrist_gym/rl/configs/<name>.toml``; a path to a ``.toml`` or ``.json`` file of the same keys works the same
way (its name is the file's stem). Every config is the shared defaults (``configs/defaults.toml``: ``[all]``,
then ``[task.<front_end.task>]``, then ``[algo.<algo>]``) with the file's keys on top, each key replacing the
default's whole.
"""
from __future__ import annotations

import functools
import importlib.resources
import json
import pathlib
import sys
from typing import TYPE_CHECKING

if sys.version_info >= (3, 11):
    import tomllib
else:                                                   # pragma: no cover
    import tomli as tomllib

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping
    from typing import Any

#: every key a config may hold (``name`` is set from the file's name)
KEYS = ("name", "description", "algo", "backend", "env_id", "env_kwargs", "controller_kwargs", "front_end", "ranges",
        "episode_seconds", "reward_scale", "steps", "wall_s", "n_envs", "vec", "eval_every",
        "eval_every_iterations", "hyperparameters", "shaping", "eval")
#: the keys a config must have after the defaults
REQUIRED = ("description", "algo", "env_id", "front_end", "ranges", "episode_seconds", "reward_scale", "steps",
            "wall_s", "hyperparameters", "eval")
DEFAULTS_FILE = "defaults.toml"


def _folder():
    return importlib.resources.files("wrist_gym.rl").joinpath("configs")


@functools.lru_cache(maxsize=None)
def _defaults() -> dict:
    return tomllib.loads(_folder().joinpath(DEFAULTS_FILE).read_text(encoding="utf-8"))


def names() -> tuple:
    """The named configs (the files of ``wrist_gym/rl/configs`` but the defaults).

    :returns: their names, sorted.
    """
    return tuple(sorted(p.name[:-5] for p in _folder().iterdir()
                        if p.name.endswith(".toml") and p.name != DEFAULTS_FILE))


def _read(text: str, suffix: str, where: str) -> dict:
    try:
        data = tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"training config {where}: not valid {suffix[1:].upper()} ({error})") from None
    if not isinstance(data, dict):
        raise ValueError(f"training config {where}: expected a table of keys, got {type(data).__name__}")
    return data


def resolve(data: Mapping[str, Any], name: str) -> dict:
    """A config file's keys with the shared defaults under them, checked.

    :param data: the file's keys.
    :param name: the config's name (set in the result).
    :returns: the config.
    :raises ValueError: for missing or unknown keys, or no ``algo`` and ``front_end`` task.
    """
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise ValueError(f"training config {name!r}: unknown key(s) {unknown}; valid: {', '.join(KEYS)}")
    front = data.get("front_end")
    if not isinstance(front, dict) or "task" not in front or "algo" not in data:
        raise ValueError(f"training config {name!r}: needs algo and a front_end table with its task")
    defaults = _defaults()
    config: dict = {}
    for layer in (defaults.get("all", {}), defaults.get("task", {}).get(front["task"], {}),
                  defaults.get("algo", {}).get(data["algo"], {}), data):
        config.update(json.loads(json.dumps(layer)))   # a deep copy: a caller may edit its config
    missing = [k for k in REQUIRED if k not in config]
    if missing:
        raise ValueError(f"training config {name!r}: missing key(s) {', '.join(missing)}")
    config["name"] = name
    return config


def get_config(name_or_path: str | os.PathLike[str] | Mapping[str, Any]) -> dict:
    """A config by name (:func:`names`), by path (``.toml`` or ``.json``), or a config dict itself (its ``name`` kept).

    :param name_or_path: the name, path or dict.
    :returns: the checked config, a fresh copy each call.
    :raises ValueError: for an unknown name or an invalid config.
    """
    if isinstance(name_or_path, dict):
        return resolve({k: v for k, v in name_or_path.items() if k != "name"}, name_or_path.get("name", "config"))
    text = str(name_or_path)
    if text in names():
        return resolve(_read(_folder().joinpath(f"{text}.toml").read_text(encoding="utf-8"), ".toml", text), text)
    path = pathlib.Path(text).expanduser()
    if path.suffix in (".toml", ".json") and path.is_file():
        data = _read(path.read_text(encoding="utf-8"), path.suffix, str(path))
        data.pop("name", None)                          # a file's name is its stem
        return resolve(data, path.stem)
    raise ValueError(f"unknown training config {text!r}; valid: {', '.join(names())} (or a .toml or .json file)")
