"""Learned policies with memory and residual learning; their safe file format; named training configs.

A policy is a small MLP behind a **front end** that is the same in training and in use (``PolicyFrontEnd``):

* **observation**: the env's observation (scaled: angles ×10, velocities ×1) + a **history window** of the
  sensed samples (q1, q2, q̇1, q̇2) — ``history`` samples, one every ``history_every`` control steps (default
  20 × 10 steps at 500 Hz = 0.4 s at 50 Hz: more than one period of a 3 Hz tremor), newest first, zeros
  before the episode's first sample — + (residual) the base controller's action / the action scale;
* **action** in [-1, 1]²: the torque ``action · action_scale`` (0 = no torque), or with ``residual`` the base
  controller's torque + ``residual_limit · action`` (N·m): the policy learns a bounded correction to
  ``bmflc`` (suppress) or ``pd-bmflc`` (assist). ``action_repeat`` control steps per policy decision (the base
  controller and the window still run every step).

**Safe files**: ``<name>.pt`` holds only the actor's tensors (a plain state dict, read with
``torch.load(weights_only=True)``: a crafted pickle cannot run code) and ``<name>.json`` its config (the front
end, the layer sizes, the activation) and a model card. :func:`load_policy` reads them; no
stable-baselines3 code or pickle is involved. A stable-baselines3 ``.zip`` is read the same safe way
(``policy.pth`` as weights only, ``data`` as JSON text, its pickled fields never decoded).
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from typing import TYPE_CHECKING

import gymnasium
import numpy as np

from wrist_gym import controllers

if TYPE_CHECKING:
    import os
    from collections.abc import Callable, Mapping, Sequence
    from importlib.abc import Traversable
    from typing import Any, BinaryIO

    import numpy.typing as npt
    from stable_baselines3.common.base_class import BaseAlgorithm


ANGLE_SCALE, VELOCITY_SCALE = 10.0, 1.0
SAFE_FORMAT = "wrist-gym-policy/1"


# --- the history window ----------------------------------------------------------------------------------
class HistoryWindow:
    """The last ``samples`` values of a signal taken every ``every`` pushes, newest first; zeros before the
    first push after :meth:`reset`. ``window()[i]`` is the value pushed ``i·every`` pushes ago."""

    def __init__(self, samples: int, every: int, channels: int) -> None:
        if samples < 1 or every < 1 or channels < 1:
            raise ValueError(f"samples, every and channels must be >= 1, got {samples}, {every}, {channels}")
        self.samples, self.every, self.channels = int(samples), int(every), int(channels)
        self._length = (self.samples - 1) * self.every + 1
        self._buffer = np.zeros((self._length, self.channels))
        self._index = np.arange(self.samples) * self.every
        self.reset()

    def reset(self) -> None:
        self._buffer[:] = 0.0
        self._head = -1          # position of the newest sample

    def push(self, value: npt.ArrayLike) -> None:
        self._head = (self._head + 1) % self._length
        self._buffer[self._head] = value

    def window(self) -> np.ndarray:
        """(samples, channels), row 0 the newest."""
        return self._buffer[(self._head - self._index) % self._length]


# --- the front end ------------------------------------------------------------------------------------------
#: bounds of a front end read from a file (a card is data from anywhere: its sizes are checked before use)
MAX_HISTORY = 1000                # samples in the window
MAX_HISTORY_EVERY = 1000          # control steps between two window samples
MAX_WINDOW_STEPS = 100_000        # (history - 1) * history_every + 1: the window's buffer length
MAX_ACTION_REPEAT = 1000          # control steps per policy decision
MAX_RESIDUAL_LIMIT = 50.0         # N·m of correction at |action| = 1
MAX_HIGHPASS_HZ = 100.0           # the residual high-pass corner
TASKS = ("assist", "suppress")


class PolicyFileError(ValueError):
    """A policy file (card ``.json``, weights ``.pt``, SB3 ``.zip``) that cannot be used: names the file, the
    field and what was expected."""

    def __init__(self, file: Any, field: str | None, expected: str, got: Any = None, *, has_got: bool = True) -> None:
        where = f"{file}: " if file is not None else ""
        what = f"field {field!r}: " if field else ""
        tail = f", got {_short(got)}" if has_got else ""
        super().__init__(f"{where}{what}expected {expected}{tail}")
        self.file, self.field, self.expected = file, field, expected


def _short(value, limit=80):
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _is_int(value):
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _json_data(value):
    """Whether ``value`` is plain JSON data (no object a constructor would interpret as code)."""
    if value is None or isinstance(value, (bool, str)) or _is_number(value):
        return True
    if isinstance(value, list):
        return all(_json_data(v) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and _json_data(v) for k, v in value.items())
    return False


@dataclasses.dataclass
class FrontEndSpec:
    """What a policy sees and does (saved in its JSON). Every field is checked at construction: a card is
    data, so its base controller must be a name of the closed registry
    (:func:`wrist_gym.controllers.data_file_names`) and its sizes lie within the ``MAX_*`` bounds above."""

    task: str = "assist"
    history: int = 20
    history_every: int = 10
    residual: str | None = None              # base controller name, or None
    residual_kwargs: dict = dataclasses.field(default_factory=dict)
    residual_limit: float = 1.0              # N·m of correction at |action| = 1
    action_repeat: int = 1
    #: a causal 1st-order high-pass (Hz) on the residual torque (None: none): the correction keeps no steady
    #: part, so a learned bias cannot offset the base controller's set point (tremor band: phase lead < 6°)
    residual_highpass_hz: float | None = None

    def __post_init__(self) -> None:
        self.validate()

    def validate(self, file: Any = None) -> None:
        """Raise :class:`PolicyFileError` (file, ``front_end.<field>``, expected) for the first invalid field."""
        def bad(field, expected, got):
            raise PolicyFileError(file, f"front_end.{field}", expected, got)
        if self.task not in TASKS:
            bad("task", f"one of {', '.join(TASKS)}", self.task)
        if not _is_int(self.history) or not 0 <= self.history <= MAX_HISTORY:
            bad("history", f"an integer in [0, {MAX_HISTORY}] (0: no window)", self.history)
        if not _is_int(self.history_every) or not 1 <= self.history_every <= MAX_HISTORY_EVERY:
            bad("history_every", f"an integer in [1, {MAX_HISTORY_EVERY}]", self.history_every)
        if self.history and (self.history - 1) * self.history_every + 1 > MAX_WINDOW_STEPS:
            bad("history", f"(history - 1) * history_every + 1 <= {MAX_WINDOW_STEPS} control steps",
                [self.history, self.history_every])
        if self.residual is not None:
            valid = controllers.data_file_names()
            if not isinstance(self.residual, str) or self.residual not in valid:
                bad("residual", f"null or a controller name of the registry (a card names, it never imports): "
                                f"{', '.join(valid)}", self.residual)
        if not isinstance(self.residual_kwargs, dict) or not _json_data(self.residual_kwargs):
            bad("residual_kwargs", "an object of plain JSON values (the base controller's keyword arguments)",
                self.residual_kwargs)
        if self.residual_kwargs and self.residual is None:
            bad("residual_kwargs", "an empty object when residual is null", self.residual_kwargs)
        if not _is_number(self.residual_limit) or not 0 < self.residual_limit <= MAX_RESIDUAL_LIMIT:
            bad("residual_limit", f"a finite number in (0, {MAX_RESIDUAL_LIMIT:g}] N·m", self.residual_limit)
        if not _is_int(self.action_repeat) or not 1 <= self.action_repeat <= MAX_ACTION_REPEAT:
            bad("action_repeat", f"an integer in [1, {MAX_ACTION_REPEAT}]", self.action_repeat)
        hp = self.residual_highpass_hz
        if hp is not None and (not _is_number(hp) or not 0 < hp <= MAX_HIGHPASS_HZ):
            bad("residual_highpass_hz", f"null or a finite number in (0, {MAX_HIGHPASS_HZ:g}] Hz", hp)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any], file: Any = None) -> FrontEndSpec:
        if not isinstance(data, dict):
            raise PolicyFileError(file, "front_end", "an object (or \"legacy\")", data)
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - fields)
        if unknown:
            raise PolicyFileError(file, "front_end", f"only the fields {', '.join(sorted(fields))}",
                                  f"unknown {unknown}")
        spec = cls.__new__(cls)
        for field in dataclasses.fields(cls):
            default = field.default_factory() if field.default_factory is not dataclasses.MISSING else field.default
            setattr(spec, field.name, data.get(field.name, default))
        spec.validate(file)
        return spec


def action_scale(env: gymnasium.Env) -> np.ndarray:
    space = env.unwrapped.action_space
    return np.maximum(np.abs(space.low), np.abs(space.high))


def _obs_scale(size):
    return np.array([ANGLE_SCALE, ANGLE_SCALE, VELOCITY_SCALE, VELOCITY_SCALE] * (size // 4))


class PolicyFrontEnd:
    """Observation vector and torque of a policy for one env (stateful: the window and the base controller).

    ``env`` is what a controller gets (the env, or ``controllers.ModelView`` of it); ``controller_kwargs`` go to
    the base controller (e.g. ``model="nominal"``)."""

    def __init__(self, env: gymnasium.Env, spec: FrontEndSpec,
                 controller_kwargs: Mapping[str, Any] | None = None) -> None:
        self.spec = spec
        self.env = env
        base = env.unwrapped
        self.obs_size = int(base.observation_space.shape[0])
        self.scale = action_scale(env)
        self.low, self.high = base.action_space.low.copy(), base.action_space.high.copy()
        self.window = HistoryWindow(spec.history, spec.history_every, 4) if spec.history else None
        self.base = None
        if spec.residual:
            self.base = controllers.make(spec.residual, env, **dict(spec.residual_kwargs, **(controller_kwargs or {})))
        self._obs_scale = _obs_scale(self.obs_size)
        self._base_action = np.zeros(2)
        self._hp_alpha = None
        if spec.residual_highpass_hz is not None:
            if not spec.residual_highpass_hz > 0:
                raise ValueError(f"residual_highpass_hz must be > 0 Hz or None, got {spec.residual_highpass_hz!r}")
            rc = 1.0 / (2 * math.pi * float(spec.residual_highpass_hz))
            self._hp_alpha = rc / (rc + float(base.control_dt))
        self._hp_in, self._hp_out = np.zeros(2), np.zeros(2)
        self.size = self.obs_size + (4 * spec.history if spec.history else 0) + (2 if self.base else 0)

    def reset(self, seed: int | None = None) -> None:
        if self.window is not None:
            self.window.reset()
        if self.base is not None:
            self.base.reset(seed=seed)
        self._base_action[:] = 0.0
        self._hp_in[:] = 0.0
        self._hp_out[:] = 0.0

    def sense(self, obs: npt.ArrayLike, info: Mapping[str, Any] | None) -> None:
        """Call once per control step with the env's observation and (device) info: updates the window and
        the base controller's action for this step."""
        obs = np.asarray(obs, float)
        if self.window is not None:
            self.window.push(obs[:4])
        if self.base is not None:
            self._base_action[:] = self.base.act(obs, info)

    def observation(self, obs: npt.ArrayLike) -> np.ndarray:
        parts = [np.asarray(obs, float) * self._obs_scale]
        if self.window is not None:
            parts.append((self.window.window() * self._obs_scale[:4]).ravel())
        if self.base is not None:
            parts.append(self._base_action / self.scale)
        return np.concatenate(parts).astype(np.float32)

    def torque(self, action: npt.ArrayLike) -> np.ndarray:
        action = np.clip(np.asarray(action, float), -1.0, 1.0)
        if self.base is not None:
            residual = self.spec.residual_limit * action
            if self._hp_alpha is not None:      # one call per control step: y_k = α (y_{k-1} + x_k − x_{k-1})
                self._hp_out = self._hp_alpha * (self._hp_out + residual - self._hp_in)
                self._hp_in = residual
                residual = self._hp_out
            torque = self._base_action + residual
        else:
            torque = action * self.scale
        return np.clip(torque, self.low, self.high)


