"""The tables that rank controllers make only claims the results bear out: paired differences with their
intervals, a best mark only where the interval excludes 0, the suite score within the caps, every method's
budget read from its card, sample sds. No bench runs here."""
from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest

from wrist_gym.benchmarks import metrics, report, tuning

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_the_paired_difference_of_a_hand_computed_example():
    """d = a − b on the shared keys = (1, 2, 4): mean 7/3, sample sd √(7/3), t(0.975, 2) = 4.302653, so the
    half-width is 4.302653 · √(7/3) / √3 = 3.794607; the unpaired key is left out; three positive differences
    of distinct sizes: the exact two-sided signed-rank p is 2 / 2³ = 0.25."""
    a = {("hold", 0): 3.0, ("hold", 1): 7.0, ("reach", 0): 5.0, ("reach", 1): 100.0}
    b = {("hold", 0): 2.0, ("hold", 1): 5.0, ("reach", 0): 1.0, ("eq33", 0): -50.0, ("reach", 1): None}
    diff = metrics.paired_difference(a, b)
    assert diff.n == 3
    assert diff.mean == pytest.approx(7 / 3)
    assert diff.low == pytest.approx(7 / 3 - 3.794583, abs=1e-5)
    assert diff.high == pytest.approx(7 / 3 + 3.794583, abs=1e-5)
    # the population sd (ddof = 0) would give a half-width of 3.098264: the interval is the sample sd's
    assert diff.high - diff.mean != pytest.approx(3.098264, abs=1e-3)
    assert diff.p_value == pytest.approx(0.25)
    assert not diff.excludes_zero and diff.interval() == "+2.3 [-1.5, 6.1]"
    # a consistent difference excludes 0; b − a is its mirror
    clear = metrics.paired_difference({k: 2.0 + 0.1 * i for i, k in enumerate("wxyz")}, dict.fromkeys("wxyz", 0.0))
    assert clear.excludes_zero and clear.low > 0
    mirror = metrics.paired_difference(dict.fromkeys("wxyz", 0.0), {k: 2.0 + 0.1 * i for i, k in enumerate("wxyz")})
    assert mirror.excludes_zero and mirror.high < 0 and mirror.mean == pytest.approx(-clear.mean)
    # every difference 0: no interval beyond 0, p = 1
    same = metrics.paired_difference({1: 1.0, 2: 2.0}, {1: 1.0, 2: 2.0})
    assert (same.low, same.high, same.p_value, same.excludes_zero) == (0.0, 0.0, 1.0, False)


def test_fewer_than_two_pairs_is_n_a():
    one = metrics.paired_difference({1: 3.0, 2: 1.0}, {1: 1.0, 3: 0.0})
    assert (one.n, one.mean, one.low, one.high, one.p_value) == (1, 2.0, None, None, None)
    assert one.interval() == "n/a" and not one.excludes_zero
    none = metrics.paired_difference({1: 3.0}, {2: 1.0})
    assert none.n == 0 and math.isnan(none.mean) and none.interval() == "n/a"
    row = report.rank({"a": {1: 3.0, 2: 1.0}, "b": {1: 1.0, 3: 0.0}})[0]
    assert not row["best"] and report.versus(row) == "n/a (1 pair with `b`)"


def test_a_tie_is_not_marked_best():
    """a leads b on the mean, but the paired interval holds 0: no best mark, 'tied with b' and the interval; c,
    clearly behind a, is a plain difference; a clear lead is the best."""
    a = {1: 10.0, 2: 4.0, 3: 9.0}
    b = {1: 8.0, 2: 6.0, 3: 7.5}
    c = {1: 3.0, 2: -3.5, 3: 1.8}
    rows = report.rank({"c": c, "b": b, "a": a})
    assert [r["name"] for r in rows] == ["a", "b", "c"]
    top, second, third = rows
    assert top["against"] == "b" and not top["difference"].excludes_zero and not top["best"]
    assert report.versus(top).startswith("tied with `b` (+0.5 [")
    assert second["against"] == "a" and report.versus(second).startswith("tied with `a` (-0.5 [")
    assert third["against"] == "a" and third["difference"].excludes_zero
    assert not report.versus(third).startswith(("tied", "**"))
    clear = report.rank({"a": a, "c": c})
    assert clear[0]["best"] and report.versus(clear[0]).startswith("**best**: +7.2 [") \
        and report.versus(clear[0]).endswith("over `c`")


