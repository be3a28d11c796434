"""The stable-baselines3 trainer (``"algo"``: ``sac``, ``ppo``, or ``recurrent-ppo`` from sb3-contrib), run by
:func:`wrist_gym.rl.train.train`, and the actor of an SB3 model as a safe policy file.

A ``sac`` config with ``backend = "sbx"`` trains with sbx's SAC (JAX, the ``sbx`` extra: ``sbx-rl``, imported on
use), the same hyperparameters through the same SB3 interface; its actor is saved in the same safe format."""
from __future__ import annotations

import functools
import json
import time
from typing import TYPE_CHECKING

import numpy as np

from .cards import policy_metadata, versions
from .curve import plot_curve
from .evaluate import evaluate
from .policy_file import json_default, save_weights
from .vec_env import make_batched_training_env, make_training_env

if TYPE_CHECKING:
    import os
    import pathlib
    from typing import Any

    from stable_baselines3.common.base_class import BaseAlgorithm

ALGOS = ("sac", "ppo", "recurrent-ppo")
#: the libraries a config's ``"backend"`` may name: SB3 (torch, every algo) or sbx (JAX, ``sac`` only)
BACKENDS = ("sb3", "sbx")


def _sbx_actor_state(model: Any) -> dict:
    """The actor of an sbx SAC model under SB3's names (flax ``Dense_i`` kernels are (in, out): transposed)."""
    import torch
    params = model.policy.actor_state.params["params"]
    dense = sorted((k for k in params if k.startswith("Dense_")), key=lambda k: int(k.split("_")[1]))
    *hidden, mean, _log_std = dense
    names = [f"latent_pi.{2 * j}" for j in range(len(hidden))] + ["mu"]
    state = {}
    for name, key in zip(names, [*hidden, mean]):
        state[f"{name}.weight"] = torch.tensor(np.asarray(params[key]["kernel"]).T.copy())
        state[f"{name}.bias"] = torch.tensor(np.asarray(params[key]["bias"]).copy())
    return state


def actor_state(model: BaseAlgorithm) -> dict:
    """The actor's tensors of a stable-baselines3 SAC or PPO model.

    :param model: the SB3 model (or sbx's SAC).
    :returns: name -> tensor (detached CPU copies), what :class:`wrist_gym.rl.policy_file.Actor` needs.
    """
    if hasattr(model.policy, "actor_state"):            # sbx: a JAX model behind SB3's interface
        return _sbx_actor_state(model)
    state = model.policy.state_dict()
    if type(model).__name__ == "SAC":
        keep = ("actor.latent_pi.", "actor.mu.")
        return {k[len("actor."):]: v.detach().cpu().clone() for k, v in state.items() if k.startswith(keep)}
    keep = ("mlp_extractor.policy_net.", "action_net.")
    return {k: v.detach().cpu().clone() for k, v in state.items() if k.startswith(keep)}


def save_policy(model: BaseAlgorithm, path: str | os.PathLike[str], config: dict,
                card: dict | None = None) -> pathlib.Path:
    """Save the actor as ``<path>.pt`` (its state dict) + ``<path>.json`` (``config`` + ``model_card``).

    :param model: the SB3 model.
    :param path: the file, with or without its ``.pt`` suffix.
    :param config: the policy card's fields.
    :param card: the model card.
    :returns: the ``.pt`` path.
    """
    return save_weights(actor_state(model), path, config, card)


