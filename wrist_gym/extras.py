"""Optional features and the extra that installs each: ``pip install "wrist-gym[rl]"`` and so on.

The core (``pip install wrist-gym``) brings the environments, the models, the classic controllers and the
benchmark: MuJoCo, Gymnasium, NumPy, SciPy, OSQP, Matplotlib, tqdm, PyArrow. A feature that needs more calls
:func:`require` before importing it, so a missing package reads as the extra to install, not as an
``ImportError`` deep inside.
"""
from __future__ import annotations

import importlib.metadata
import importlib.util

#: extra -> (the import names it brings, what it is for)
EXTRAS: dict[str, tuple[tuple[str, ...], str]] = {
    "rl": (("torch", "stable_baselines3"), "stable-baselines3 policies (sac, ppo) and wrist-gym train"),
    "replay": (("rerun", "rerun_loader_mjcf"), "rerun recordings (RerunRecorder, --record, wrist-gym replay)"),
    "ray": (("ray",), "the Ray executor of wrist-gym bench (--executor ray)"),
    "tune": (("optuna",), "wrist-gym tune (Optuna studies of the controllers' tunable parameters)"),
    "sbx": (("sbx", "jax"), "SAC on JAX (backend = \"sbx\" in a sac training config)"),
}

#: distributions whose versions ``wrist-gym info`` prints (the core first, then the extras)
DISTRIBUTIONS = ("wrist-gym", "mujoco", "gymnasium", "numpy", "scipy", "osqp", "daqp", "matplotlib", "tqdm", "pyarrow",
                 "imageio", "torch", "stable-baselines3", "rerun-sdk", "rerun-loader-mjcf", "ray", "optuna", "pytest",
                 "mkdocs", "mkdocs-material", "mkdocstrings-python")


class MissingExtraError(ImportError):
    """A feature needs an optional dependency; the message names the extra that installs it."""


def missing(extra: str) -> list[str]:
    """The import names of ``extra`` that cannot be imported here.

    :param extra: one of ``EXTRAS``.
    :returns: the names (empty: the extra is installed).
    :raises ValueError: for an unknown extra.
    """
    if extra not in EXTRAS:
        raise ValueError(f"unknown extra {extra!r}; valid: {', '.join(EXTRAS)}")
    return [name for name in EXTRAS[extra][0] if importlib.util.find_spec(name) is None]


def available(extra: str) -> bool:
    """Whether every package of ``extra`` is importable.

    :param extra: one of ``EXTRAS``.
    :returns: whether it is installed.
    """
    return not missing(extra)


def require(extra: str, feature: str | None = None) -> None:
    """Raise :class:`MissingExtraError` naming ``pip install "wrist-gym[extra]"`` if ``extra`` is missing.

    :param extra: one of ``EXTRAS``.
    :param feature: what needs it, for the message.
    :raises MissingExtraError: if the extra is not installed.
    """
    absent = missing(extra)
    if absent:
        what = feature or EXTRAS[extra][1]
        raise MissingExtraError(f"{what} needs {', '.join(absent)}: install wrist-gym[{extra}] "
                                f"(pip install \"wrist-gym[{extra}]\", or \"wrist-gym[all]\")", name=absent[0])


def versions() -> dict[str, str]:
    """Python, the platform and the version of every dependency.

    :returns: name -> version (``"not installed"`` for a missing extra).
    """
    import platform
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for dist in DISTRIBUTIONS:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out