def _records(values, suite="suppress-smoke", version=1, task="suppress", **extra):
    """Synthetic records: values = {controller: {(scenario, seed): reduction dB}}; the no-device reference at 1e-6."""
    out = []
    for name, episodes in values.items():
        for (scenario, seed), db in episodes.items():
            power = 1e-6 if name == "no-device" else 1e-6 * 10 ** (-db / 10)
            record = {"suite": suite, "suite_version": version, "suite_hash": "h", "scenario": scenario,
                      "scenario_index": int(scenario[-1]), "env_id": "WristGym/WristSuppress-v1", "task": task,
                      "reference": "hold", "tremor": "narrowband-parkinsonian", "controller": name, "seed": seed,
                      "terminated": False, "unstable": False, "tremor_band_power": power,
                      "distortion_rmse_deg": 0.5, "resistance_nm": 0.1, "tracking_rmse_deg": 0.5}
            record.update(extra.get(name, {}).get((scenario, seed), {}))
            out.append(record)
    return out


def test_the_suite_score_counts_a_reduction_only_within_the_caps():
    assert tuning.Caps is metrics.Caps and (metrics.SUITE_CAPS.distortion_deg, metrics.SUITE_CAPS.resistance_nm) \
        == (3.0, 0.4)
    cap = metrics.capped_reduction_db
    assert cap(10.0, 2.9, 0.39, False) == 10.0
    assert cap(10.0, 3.1, 0.1, False) == 0.0 and cap(10.0, 1.0, 0.41, False) == 0.0
    assert cap(-4.0, 9.0, 0.1, False) == -4.0                 # over a cap, a loss is kept
    assert cap(10.0, 1.0, 0.1, True) == 0.0 and cap(None, 1.0, 0.1, False) == 0.0
    keys = [("S:0", 0), ("S:0", 1), ("S:1", 0), ("S:1", 1)]
    base = dict.fromkeys(keys, 0.0)
    # "loud" buys 20 dB on scenario 1 with 5° of distortion: no credit there; "quiet" keeps within the caps
    records = _records({"no-device": base, "loud": dict(zip(keys, (6.0, 6.0, 20.0, 20.0))),
                        "quiet": dict(zip(keys, (7.0, 7.2, 8.0, 8.1)))},
                       loud={k: {"distortion_rmse_deg": 5.0} for k in keys[2:]})
    scores = report.suite_score(records)
    assert scores["loud"]["score_db"] == pytest.approx(3.0)
    assert scores["quiet"]["score_db"] == pytest.approx(np.mean([7.0, 7.2, 8.0, 8.1]))
    assert scores["quiet"]["scenarios"] == 2 and set(scores) == {"loud", "quiet"}


