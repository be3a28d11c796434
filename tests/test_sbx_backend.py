"""The optional sbx backend of SAC (``backend = "sbx"``, the ``sbx`` extra): its checks without sbx, and where
sbx-rl is installed a run whose safe policy acts as the sbx model does."""
import importlib.util

import numpy as np
import pytest

from wrist_gym.rl.configs import get_config
from wrist_gym.rl.train import train

HAS_SBX = importlib.util.find_spec("sbx") is not None


def _smoke(**changes):
    config = get_config("smoke")
    config.update(changes)
    return config


def test_an_unknown_backend_or_sbx_with_another_algo_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown backend"):
        train(_smoke(backend="jax"), out=tmp_path, steps=10)
    ppo = get_config("suppress-recurrent-ppo")
    ppo.update(backend="sbx", algo="ppo")
    ppo["hyperparameters"].pop("lstm_hidden_size")
    with pytest.raises(ValueError, match="sac only"):
        train(ppo, out=tmp_path, steps=10)
    ars = get_config("suppress-residual-ars")
    ars["backend"] = "sbx"
    with pytest.raises(ValueError, match="backend"):
        train(ars, out=tmp_path, steps=10)


@pytest.mark.skipif(HAS_SBX, reason="sbx-rl is installed")
def test_the_sbx_backend_without_sbx_names_the_extra(tmp_path):
    with pytest.raises(ImportError, match=r"wrist-gym\[sbx\]"):
        train(_smoke(backend="sbx"), out=tmp_path, steps=10)


@pytest.mark.skipif(not HAS_SBX, reason="needs sbx-rl (the sbx extra)")
def test_an_sbx_sac_run_saves_a_safe_policy_that_acts_as_the_sbx_model(tmp_path):
    import json

    import sbx

    from wrist_gym.rl.policy_file import load_policy
    path = train(_smoke(backend="sbx"), out=tmp_path, steps=80)
    meta = json.loads(path.with_suffix(".json").read_text())
    assert meta["algo"] == "sac" and meta["training"]["config"]["backend"] == "sbx"
    policy = load_policy(path)
    model = sbx.SAC.load(path.parent / "checkpoint.zip", device="cpu")
    x = np.random.default_rng(0).standard_normal((16, policy.actor.input_size)).astype(np.float32)
    expected = model.predict(x, deterministic=True)[0]
    np.testing.assert_allclose(np.array([policy.actor(v) for v in x]), expected, atol=1e-5)
    resumed = train(_smoke(backend="sbx"), out=tmp_path, steps=120, resume=True)
    assert json.loads(resumed.with_suffix(".json").read_text())["training"]["steps"] >= 120