def train_sb3(config: dict, folder: pathlib.Path, steps: int, wall_s: float, *, seed: int = 0, resume: bool = False,
              n_envs: int = 1, vec_mode: str = "batched", progress_bar: bool = False) -> pathlib.Path:
    """Train ``config`` with stable-baselines3.

    ``folder`` gets ``checkpoint.zip`` (+ its replay buffer, for ``resume``), ``curve.json``, ``curve.png`` and the safe
    policy ``<name>.pt`` + ``<name>.json`` (a ``recurrent-ppo`` LSTM: its SB3 ``<name>.zip`` + ``.json``; no safe file
    reads an LSTM).

    :param config: the training config (:mod:`wrist_gym.rl.configs`).
    :param folder: the run's folder.
    :param steps: the budget in policy steps.
    :param wall_s: the budget in seconds of training.
    :param seed: the training seed.
    :param resume: whether to continue from ``folder``'s checkpoint.
    :param n_envs: the number of parallel envs.
    :param vec_mode: ``"batched"`` steps the ``n_envs`` envs in one :class:`wrist_gym.vector.WristVectorEnv` through
        :class:`wrist_gym.rl.vec_env.BatchedTrainingEnv`; ``"subproc"`` one process per env (SB3 ``SubprocVecEnv``;
        ``DummyVecEnv`` for one env). Both give the same transitions.
    :param progress_bar: whether to show a progress bar.
    :returns: the saved policy's path.
    :raises ValueError: for an unknown ``algo`` or ``backend``, or ``backend = "sbx"`` with another algo than ``sac``.
    :raises ImportError: for ``recurrent-ppo`` without sb3-contrib, ``backend = "sbx"`` without sbx-rl.
    """
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    name = config["name"]
    recurrent = config["algo"] == "recurrent-ppo"
    algos = {"sac": SAC, "ppo": PPO}
    if recurrent:                                       # sb3-contrib (pip install sb3-contrib)
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError as error:
            raise ImportError(f"config {name!r} (algo recurrent-ppo) needs sb3-contrib: "
                              f"pip install \"wrist-gym[rl]\" (or pip install sb3-contrib)") from error
        algos["recurrent-ppo"] = RecurrentPPO
    if config["algo"] not in algos:
        raise ValueError(f"unknown algo {config['algo']!r} in config {name!r}; valid: {', '.join(ALGOS)}")
    backend = config.get("backend", "sb3")
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r} in config {name!r}; valid: {', '.join(BACKENDS)}")
    if backend == "sbx":
        if config["algo"] != "sac":
            raise ValueError(f"config {name!r}: backend sbx trains algo sac only, not {config['algo']!r}")
        try:
            import sbx
        except ImportError as error:
            raise ImportError(f"config {name!r} (backend sbx) needs sbx-rl: pip install \"wrist-gym[sbx]\" "
                              f"(or pip install sbx-rl)") from error
        algos["sac"] = sbx.SAC
    algo = algos[config["algo"]]
    if vec_mode == "batched":
        vec = make_batched_training_env(config, n_envs)
    else:
        factories = [functools.partial(make_training_env, config, seed + i) for i in range(n_envs)]
        vec = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    vec.seed(seed)
    hp = dict(config["hyperparameters"])
    net = hp.pop("net_arch")
    policy_kwargs = {"net_arch": net}
    if recurrent:
        policy_kwargs["lstm_hidden_size"] = hp.pop("lstm_hidden_size", 64)
    checkpoint = folder / "checkpoint.zip"
    curve_path = folder / "curve.json"
    state = {"curve": [], "wall_before": 0.0}
    if resume and checkpoint.is_file():
        model = algo.load(checkpoint, env=vec, device="cpu")       # our own checkpoint (pickle: not for sharing)
        if config["algo"] == "sac" and (folder / "replay.pkl").is_file():
            model.load_replay_buffer(folder / "replay.pkl")
        if curve_path.is_file():
            state.update(json.loads(curve_path.read_text()))
    else:
        model = algo("MlpLstmPolicy" if recurrent else "MlpPolicy", vec, seed=seed, verbose=0, device="cpu",
                     policy_kwargs=policy_kwargs, **hp)
    base_eval = None
    if config["front_end"].get("residual"):             # the base controller alone (policy action 0)
        base_eval = evaluate(config, lambda x: np.zeros(2))

    class Predict:                                       # stateless for MLPs; carries the LSTM state otherwise
        def __init__(self):
            self.reset()

        def reset(self):
            self.lstm, self.start = None, np.ones(1, bool)

        def __call__(self, x):
            if not recurrent:
                return model.predict(x, deterministic=True)[0]
            action, self.lstm = model.predict(x, state=self.lstm, episode_start=self.start, deterministic=True)
            self.start = np.zeros(1, bool)
            return action

    predict = Predict()
    start = time.perf_counter()

    def record():
        result = evaluate(config, predict)
        result.update(steps=int(model.num_timesteps), wall_s=state["wall_before"] + time.perf_counter() - start)
        if base_eval:
            result["base_reduction_db"], result["base_return"] = base_eval["reduction_db"], base_eval["mean_return"]
        state["curve"].append(result)
        model.save(checkpoint)
        if config["algo"] == "sac":
            model.save_replay_buffer(folder / "replay.pkl")
        curve_path.write_text(json.dumps({"curve": state["curve"], "wall_before": result["wall_s"]}, indent=1))
        plot_curve(state["curve"], folder / "curve.png", f"{name} (seed {seed})")
        print(f"[{name}] steps {result['steps']} wall {result['wall_s']:.0f} s return {result['mean_return']:.1f} "
              f"reduction {result['reduction_db']:.1f} dB ended early {result['ended_early']}", flush=True)

    class Budget(BaseCallback):
        """The evaluations, the wall-time budget and the progress bar (tqdm, a core dependency: SB3's own bar
        needs ``rich``, which the package does not depend on)."""

        def __init__(self):
            super().__init__()
            self.next_eval = model.num_timesteps + config["eval_every"]
            self.bar = None

        def _on_training_start(self):
            if progress_bar:
                from tqdm.auto import tqdm
                self.bar = tqdm(total=steps, initial=min(model.num_timesteps, steps), unit="step", desc=name)

        def _on_training_end(self):
            if self.bar is not None:
                self.bar.close()

        def _on_step(self):
            if self.bar is not None:
                self.bar.update(self.training_env.num_envs)
            if self.num_timesteps >= self.next_eval:
                self.next_eval += config["eval_every"]
                record()
            return state["wall_before"] + time.perf_counter() - start < wall_s

    if not state["curve"]:
        record()                                         # the untrained policy (residual: ≈ the base controller)
    remaining = max(steps - model.num_timesteps, 0)
    if remaining:
        model.learn(total_timesteps=remaining, callback=Budget(), reset_num_timesteps=False)
    if state["curve"][-1]["steps"] != model.num_timesteps:
        record()
    vec.close()
    final = state["curve"][-1]
    if recurrent:                                       # no safe file for an LSTM: the SB3 zip + the curve
        path = folder / f"{name}.zip"
        model.save(path)
        path.with_suffix(".json").write_text(json.dumps(
            {"name": name, "algo": config["algo"], "training": {"config": config, "seed": seed,
             "steps": int(model.num_timesteps), "wall_s": final["wall_s"]}, "versions": versions(),
             "curve": state["curve"]}, indent=2, default=json_default))
        return path
    meta, card = policy_metadata(config, seed=seed, steps=int(model.num_timesteps), wall_s=final["wall_s"],
                                 n_envs=n_envs, vec_mode=vec_mode, budget={"steps": steps, "wall_s": wall_s},
                                 curve=state["curve"], base_eval=base_eval, final=final, net_arch=net)
    return save_policy(model, folder / name, meta, card)