def test_the_budget_column_reads_each_method_s_card(monkeypatch):
    card = json.loads((ROOT / "controllers/tuned/damping@WristGym_WristSuppress-v1.json").read_text())
    assert report.budget("damping", "WristGym/WristSuppress-v1") == (card["budget_steps"], "tuned")
    # a controller on an env without its card runs untuned there (pd has cards in the assist task only)
    assert report.budget("pd", "WristGym/WristSuppress-v1") == (None, "untuned")
    assert report.budget("pd", "WristGym/Wrist-v2")[1] == "tuned"
    # a learned policy: its card's training env steps (policy steps × action repeat), the tuned controllers' budget
    policy = json.loads((ROOT / "wrist_gym/policies/sac_WristSuppress-v1.json").read_text())
    assert policy["training"]["steps"] * policy["front_end"]["action_repeat"] == policy["training"]["control_steps"]
    assert report.budget("sac", "WristGym/WristSuppress-v1") == (card["budget_steps"], "trained")
    assert report.budget("sac", "WristGym/Wrist-v2") == (None, "no card")       # no SAC policy for assist ships
    assert report.budget("policy:mine", "WristGym/WristSuppress-v0") == (None, "no card")
    # the headline's column is what the card says: a card of another budget shows that budget
    keys = [("S:0", 0), ("S:0", 1)]
    records = _records({"no-device": dict.fromkeys(keys, 0.0), "damping": dict(zip(keys, (5.0, 6.0))),
                        "wflc": dict(zip(keys, (1.0, 1.5)))})
    settings = {"suite": "suppress-smoke", "version": 1, "hash": "h", "package_version": "0", "seeds": [0, 1],
                "scenarios": [{"env_id": "WristGym/WristSuppress-v1", "reference": "hold",
                               "tremor": "narrowband-parkinsonian", "device": "realistic", "plant_model": "nominal"}]}
    monkeypatch.setattr(report, "read_card", lambda name, env, tunable: {"budget_steps": 12_345} if name == "wflc"
                        else None)
    lines = report.headline_markdown(settings, records).splitlines()
    assert lines[0].startswith("| controller | budget (env steps) | suite score (dB) | paired difference")
    assert lines[2].startswith("| **`damping`** | untuned | 5.5 | **best**: +4.2 [")
    assert lines[3].startswith("| `wflc` | 12,345 (tuned) | 1.2 | -4.2 [")


def test_reported_sds_are_sample_sds():
    values = [1.0, 2.0, 3.0, 4.0, None]
    assert metrics.sample_sd(values) == pytest.approx(np.std([1, 2, 3, 4], ddof=1)) == pytest.approx(1.290994)
    assert math.isnan(metrics.sample_sd([1.0]))
    mean, half = metrics.t_interval(values)
    assert (mean, half) == (pytest.approx(2.5), pytest.approx(3.182446 * 1.290994 / 2))
    assert report.ci95(values) == metrics.t_interval(values)
    assert report._fmt([1.0, 2.0, 3.0, 4.0], 2) == "2.50 ± 1.29"      # the population sd would be 1.12


def test_the_tracked_headline_marks_a_best_only_where_its_interval_excludes_zero():
    """The README's generated headline, recomputed from the tracked results: ranked by the suite score, the first
    row bold exactly where its paired interval against the runner-up excludes 0."""
    settings, records = report.load_results(ROOT / "results" / "suppress")
    scores = report.suite_score(records)
    order = sorted(scores, key=lambda n: -scores[n]["score_db"])
    block = (ROOT / "README.md").read_text().split(report.README_BEGIN)[1].split(report.README_END)[0]
    rows = [line for line in block.splitlines() if line.startswith("| `") or line.startswith("| **")]
    assert [line.split(" | ")[0].strip("|* `") for line in rows] == order
    lead = metrics.paired_difference(scores[order[0]]["episodes"], scores[order[1]]["episodes"])
    assert rows[0].startswith("| **`") == lead.excludes_zero
    assert ("**best**" in rows[0]) == lead.excludes_zero
    assert all("**" not in row for row in rows[1:])
    assert all("budget (env steps)" in line for line in block.splitlines() if line.startswith("| controller |"))


def test_the_headline_suites_run_the_current_ids():
    """wrist_gym.CURRENT_IDS is the one list of current versions: the headline suites' envs are exactly those."""
    import wrist_gym
    from wrist_gym.benchmarks.suites import get_suite
    envs = {s.env_id for name in ("suppress", "default") for s in get_suite(name).scenarios}
    assert envs == set(wrist_gym.CURRENT_IDS)
