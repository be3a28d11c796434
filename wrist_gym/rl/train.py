"""The one training path: ``wrist-gym train CONFIG`` and :func:`train` run a config (named or a file) with
its algorithm's trainer (:mod:`wrist_gym.rl.sb3` for sac, ppo, recurrent-ppo; :mod:`wrist_gym.rl.ars`)."""
from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING

from .configs import get_config
from .vec_env import VEC_MODES

if TYPE_CHECKING:
    import os
    from collections.abc import Mapping
    from typing import Any

#: the algorithms a config may name (its trainer is imported on use)
ALGOS = ("sac", "ppo", "recurrent-ppo", "ars")


def train(config: str | os.PathLike[str] | Mapping[str, Any], out: str | os.PathLike[str] = "out/train",
          steps: int | None = None, wall_s: float | None = None, seed: int = 0, resume: bool = False,
          n_envs: int | None = None, progress_bar: bool = False, vec: str | None = None) -> pathlib.Path:
    """Train a config: ``<out>/<name>/`` gets the checkpoint, ``curve.json``, ``curve.png`` and the safe policy.

    The safe policy is ``<name>.pt`` + ``<name>.json`` (its card). Training stops at ``steps`` policy steps or
    ``wall_s`` seconds, whichever comes first. ARS runs its 2·directions rollouts in one batched env (its
    ``hyperparameters`` set how many): it takes neither ``n_envs`` nor ``vec="subproc"``.

    :param config: a name of :func:`wrist_gym.rl.configs.names`, a ``.toml``/``.json`` path, or a config dict.
    :param out: the output folder.
    :param steps: the budget in policy steps (default: the config's).
    :param wall_s: the budget in seconds of training (default: the config's).
    :param seed: the training seed.
    :param resume: whether to continue from the trainer's checkpoint.
    :param n_envs: the number of parallel envs (else the config's ``"n_envs"``, else 1).
    :param progress_bar: whether to show a progress bar.
    :param vec: how they are stepped (else the config's ``"vec"``, else ``"batched"``): ``"batched"`` one
        :class:`wrist_gym.vector.WristVectorEnv` in this process, ``"subproc"`` one process per env.
    :returns: the policy's path.
    :raises ValueError: for an unknown ``algo`` or ``vec``, or ARS with ``n_envs``, ``vec="subproc"`` or a
        ``backend``.
    """
    import torch
    torch.set_num_threads(1)                 # small networks: more threads only contend on a shared machine
    config = get_config(config)
    name, algo = config["name"], config["algo"]
    if algo not in ALGOS:
        raise ValueError(f"unknown algo {algo!r} in config {name!r}; valid: {', '.join(ALGOS)}")
    steps = int(steps or config["steps"])
    wall_s = float(wall_s or config["wall_s"])
    vec_mode = vec or config.get("vec", "batched")
    if vec_mode not in VEC_MODES:
        raise ValueError(f"unknown vec {vec_mode!r}; valid: {', '.join(VEC_MODES)}")
    folder = pathlib.Path(out) / name
    if algo == "ars":
        if vec_mode != "batched":
            raise ValueError(f"config {name!r} (algo ars) runs its rollouts in one batched env; vec must be batched")
        if config.get("backend", "sb3") != "sb3":
            raise ValueError(f"config {name!r} (algo ars) is trained by wrist_gym.rl.ars; a backend does not apply")
        if n_envs is not None:
            raise ValueError(f"config {name!r} (algo ars) runs 2 x hyperparameters.directions rollouts at once; "
                             f"n_envs does not apply (set directions in the config)")
        from .ars import train_ars
        folder.mkdir(parents=True, exist_ok=True)
        return train_ars(config, folder, steps, wall_s, seed=seed, resume=resume, progress_bar=progress_bar)
    from .sb3 import train_sb3
    folder.mkdir(parents=True, exist_ok=True)
    return train_sb3(config, folder, steps, wall_s, seed=seed, resume=resume,
                             n_envs=int(n_envs or config.get("n_envs", 1)), vec_mode=vec_mode,
                             progress_bar=progress_bar)