def controller_info(env: gymnasium.Env, info: dict[str, Any]) -> dict[str, Any]:
    """What a controller may read from info: in suppress only :func:`wrist_gym.tasks.device_info`."""
    from wrist_gym.tasks import device_info
    return device_info(info) if env.unwrapped.task.name == "suppress" else info


class TremorBandShaping:
    """A training-only reward term for the assist task: ``−Σ W_i hp(q_i − ρ_i)²`` per control step, hp the
    causal 2nd-order Butterworth high-pass at ``band_hz`` of the true tracking error (the tremor-band error;
    the suppress task's ``reward_tremor`` on the assist error). Set by a config's ``"shaping"``.

    Why: once a base controller cancels the tremor, the assist reward (the MPC paper's stage cost) is almost
    all effort and voluntary lag; the tremor-band error that the benchmark measures is 1e-4 of it, so a
    policy trained on it learns to track the voluntary motion (measured: docs/rl.md) and not to suppress."""

    def __init__(self, weights: Sequence[float], band_hz: float, control_dt: float) -> None:
        from .tasks import _Biquad, _weights
        self.weights = _weights(weights, "shaping tremor_weights", 2).tolist()
        self.filter = _Biquad(float(band_hz), 1.0 / control_dt, "high")

    def reset(self) -> None:
        self.filter.reset()

    def __call__(self, angles: npt.ArrayLike, reference: npt.ArrayLike) -> float:
        h1 = self.filter(0, float(angles[0]) - float(reference[0]))
        h2 = self.filter(1, float(angles[1]) - float(reference[1]))
        return -(self.weights[0] * h1 * h1 + self.weights[1] * h2 * h2)


def make_shaping(config: Mapping[str, Any], env: gymnasium.Env) -> TremorBandShaping | None:
    """The config's training-only reward term (``"shaping": {"tremor_weights": [..], "band_hz": 2.0}``), or None."""
    shaping = config.get("shaping")
    if not shaping:
        return None
    unknown = sorted(set(shaping) - {"tremor_weights", "band_hz"})
    if unknown:
        raise ValueError(f"unknown shaping field(s) {unknown}; valid: tremor_weights, band_hz")
    return TremorBandShaping(shaping["tremor_weights"], shaping.get("band_hz", 2.0), env.unwrapped.control_dt)


class PolicyEnv(gymnasium.Wrapper):
    """The env as the policy sees it in training: observations and actions through a :class:`PolicyFrontEnd`,
    ``action_repeat`` control steps per action (rewards summed), rewards × ``reward_scale``; ``info`` gains
    ``tremor_hp_power`` pieces for the evaluation (see :func:`evaluate`)."""

    def __init__(self, env: gymnasium.Env, spec: FrontEndSpec, reward_scale: float = 1.0,
                 controller_kwargs: Mapping[str, Any] | None = None, shaping: TremorBandShaping | None = None) -> None:
        super().__init__(env)
        self.front = PolicyFrontEnd(env, spec, controller_kwargs)
        self.shaping = shaping
        self.reward_scale = float(reward_scale)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, shape=(self.front.size,), dtype=np.float32)
        self._obs, self._info = None, None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.front.reset(seed=seed)
        if self.shaping is not None:
            self.shaping.reset()
        self.front.sense(obs, controller_info(self.env, info))
        self._obs = obs
        return self.front.observation(obs), info

    def step(self, action: npt.ArrayLike) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        total = 0.0
        for i in range(self.front.spec.action_repeat):
            obs, reward, terminated, truncated, info = self.env.step(self.front.torque(action))
            total += reward
            if self.shaping is not None:
                total += self.shaping(info["angles"], info["reference"])
            if terminated or truncated:
                break
            self.front.sense(obs, controller_info(self.env, info))
        self._obs = obs
        return self.front.observation(obs), self.reward_scale * total, terminated, truncated, info


# --- the actor network and the safe files --------------------------------------------------------------
ACTIVATIONS = ("relu", "tanh")


def _layers_from_state(state, prefix):
    """Linear layers ``prefix.<i>.weight`` in order -> [(weight key, bias key), ...]."""
    indices = sorted({int(k[len(prefix):].split(".")[0]) for k in state if k.startswith(prefix) and k.endswith(".weight")})
    return [(f"{prefix}{i}.weight", f"{prefix}{i}.bias") for i in indices]


#: bounds of an actor read from a file
MAX_INPUT_SIZE = 100_000
MAX_PARAMETERS = 10_000_000
MAX_CARD_BYTES = 4 * 2**20        # a policy card (.json)
MAX_WEIGHTS_BYTES = 256 * 2**20   # a weights file (.pt) or an SB3 archive (.zip)
ALGOS = ("sac", "ppo", "ars")


class Actor:
    """The deterministic action of an MLP actor from its tensors (numpy): SAC tanh(mu(h)), PPO clip(mean),
    ARS clip(W x + b) (a linear policy). Shapes, sizes and values are checked here (:class:`PolicyFileError`):
    each weight a 2-D matrix, each bias a vector of its rows, layers that chain, 2 outputs, finite values."""

    def __init__(self, state: dict, config: dict, file: Any = None) -> None:
        self.algo = config.get("algo")
        if self.algo not in ALGOS:
            raise PolicyFileError(file, "algo", f"one of {', '.join(ALGOS)}", self.algo)
        activation = config.get("activation", "relu" if self.algo == "sac" else "tanh")
        if activation not in ACTIVATIONS:
            raise PolicyFileError(file, "activation", f"one of {', '.join(ACTIVATIONS)}", activation)
        self._act = np.tanh if activation == "tanh" else (lambda x: np.maximum(x, 0.0))
        state = {k: np.asarray(v.detach().cpu().numpy() if hasattr(v, "detach") else v, np.float64)
                 for k, v in state.items()}
        if self.algo == "sac":
            hidden, head = _layers_from_state(state, "latent_pi."), ("mu.weight", "mu.bias")
        elif self.algo == "ppo":
            hidden, head = _layers_from_state(state, "mlp_extractor.policy_net."), ("action_net.weight", "action_net.bias")
        else:                                    # ars: a linear policy (the observation normalisation folded in)
            hidden, head = [], ("linear.weight", "linear.bias")
        missing = [k for pair in hidden + [head] for k in pair if k not in state]
        if missing:
            raise PolicyFileError(file, "weights", f"the {self.algo} tensors {', '.join(missing)}",
                                  sorted(state)[:8])
        size = None
        total = 0
        for w_key, b_key in hidden + [head]:
            w, b = state[w_key], state[b_key]
            if w.ndim != 2 or b.ndim != 1 or w.shape[0] != b.shape[0] or 0 in w.shape:
                raise PolicyFileError(file, w_key, f"a non-empty (out, in) matrix with a bias {b_key} of shape "
                                                   f"(out,)", f"shapes {w.shape} and {b.shape}")
            if size is not None and w.shape[1] != size:
                raise PolicyFileError(file, w_key, f"{size} inputs (the previous layer's outputs)", w.shape[1])
            if size is None and w.shape[1] > MAX_INPUT_SIZE:
                raise PolicyFileError(file, w_key, f"at most {MAX_INPUT_SIZE} inputs", w.shape[1])
            total += w.size + b.size
            if total > MAX_PARAMETERS:
                raise PolicyFileError(file, "weights", f"at most {MAX_PARAMETERS} parameters", total)
            if not (np.isfinite(w).all() and np.isfinite(b).all()):
                raise PolicyFileError(file, w_key, "finite values", "NaN or inf", has_got=True)
            size = w.shape[0]
        if size != 2:
            raise PolicyFileError(file, head[0], "2 outputs (the FE and RUD actions)", size)
        self.layers = [(state[w], state[b]) for w, b in hidden]
        self.head = (state[head[0]], state[head[1]])
        self.input_size = int((self.layers[0][0] if self.layers else self.head[0]).shape[1])

    def __call__(self, x):
        h = np.asarray(x, np.float64)
        for w, b in self.layers:
            h = self._act(w @ h + b)
        out = self.head[0] @ h + self.head[1]
        return np.tanh(out) if self.algo == "sac" else np.clip(out, -1.0, 1.0)


def actor_state(model: BaseAlgorithm) -> dict:
    """The actor's tensors of a stable-baselines3 SAC or PPO model (what :class:`Actor` needs)."""
    state = model.policy.state_dict()
    if type(model).__name__ == "SAC":
        keep = ("actor.latent_pi.", "actor.mu.")
        return {k[len("actor."):]: v.detach().cpu().clone() for k, v in state.items() if k.startswith(keep)}
    keep = ("mlp_extractor.policy_net.", "action_net.")
    return {k: v.detach().cpu().clone() for k, v in state.items() if k.startswith(keep)}


def save_policy(model: BaseAlgorithm, path: str | os.PathLike[str], config: dict,
                card: dict | None = None) -> pathlib.Path:
    """``<path>.pt`` (the actor's state dict) + ``<path>.json`` (``config`` + ``model_card``)."""
    return save_weights(actor_state(model), path, config, card)


def save_weights(state: Mapping[str, Any], path: str | os.PathLike[str], config: dict,
                 card: dict | None = None) -> pathlib.Path:
    """``<path>.pt`` (a plain dict of named tensors) + ``<path>.json`` (``config`` + ``model_card``)."""
    import torch
    path = pathlib.Path(path).with_suffix(".pt")
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save(dict(state), path)
    meta = dict(config, format=SAFE_FORMAT, model_card=card or {})
    path.with_suffix(".json").write_text(json.dumps(meta, indent=2, default=_json_default))
    return path


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    raise TypeError(f"not JSON: {value!r}")


def load_weights(path_or_file: str | os.PathLike[str] | BinaryIO | Traversable) -> dict[str, Any]:
    """A plain state dict with ``torch.load(weights_only=True)``: anything else (a pickled object) is refused
    with a ValueError, and no code in the file runs."""
    import pickle

    import torch
    if isinstance(path_or_file, (str, pathlib.Path)):
        _check_size(path_or_file, MAX_WEIGHTS_BYTES, "policy weights")
    try:
        state = torch.load(path_or_file, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, AttributeError, TypeError, EOFError, ValueError, KeyError,
            IndexError, OSError) as error:
        raise ValueError(f"refused to load policy weights from {path_or_file}: not a plain state dict of tensors "
                         f"({type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()):
        raise ValueError(f"refused to load policy weights from {path_or_file}: not a dict of named tensors")
    return state


def _check_size(path, limit, what):
    size = pathlib.Path(path).stat().st_size
    if size > limit:
        raise PolicyFileError(path, None, f"{what} of at most {limit // 2**20} MiB", f"{size / 2**20:.1f} MiB")


def _read_json(path, what="a policy card"):
    """A JSON object from ``path`` (PolicyFileError naming the file otherwise)."""
    _check_size(path, MAX_CARD_BYTES, what)
    try:
        data = json.loads(pathlib.Path(path).read_bytes().decode("utf-8"))
    except UnicodeDecodeError as error:
        raise PolicyFileError(path, None, f"{what} in UTF-8 JSON", f"undecodable bytes ({error.reason})") from None
    except json.JSONDecodeError as error:
        raise PolicyFileError(path, None, f"{what} in JSON",
                              f"invalid JSON at line {error.lineno} column {error.colno} ({error.msg})") from None
    except RecursionError:
        raise PolicyFileError(path, None, f"{what} in JSON", "nesting too deep") from None
    if not isinstance(data, dict):
        raise PolicyFileError(path, None, f"{what}: a JSON object", type(data).__name__)
    return data


def _sb3_zip(path):
    """(state dict, config) of a stable-baselines3 .zip, read without unpickling anything."""
    import io
    import zipfile
    _check_size(path, MAX_WEIGHTS_BYTES, "a stable-baselines3 archive")
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            if "policy.pth" not in names or "data" not in names:
                raise PolicyFileError(path, None, "a stable-baselines3 archive (with policy.pth and data)",
                                      sorted(names)[:8])
            for name in ("policy.pth", "data"):
                if archive.getinfo(name).file_size > MAX_WEIGHTS_BYTES:
                    raise PolicyFileError(path, name, f"at most {MAX_WEIGHTS_BYTES // 2**20} MiB uncompressed",
                                          archive.getinfo(name).file_size)
            state = load_weights(io.BytesIO(archive.read("policy.pth")))
            raw = archive.read("data")
    except zipfile.BadZipFile as error:
        raise PolicyFileError(path, None, "a stable-baselines3 .zip archive", f"not a zip file ({error})") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as error:
        raise PolicyFileError(path, "data", "JSON text", f"{type(error).__name__}") from None
    if not isinstance(data, dict):
        raise PolicyFileError(path, "data", "a JSON object", type(data).__name__)
    if any(k.startswith("actor.latent_pi.") for k in state):
        algo = "sac"
        state = {k[len("actor."):]: v for k, v in state.items() if k.startswith(("actor.latent_pi.", "actor.mu."))}
    elif any(k.startswith("action_net.") for k in state):
        algo = "ppo"
    else:
        raise PolicyFileError(path, "policy.pth", "a SAC actor or a PPO policy", sorted(state)[:8])
    kwargs = data.get("policy_kwargs", {}) or {}
    activation = "relu" if algo == "sac" else "tanh"
    text = json.dumps(kwargs).lower()
    if "activation_fn" in text:
        activation = "relu" if "relu" in text else "tanh" if "tanh" in text else activation
    space = data.get("observation_space")
    space = space if isinstance(space, dict) else {}
    shape = space.get("_shape") or space.get("shape")
    config = {"algo": algo, "activation": activation, "front_end": "legacy",
              "observation_shape": list(shape) if isinstance(shape, (list, tuple)) else None}
    return state, config


@dataclasses.dataclass
class LoadedPolicy:
    actor: Actor
    config: dict
    path: pathlib.Path
    front_end: FrontEndSpec | None = None

    @property
    def legacy(self) -> bool:
        return self.config.get("front_end") == "legacy"

    def spec(self) -> FrontEndSpec | None:
        return self.front_end


def check_card(config: Mapping[str, Any], file: Any = None) -> FrontEndSpec | None:
    """Check a policy card's own fields (``algo``, ``activation``, ``front_end``, ``task``); the front end it
    describes (None: a legacy policy). Raises :class:`PolicyFileError` naming the file and the field."""
    if not isinstance(config, dict):
        raise PolicyFileError(file, None, "a policy card: a JSON object", type(config).__name__)
    if "algo" not in config:
        raise PolicyFileError(file, "algo", f"one of {', '.join(ALGOS)}", None, has_got=False)
    if config["algo"] not in ALGOS:
        raise PolicyFileError(file, "algo", f"one of {', '.join(ALGOS)}", config["algo"])
    if config.get("activation", "tanh") not in ACTIVATIONS:
        raise PolicyFileError(file, "activation", f"one of {', '.join(ACTIVATIONS)}", config.get("activation"))
    front = config.get("front_end")
    spec = None if front in (None, "legacy") else FrontEndSpec.from_json(front, file)
    task = config.get("task")
    if task is not None and task not in TASKS:
        raise PolicyFileError(file, "task", f"one of {', '.join(TASKS)}", task)
    if task is not None and spec is not None and task != spec.task:
        raise PolicyFileError(file, "task", f"the front end's task {spec.task!r}", task)
    return spec


def load_policy(path: str | os.PathLike[str] | Traversable) -> LoadedPolicy:
    """A policy from ``<name>.pt`` + ``<name>.json`` (or a stable-baselines3 ``.zip``), never unpickling and never
    importing: every field of the card and every tensor is checked here, so a broken or hostile file fails at
    load with a :class:`PolicyFileError` naming the file, the field and what was expected."""
    import importlib.resources
    with importlib.resources.as_file(path) if not isinstance(path, (str, pathlib.Path)) else _Same(path) as real:
        real = pathlib.Path(real)
        if not real.is_file():
            raise PolicyFileError(real, None, "an existing policy file (<name>.pt + <name>.json, or an SB3 .zip)",
                                  None, has_got=False)
        if real.suffix == ".zip":
            state, config = _sb3_zip(real)
            meta = real.with_suffix(".json")
            if meta.is_file():                                     # wrist-gym train's metadata beside it
                config["metadata"] = _read_json(meta, "the policy's metadata")
            card = real
        elif real.suffix == ".pt":
            meta = real.with_suffix(".json")
            if not meta.is_file():
                raise PolicyFileError(real, None, f"its card {meta.name} beside it (a policy is <name>.pt + "
                                                  f"<name>.json)", None, has_got=False)
            config = _read_json(meta)
            if config.get("format") != SAFE_FORMAT:
                raise PolicyFileError(meta, "format", repr(SAFE_FORMAT), config.get("format"))
            card = meta
            state = load_weights(real)
        else:
            raise PolicyFileError(real, None, "a .pt (with its .json card) or a stable-baselines3 .zip",
                                  real.suffix or "no suffix")
        spec = check_card(config, card)
        return LoadedPolicy(Actor(state, config, real), config, real, spec)


class _Same:
    def __init__(self, value):
        self.value = value

    def __enter__(self):
        return self.value

    def __exit__(self, *exc):
        return False


# --- named training configs -----------------------------------------------------------------------------
#: A config: algorithm, env, front end, randomisation ranges, budget (steps and wall time), hyperparameters.
CONFIGS = {
    "suppress-residual-sac": {
        "description": "SAC residual on bmflc, history window, WristSuppress-v0 under the suppress suite's "
                       "realism rule (realistic device, nominal model)",
        "algo": "sac", "env_id": "WristGym/WristSuppress-v0",
        "env_kwargs": {"sensors": "realistic", "actuator": "realistic", "cuff": "realistic"},
        "controller_kwargs": {"model": "nominal"},
        "front_end": {"task": "suppress", "history": 20, "history_every": 10, "residual": "bmflc",
                      "residual_limit": 0.5, "action_repeat": 5},
        "ranges": "suppress", "episode_seconds": 3.0, "reward_scale": 1.0,
        "steps": 60000, "wall_s": 720, "n_envs": 2, "eval_every": 4000,
        "hyperparameters": {"learning_starts": 2000, "batch_size": 256, "buffer_size": 100000, "net_arch": [128, 128], "gamma": 0.97,
                            "train_freq": 1, "gradient_steps": 1, "learning_rate": 3e-4, "ent_coef": "auto_0.02"},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "assist-residual-sac": {
        "description": "SAC residual on pd-bmflc, history window, Wrist-v0 (assist)",
        "algo": "sac", "env_id": "WristGym/Wrist-v0", "env_kwargs": {}, "controller_kwargs": {},
        "front_end": {"task": "assist", "history": 20, "history_every": 10, "residual": "pd-bmflc",
                      "residual_limit": 1.5, "action_repeat": 5},
        "ranges": "assist", "episode_seconds": 3.0, "reward_scale": 0.01,
        "steps": 60000, "wall_s": 720, "n_envs": 2, "eval_every": 4000,
        "hyperparameters": {"learning_starts": 2000, "batch_size": 256, "buffer_size": 100000, "net_arch": [128, 128], "gamma": 0.97,
                            "train_freq": 1, "gradient_steps": 1, "learning_rate": 3e-4, "ent_coef": "auto_0.02"},
        "eval": {"reference": "hold", "tremor": "parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "assist-residual-sac-hp": {
        "description": "SAC residual on pd-bmflc, history window, the residual high-passed at 1 Hz in training "
                       "(limit 1 N·m), Wrist-v0 (assist), 30 min on an idle 2-core machine",
        "algo": "sac", "env_id": "WristGym/Wrist-v0", "env_kwargs": {}, "controller_kwargs": {},
        "front_end": {"task": "assist", "history": 20, "history_every": 10, "residual": "pd-bmflc",
                      "residual_limit": 1.0, "action_repeat": 5, "residual_highpass_hz": 1.0},
        "ranges": "assist", "episode_seconds": 3.0, "reward_scale": 0.01,
        "steps": 400000, "wall_s": 1800, "n_envs": 2, "eval_every": 10000,
        "hyperparameters": {"learning_starts": 2000, "batch_size": 256, "buffer_size": 100000, "net_arch": [128, 128], "gamma": 0.97,
                            "train_freq": 1, "gradient_steps": 1, "learning_rate": 3e-4, "ent_coef": "auto_0.02"},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "tawe-suppress-residual-sac": {
        "description": "SAC residual on bmflc (high-passed at 1 Hz: no steady push against slow motion), "
                       "history window, TAWESuppress-v0 under the suppress suite's realism rule (realistic "
                       "device, nominal model)",
        "algo": "sac", "env_id": "WristGym/TAWESuppress-v0",
        "env_kwargs": {"sensors": "realistic", "actuator": "realistic", "cuff": "realistic"},
        "controller_kwargs": {"model": "nominal"},
        "front_end": {"task": "suppress", "history": 20, "history_every": 10, "residual": "bmflc",
                      "residual_limit": 0.5, "action_repeat": 5, "residual_highpass_hz": 1.0},
        "ranges": "suppress", "episode_seconds": 3.0, "reward_scale": 1.0,
        "steps": 150000, "wall_s": 1200, "n_envs": 1, "eval_every": 4000,
        "hyperparameters": {"learning_starts": 2000, "batch_size": 256, "buffer_size": 100000, "net_arch": [128, 128], "gamma": 0.97,
                            "train_freq": 1, "gradient_steps": 1, "learning_rate": 3e-4, "ent_coef": "auto_0.02"},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "tawe-assist-residual-sac": {
        "description": "SAC residual on pd-bmflc, history window, TAWE-v0 (assist)",
        "algo": "sac", "env_id": "WristGym/TAWE-v0", "env_kwargs": {}, "controller_kwargs": {},
        "front_end": {"task": "assist", "history": 20, "history_every": 10, "residual": "pd-bmflc",
                      "residual_limit": 1.5, "action_repeat": 5},
        # the assist ranges, the passive impedance from 0 to 1.3x measured (the suites use 1x: below 0.7x is outside them)
        "ranges": {"tremor": ["parkinsonian", "essential", "jbme", "narrowband-parkinsonian", "narrowband-essential"],
                   "reference": ["hold", "quasiperiodic"], "hand_scale": {"low": 0.8, "high": 1.2},
                   "stiffness_scale": {"low": 0.0, "high": 1.3}, "damping_scale": {"low": 0.0, "high": 1.3},
                   "tremor_rms_scale": {"low": 0.7, "high": 1.3}},
        "episode_seconds": 3.0, "reward_scale": 0.01,
        "steps": 150000, "wall_s": 1200, "n_envs": 1, "eval_every": 4000,
        "hyperparameters": {"learning_starts": 2000, "batch_size": 256, "buffer_size": 100000, "net_arch": [128, 128], "gamma": 0.97,
                            "train_freq": 1, "gradient_steps": 1, "learning_rate": 3e-4, "ent_coef": "auto_0.02"},
        "eval": {"reference": "hold", "tremor": "parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "assist-residual-ars": {
        "description": "ARS (linear policy, paired rollouts) residual on pd-bmflc, history window, the residual "
                       "high-passed at 1 Hz, Wrist-v0 (assist)",
        "algo": "ars", "env_id": "WristGym/Wrist-v0", "controller_kwargs": {}, "env_kwargs": {},
        "front_end": {"task": "assist", "history": 4, "history_every": 5, "residual": "pd-bmflc",
                      "residual_limit": 0.5, "action_repeat": 1, "residual_highpass_hz": 1.0},
        "ranges": "assist", "episode_seconds": 3.0, "reward_scale": 0.01,
        "steps": 3000000, "wall_s": 900, "eval_every_iterations": 5,
        "hyperparameters": {"directions": 8, "top": 8, "step_size": 0.2, "noise": 0.03, "normalize": False},
        "shaping": {"tremor_weights": [1000000.0, 1000000.0], "band_hz": 2.0},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "tawe-assist-residual-ars": {
        "description": "ARS (linear policy, paired rollouts) residual on pd-bmflc, history window, the residual "
                       "high-passed at 1 Hz, TAWE-v0 (assist)",
        "algo": "ars", "env_id": "WristGym/TAWE-v0", "controller_kwargs": {}, "env_kwargs": {},
        "front_end": {"task": "assist", "history": 4, "history_every": 5, "residual": "pd-bmflc",
                      "residual_limit": 0.5, "action_repeat": 1, "residual_highpass_hz": 1.0},
        "ranges": "assist", "episode_seconds": 3.0, "reward_scale": 0.01,
        "steps": 3000000, "wall_s": 900, "eval_every_iterations": 5,
        "hyperparameters": {"directions": 8, "top": 8, "step_size": 0.2, "noise": 0.03, "normalize": False},
        "shaping": {"tremor_weights": [1000000.0, 1000000.0], "band_hz": 2.0},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "suppress-residual-ars": {
        "description": "ARS (linear policy, paired rollouts) residual on damping (bmflc drives the hand out of "
                       "its range on eq33 + essential tremor on WristSuppress-v0), history window, the residual "
                       "high-passed at 1 Hz, WristSuppress-v0 under the suppress suite's realism rule "
                       "(realistic device, nominal model)",
        "algo": "ars", "env_id": "WristGym/WristSuppress-v0",
        "env_kwargs": {"sensors": "realistic", "actuator": "realistic", "cuff": "realistic"},
        "controller_kwargs": {"model": "nominal"},
        "front_end": {"task": "suppress", "history": 4, "history_every": 5, "residual": "damping",
                      "residual_limit": 0.5, "action_repeat": 1, "residual_highpass_hz": 1.0},
        "ranges": "suppress", "episode_seconds": 3.0, "reward_scale": 1.0,
        "steps": 3000000, "wall_s": 900, "eval_every_iterations": 5,
        "hyperparameters": {"directions": 8, "top": 8, "step_size": 0.2, "noise": 0.03, "normalize": False},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "tawe-suppress-residual-ars": {
        "description": "ARS (linear policy, paired rollouts) residual on damping (bmflc drives the hand out of "
                       "its range on eq33 + essential tremor on WristSuppress-v0), history window, the residual "
                       "high-passed at 1 Hz, TAWESuppress-v0 under the suppress suite's realism rule "
                       "(realistic device, nominal model)",
        "algo": "ars", "env_id": "WristGym/TAWESuppress-v0",
        "env_kwargs": {"sensors": "realistic", "actuator": "realistic", "cuff": "realistic"},
        "controller_kwargs": {"model": "nominal"},
        "front_end": {"task": "suppress", "history": 4, "history_every": 5, "residual": "damping",
                      "residual_limit": 0.5, "action_repeat": 1, "residual_highpass_hz": 1.0},
        "ranges": "suppress", "episode_seconds": 3.0, "reward_scale": 1.0,
        "steps": 3000000, "wall_s": 900, "eval_every_iterations": 5,
        "hyperparameters": {"directions": 8, "top": 8, "step_size": 0.2, "noise": 0.03, "normalize": False},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "suppress-recurrent-ppo": {
        "description": "RecurrentPPO (sb3-contrib, LSTM 64) residual on bmflc, no history window (the LSTM is the "
                       "memory), WristSuppress-v0 under the realism rule; a comparison run, not shipped (an LSTM "
                       "policy is not readable by the safe loader)",
        "algo": "recurrent-ppo", "env_id": "WristGym/WristSuppress-v0",
        "env_kwargs": {"sensors": "realistic", "actuator": "realistic", "cuff": "realistic"},
        "controller_kwargs": {"model": "nominal"},
        "front_end": {"task": "suppress", "history": 0, "history_every": 10, "residual": "bmflc",
                      "residual_limit": 0.5, "action_repeat": 5},
        "ranges": "suppress", "episode_seconds": 3.0, "reward_scale": 1.0,
        "steps": 200000, "wall_s": 600, "n_envs": 1, "eval_every": 4096,
        "hyperparameters": {"n_steps": 1024, "batch_size": 128, "n_epochs": 5, "net_arch": [64], "gamma": 0.97,
                            "learning_rate": 3e-4, "lstm_hidden_size": 64, "ent_coef": 0.0},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 4.0, "seeds": [900, 901]},
    },
    "smoke": {
        "description": "a few hundred steps to test the pipeline (CI)",
        "algo": "sac", "env_id": "WristGym/WristSuppress-v0", "env_kwargs": {}, "controller_kwargs": {},
        "front_end": {"task": "suppress", "history": 4, "history_every": 5, "residual": "bmflc",
                      "residual_limit": 0.5, "action_repeat": 5},
        "ranges": "suppress", "episode_seconds": 0.5, "reward_scale": 1.0,
        "steps": 200, "wall_s": 120, "n_envs": 1, "eval_every": 100,
        "hyperparameters": {"learning_starts": 50, "batch_size": 32, "buffer_size": 1000, "net_arch": [16], "gamma": 0.97,
                            "train_freq": 1, "gradient_steps": 1, "learning_rate": 3e-4, "ent_coef": "auto_0.02"},
        "eval": {"reference": "hold", "tremor": "narrowband-parkinsonian", "seconds": 0.5, "seeds": [900]},
    },
}


def get_config(name_or_path: str | os.PathLike[str]) -> dict:
    path = pathlib.Path(str(name_or_path))
    if name_or_path in CONFIGS:
        return json.loads(json.dumps(CONFIGS[name_or_path])) | {"name": name_or_path}
    if path.suffix == ".json" and path.is_file():
        return json.loads(path.read_text()) | {"name": path.stem}
    raise ValueError(f"unknown training config {name_or_path!r}; valid: {', '.join(CONFIGS)} (or a .json file)")


def _randomized_env(config: dict) -> gymnasium.Env:
    """Randomized(one compiled env of the config): the env under the policy front end."""
    import wrist_gym  # noqa: F401
    from .parameters import PASSIVE_IMPEDANCE
    from .randomization import DEFAULT_RANGES, Randomized
    kwargs = dict(config.get("env_kwargs", {}), episode_seconds=config["episode_seconds"])
    if config["front_end"]["task"] == "assist":
        kwargs = dict(PASSIVE_IMPEDANCE, **kwargs)
    ranges = config["ranges"]
    ranges = DEFAULT_RANGES[ranges] if isinstance(ranges, str) else ranges
    return Randomized(gymnasium.make(config["env_id"], **kwargs), ranges)


def make_training_env(config: dict, seed: int = 0) -> PolicyEnv:
    """Randomized(one compiled env) -> PolicyEnv: what one training worker steps (``vec="subproc"``)."""
    env = _randomized_env(config)
    return PolicyEnv(env, FrontEndSpec.from_json(config["front_end"]), config["reward_scale"],
                     config.get("controller_kwargs"), make_shaping(config, env))


#: how ``train_config`` steps its envs (``--vec``): one batched vector env in-process, or SB3 subprocesses
VEC_MODES = ("batched", "subproc")


def _vec_env_base() -> type:
    from stable_baselines3.common.vec_env import VecEnv
    return VecEnv


class BatchedTrainingEnv:
    """SB3 ``VecEnv`` over one batched :class:`wrist_gym.vector.WristVectorEnv` of the config's envs
    (each ``Randomized``), with a :class:`PolicyFrontEnd` per env: the same observations, rewards, dones and
    infos as ``DummyVecEnv([make_training_env(config)] * n)`` (tested), without a process per env.

    SB3 resets an env in the step where it ended (``terminal_observation`` in its info; the returned
    observation is the new episode's); the vector env's ``NEXT_STEP`` autoreset is not used: an env that ends
    within an ``action_repeat`` is held (not stepped) for the rest of it and reset at its end through
    ``reset_mask``, as ``PolicyEnv`` + ``DummyVecEnv`` do. Built by :func:`make_batched_training_env`
    (a subclass of SB3's ``VecEnv`` created on first use, so that importing this module needs no SB3)."""

    def __init__(self, config: dict, n_envs: int, threads: int | None = None) -> None:
        from .tasks import DEVICE_INFO_KEYS
        from .vector import WristVectorEnv
        envs = [_randomized_env(config) for _ in range(int(n_envs))]
        self.vector = WristVectorEnv.from_envs(envs, threads=threads)
        self.spec = FrontEndSpec.from_json(config["front_end"])
        self.fronts = [PolicyFrontEnd(env, self.spec, config.get("controller_kwargs")) for env in envs]
        self.shapings = [make_shaping(config, env) for env in envs]
        self.reward_scale = float(config["reward_scale"])
        self._gym_envs = envs
        self._info_keys = DEVICE_INFO_KEYS if envs[0].unwrapped.task.name == "suppress" else None
        self._actions = None
        size = self.fronts[0].size
        observation_space = gymnasium.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        action_space = gymnasium.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        _vec_env_base().__init__(self, len(envs), observation_space, action_space)

    @staticmethod
    def _row(infos, i, keys=None):
        """Env i's info dict from the vector env's info arrays (only ``keys`` if given)."""
        keys = [k for k in infos if not k.startswith("_")] if keys is None else [k for k in keys if k in infos]
        return {k: infos[k][i] for k in keys if infos["_" + k][i]}

    def _sense(self, i, obs, infos):
        if isinstance(infos, dict):
            self.fronts[i].sense(obs, self._row(infos, i, self._info_keys))
        else:
            self.fronts[i].sense(obs, infos.row(i, self._info_keys))

    def reset_seeded(self, seeds: Sequence[int]) -> np.ndarray:
        """:meth:`reset` with one seed per env (seeds may repeat: the same draw, for paired rollouts)."""
        if len(seeds) != self.num_envs:
            raise ValueError(f"reset_seeded needs {self.num_envs} seeds (one per env), got {len(seeds)}")
        self._seeds = [int(s) for s in seeds]
        return self.reset()

    def reset(self) -> np.ndarray:
        seeds = list(self._seeds)
        options = [dict(o) for o in self._options]
        if any(options):
            raise ValueError("BatchedTrainingEnv.reset: per-env reset options are not supported (set_options)")
        obs, infos = self.vector.reset(seed=seeds)
        out = np.empty((self.num_envs, self.fronts[0].size), np.float32)
        for i, front in enumerate(self.fronts):
            front.reset(seed=seeds[i])
            if self.shapings[i] is not None:
                self.shapings[i].reset()
            self._sense(i, obs[i], infos)
            out[i] = front.observation(obs[i])
            self.reset_infos[i] = self._row(infos, i)
        self._reset_seeds()
        self._reset_options()
        return out

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        n, actions = self.num_envs, self._actions
        total = np.zeros(n)
        terminated, truncated = np.zeros(n, bool), np.zeros(n, bool)
        active = np.ones(n, bool)
        last = [None] * n                                # (observation row, info arrays) of the last step
        torques = np.zeros((n, 2))
        for _ in range(self.spec.action_repeat):
            indices = np.flatnonzero(active).tolist()
            for i in indices:
                torques[i] = self.fronts[i].torque(actions[i])
            obs, rewards, term, trunc, infos = self.vector._step(torques, active, rows=True)
            for i in indices:
                total[i] += rewards[i]
                if self.shapings[i] is not None:
                    row = infos.row(i, ("angles", "reference"))
                    total[i] += self.shapings[i](row["angles"], row["reference"])
                last[i] = (obs[i], infos)
                if term[i] or trunc[i]:
                    terminated[i], truncated[i], active[i] = term[i], trunc[i], False
                else:
                    self._sense(i, obs[i], infos)
            if not active.any():
                break
        out = np.empty((n, self.fronts[0].size), np.float32)
        step_infos = []
        for i in range(n):
            out[i] = self.fronts[i].observation(last[i][0])
            info = last[i][1].row(i)
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            step_infos.append(info)
        dones = terminated | truncated
        if dones.any():
            obs, infos = self.vector.reset(options={"reset_mask": dones})
            for i in np.flatnonzero(dones).tolist():
                step_infos[i]["terminal_observation"] = out[i].copy()
                self.fronts[i].reset(seed=None)
                if self.shapings[i] is not None:
                    self.shapings[i].reset()
                self._sense(i, obs[i], infos)
                out[i] = self.fronts[i].observation(obs[i])
                self.reset_infos[i] = self._row(infos, i)
        rewards = (self.reward_scale * total).astype(np.float32)
        return out, rewards, dones, step_infos

    def close(self) -> None:
        self.vector.close()

    def _targets(self, indices):
        return [self._gym_envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [env.get_wrapper_attr(attr_name) for env in self._targets(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        for env in self._targets(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any) -> list[Any]:
        return [env.get_wrapper_attr(method_name)(*method_args, **method_kwargs) for env in self._targets(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        from stable_baselines3.common import env_util
        return [env_util.is_wrapped(env, wrapper_class) for env in self._targets(indices)]


_BATCHED_CLASS = []


def make_batched_training_env(config: dict, n_envs: int, threads: int | None = None) -> BatchedTrainingEnv:
    """The SB3 ``VecEnv`` of ``train_config(vec="batched")`` (see :class:`BatchedTrainingEnv`)."""
    if not _BATCHED_CLASS:
        _BATCHED_CLASS.append(type("BatchedTrainingVecEnv", (BatchedTrainingEnv, _vec_env_base()), {}))
    return _BATCHED_CLASS[0](config, n_envs, threads)


def _eval_env(config):
    from .parameters import PASSIVE_IMPEDANCE
    ev = config["eval"]
    kwargs = dict(config.get("env_kwargs", {}), episode_seconds=ev["seconds"], reference=ev["reference"],
                  tremor=ev["tremor"])
    if config["front_end"]["task"] == "assist":
        kwargs = dict(PASSIVE_IMPEDANCE, **kwargs)
    return gymnasium.make(config["env_id"], **kwargs)


def tremor_power(angles: npt.ArrayLike, fs: float, tremor: str, skip_s: float = 1.0) -> float:
    """The benchmark's tremor-band power of the angles (:func:`wrist_gym.benchmarks.metrics.band_power` over
    ``tremor_band(tremor)``, after ``skip_s`` or half the episode if it is shorter): training curves and
    ``wrist-gym bench`` measure tremor with the same definition."""
    from .benchmarks.metrics import band_power, tremor_band
    x = np.asarray(angles, float)
    skip = min(int(skip_s * fs), len(x) // 2)
    return band_power(x[skip:], fs, tremor_band(tremor)) if len(x) - skip > 12 else float("nan")


def run_controller(config: Mapping[str, Any],
                   act_factory: Callable[[gymnasium.Env], tuple[Callable[[int], None], Callable[..., np.ndarray]]],
                   seed: int) -> tuple[float, float, bool]:
    """(return, tremor power, ended early) of one evaluation episode; act_factory(env) -> (reset, act)."""
    env = _eval_env(config)
    reset, act = act_factory(env)
    obs, info = env.reset(seed=seed)
    reset(seed)
    total, done, angles, terminated = 0.0, False, [], False
    while not done:
        obs, reward, terminated, truncated, info = env.step(act(obs, controller_info(env, info)))
        total += reward
        angles.append(info["angles"])
        done = terminated or truncated
    fs = 1.0 / env.unwrapped.control_dt
    env.close()
    return total, tremor_power(angles, fs, config["eval"]["tremor"]), bool(terminated or info.get("unstable", False))


def evaluate(config: Mapping[str, Any], predict: Callable[[np.ndarray], np.ndarray] | None,
             seeds: Sequence[int] | None = None) -> dict:
    """Mean return, tremor reduction (dB against no device, same seed) and episodes ended early of the
    policy ``predict(policy_obs) -> action`` on the config's evaluation scenario."""
    seeds = seeds or config["eval"]["seeds"]
    spec = FrontEndSpec.from_json(config["front_end"])
    returns, reductions, early = [], [], 0

    def policy_factory(env):
        front = PolicyFrontEnd(env, spec, config.get("controller_kwargs"))
        state = {"k": 0, "a": np.zeros(2)}

        def reset(seed):
            front.reset(seed)
            state["k"] = 0
            if hasattr(predict, "reset"):          # a recurrent policy: a new episode clears its state
                predict.reset()

        def act(obs, info):
            front.sense(obs, info)
            if state["k"] % spec.action_repeat == 0:
                state["a"] = predict(front.observation(obs))
            state["k"] += 1
            return front.torque(state["a"])
        return reset, act

    for seed in seeds:
        ret, power, ended = run_controller(config, policy_factory, seed)
        _, none_power, _ = run_controller(config, lambda env: (lambda s: None, lambda o, i: np.zeros(2)), seed)
        returns.append(ret)
        reductions.append(10 * math.log10(none_power / power) if power > 0 else float("nan"))
        early += ended
    return {"mean_return": float(np.mean(returns)), "reduction_db": float(np.mean(reductions)),
            "ended_early": int(early), "episodes": len(seeds)}


# --- training ------------------------------------------------------------------------------------------
def _versions():
    from .rl import versions
    return versions()


def plot_curve(curve: Sequence[Mapping[str, float]], path: str | os.PathLike[str], title: str = "") -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    steps = [c["steps"] for c in curve]
    fig, left = plt.subplots(figsize=(6, 3.5))
    left.plot(steps, [c["mean_return"] for c in curve], "o-", color="C0", label="evaluation return")
    left.set_xlabel("training steps (policy decisions)")
    left.set_ylabel("evaluation return", color="C0")
    right = left.twinx()
    right.plot(steps, [c["reduction_db"] for c in curve], "s--", color="C1", label="tremor reduction")
    if curve and "base_reduction_db" in curve[0]:
        right.axhline(curve[0]["base_reduction_db"], color="C1", lw=0.8, ls=":", label="base controller")
    right.set_ylabel("tremor reduction (dB)", color="C1")
    left.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def train_config(name: str | os.PathLike[str], out: str | os.PathLike[str] = "out/train", steps: int | None = None,
                 wall_s: float | None = None, seed: int = 0, resume: bool = False, n_envs: int | None = None,
                 progress_bar: bool = False, vec: str | None = None) -> pathlib.Path:
    """Train a named config (:data:`CONFIGS` or a .json): ``<out>/<name>/`` gets ``checkpoint.zip`` (+ its
    replay buffer, for ``resume``), ``curve.json``, ``curve.png``, and the safe policy ``<name>.pt`` +
    ``<name>.json`` (config, versions, budget, curve, evaluation, model card). Stops at ``steps`` policy steps
    or ``wall_s`` seconds of training, whichever comes first. Returns the .pt path.

    ``vec`` (else the config's ``"vec"``, else ``"batched"``): ``"batched"`` steps the ``n_envs`` envs in one
    :class:`wrist_gym.vector.WristVectorEnv` through :class:`BatchedTrainingEnv`; ``"subproc"`` one process
    per env (SB3 ``SubprocVecEnv``; ``DummyVecEnv`` for one env). Both give the same transitions."""
    import functools
    import time

    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    import torch
    torch.set_num_threads(1)                 # small networks: more threads only contend on a shared machine
    config = get_config(name)
    name = config["name"]
    steps = int(steps or config["steps"])
    wall_s = float(wall_s or config["wall_s"])
    n_envs = int(n_envs or config.get("n_envs", 1))
    vec_mode = vec or config.get("vec", "batched")
    if vec_mode not in VEC_MODES:
        raise ValueError(f"unknown vec {vec_mode!r}; valid: {', '.join(VEC_MODES)}")
    folder = pathlib.Path(out) / name
    folder.mkdir(parents=True, exist_ok=True)
    if config["algo"] == "ars":                         # random search, not stable-baselines3 (wrist_gym.ars)
        if vec_mode != "batched":
            raise ValueError(f"config {name!r} (algo ars) runs its rollouts in one batched env; vec must be batched")
        from .ars import train_ars
        return train_ars(config, folder, steps, wall_s, seed=seed, resume=resume, progress_bar=progress_bar)
    if vec_mode == "batched":
        vec = make_batched_training_env(config, n_envs)
    else:
        factories = [functools.partial(make_training_env, config, seed + i) for i in range(n_envs)]
        vec = SubprocVecEnv(factories) if n_envs > 1 else DummyVecEnv(factories)
    vec.seed(seed)
    hp = dict(config["hyperparameters"])
    net = hp.pop("net_arch")
    policy_kwargs = {"net_arch": net}
    recurrent = config["algo"] == "recurrent-ppo"
    if recurrent:                                       # sb3-contrib (pip install sb3-contrib)
        try:
            from sb3_contrib import RecurrentPPO
        except ImportError as error:
            raise ImportError(f"config {name!r} (algo recurrent-ppo) needs sb3-contrib: "
                              f"pip install \"wrist-gym[rl]\" (or pip install sb3-contrib)") from error
        policy_kwargs["lstm_hidden_size"] = hp.pop("lstm_hidden_size", 64)
    algos = {"sac": SAC, "ppo": PPO, **({"recurrent-ppo": RecurrentPPO} if recurrent else {})}
    if config["algo"] not in algos:
        raise ValueError(f"unknown algo {config['algo']!r} in config {name!r}; valid: sac, ppo, recurrent-ppo, ars")
    algo = algos[config["algo"]]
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
        def __init__(self):
            super().__init__()
            self.next_eval = model.num_timesteps + config["eval_every"]

        def _on_step(self):
            if self.num_timesteps >= self.next_eval:
                self.next_eval += config["eval_every"]
                record()
            return state["wall_before"] + time.perf_counter() - start < wall_s

    if not state["curve"]:
        record()                                         # the untrained policy (residual: ≈ the base controller)
    remaining = max(steps - model.num_timesteps, 0)
    if remaining:
        model.learn(total_timesteps=remaining, callback=Budget(), reset_num_timesteps=False, progress_bar=progress_bar)
    if state["curve"][-1]["steps"] != model.num_timesteps:
        record()
    vec.close()
    final = state["curve"][-1]
    if recurrent:                                       # no safe file for an LSTM: the SB3 zip + the curve
        path = folder / f"{name}.zip"
        model.save(path)
        path.with_suffix(".json").write_text(json.dumps(
            {"name": name, "algo": config["algo"], "training": {"config": config, "seed": seed,
             "steps": int(model.num_timesteps), "wall_s": final["wall_s"]}, "versions": _versions(),
             "curve": state["curve"]}, indent=2, default=_json_default))
        return path
    meta, card = policy_metadata(config, seed=seed, steps=int(model.num_timesteps), wall_s=final["wall_s"],
                                 n_envs=n_envs, vec_mode=vec_mode, budget={"steps": steps, "wall_s": wall_s},
                                 curve=state["curve"], base_eval=base_eval, final=final, net_arch=net)
    return save_policy(model, folder / name, meta, card)


def policy_metadata(config: Mapping[str, Any], *, seed: int, steps: int, wall_s: float, n_envs: int, vec_mode: str,
                    budget: Mapping[str, float], curve: Sequence[Mapping[str, Any]], base_eval: Mapping[str, Any] | None,
                    final: Mapping[str, Any], net_arch: Sequence[int]) -> tuple[dict, dict]:
    """(metadata, model card) of a trained policy's JSON: its config, training budget and curve, versions."""
    name = config["name"]
    meta = {"name": name, "algo": config["algo"], "env_id": config["env_id"], "task": config["front_end"]["task"],
            "front_end": config["front_end"], "env_kwargs": config.get("env_kwargs", {}),
            "controller_kwargs": config.get("controller_kwargs", {}), "net_arch": list(net_arch),
            "training": {"config": config, "seed": seed, "steps": int(steps),
                         "control_steps": int(steps) * config["front_end"]["action_repeat"],
                         "wall_s": wall_s, "n_envs": n_envs, "vec": vec_mode, "budget": dict(budget),
                         "command": f"wrist-gym train --config {name} --seed {seed}"},
            "versions": _versions(), "curve": list(curve)}
    if config["algo"] in ("sac", "ppo"):
        meta["activation"] = "relu" if config["algo"] == "sac" else "tanh"
    card = {"trained_on": f"{config['env_id']} ({config['front_end']['task']}), {config['description']}; "
                          "randomised per episode: " + (f"the {config['ranges']} ranges of wrist_gym.randomization"
                                                      if isinstance(config["ranges"], str)
                                                      else f"the ranges {json.dumps(config['ranges'])}"),
            "evaluation": {"scenario": f"{config['eval']['reference']} + {config['eval']['tremor']}, "
                                       f"{config['eval']['seconds']} s, seeds {config['eval']['seeds']}",
                           **{k: final[k] for k in ("mean_return", "reduction_db", "ended_early")},
                           **({"base_controller_reduction_db": base_eval["reduction_db"]} if base_eval else {})},
            "fails": "not measured outside its training distribution (references hold and quasiperiodic only)"}
    return meta, card
