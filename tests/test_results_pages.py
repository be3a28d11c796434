"""The docs' result pages and the README's headline are generated from the tracked results files (results/),
never typed by hand: regenerated here, they equal the tracked ones byte for byte. No bench runs here."""
from __future__ import annotations

import json
import pathlib
import re
import shutil

import numpy as np
import pytest

from wrist_gym.benchmarks import report, suites

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
DOCS = "docs/results"


def _pinned(package):
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.lower().startswith(f"{package}=="):
            return line.split("==", 1)[1].strip()
    return None


@pytest.fixture(scope="module")
def pages():
    return report.result_pages(["results"], docs=DOCS, readme="README.md", root=ROOT)


def _folders():
    return report.results_folders([RESULTS])


def test_the_tracked_pages_are_what_the_tracked_results_give(pages, tmp_path):
    """Every generated file, written into a temporary folder, equals the tracked one; the docs' results folder
    holds no generated page or figure that the results no longer give (a suite removed, a figure renamed)."""
    import matplotlib
    assert {f"{DOCS}/index.md", "README.md"} <= set(pages)
    assert {"suppress", "default"} <= {json.loads((f / "suite.json").read_text())["suite"] for f in _folders()}
    report.write_pages(pages, tmp_path)
    # the figures' bytes depend on matplotlib's layout: compared where it is the pinned version (what CI runs)
    compare_figures = matplotlib.__version__ == _pinned("matplotlib")
    differ = []
    for name in sorted(pages):
        if name.endswith(".svg") and not compare_figures:
            continue
        if (tmp_path / name).read_bytes() != (ROOT / name).read_bytes():
            differ.append(name)
    assert not differ, f"out of date (regenerate: make results-pages): {differ}"
    generated = {p.relative_to(ROOT).as_posix() for p in (ROOT / DOCS).rglob("*")
                 if p.suffix == ".svg" or (p.suffix == ".md" and p.read_text().startswith(report.GENERATED))}
    assert generated == {n for n in pages if n.startswith(DOCS + "/")}


def test_the_figures_carry_no_date(pages):
    """Byte-identical output (the test above compares what another process wrote): no date in any figure."""
    for name, data in pages.items():
        if name.endswith(".svg"):
            assert b"<dc:date>" not in data and b"wrist-gym" in data


def test_each_page_states_its_provenance(pages):
    for folder in _folders():
        settings, records = report.load_results(folder)
        page = pages[f"{DOCS}/{settings['suite']}.md"].decode()
        for text in (settings["command"], f"`{settings['suite']}` v{settings['version']}", settings["hash"],
                     f"wrist-gym {settings['package_version']}", report.conditions(settings)):
            assert text in page, text
        seeds = sorted({r["seed"] for r in records})
        assert settings["seeds"] == seeds and f"({', '.join(map(str, seeds))})" in page
        # the command reproduces what ran: the suite, the seeds and every controller
        ran = {r["controller"] for r in records} - {"no-device", "intent"}
        words = settings["command"].split()
        assert words[words.index("--suite") + 1] == settings["suite"]
        assert int(words[words.index("--seeds") + 1]) == len(seeds)
        assert ran <= set(words)


def test_the_conditions_come_from_the_scenarios_settings():
    """The realism in a caption is the scenarios' device and plant_model, not a word attached to an env's name:
    the same env under other settings is described by those settings."""
    folder = next(f for f in _folders() if json.loads((f / "suite.json").read_text())["suite"] == "suppress")
    settings, _ = report.load_results(folder)
    assert {s["device"] for s in settings["scenarios"]} == {"realistic"}
    assert '`device = "realistic"`' in report.conditions(settings)
    assert '`plant_model = "nominal"`' in report.conditions(settings)
    ideal = json.loads(json.dumps(settings))
    for s in ideal["scenarios"]:
        s.update(device="ideal", plant_model="true", device_kwargs={})
    words = report.conditions(ideal)
    assert '`device = "ideal"`' in words and '`plant_model = "true"`' in words and "realistic" not in words
    # a mix says which env ran which
    mixed = json.loads(json.dumps(settings))
    for s in mixed["scenarios"]:
        if "TAWE" in s["env_id"]:
            s.update(device="ideal", device_kwargs={})
    words = report.conditions(mixed)
    assert words.startswith("bare wrist: realistic device") and "TAWE exoskeleton: ideal device" in words
    # an option on top of the preset is named
    tuned = json.loads(json.dumps(settings))
    tuned["scenarios"][0]["device_kwargs"]["cuff"] = {"stiffness": 40.0}
    assert "cuff.stiffness = 40.0" in report.conditions(tuned)


def test_the_bare_wrist_is_not_called_an_ideal_actuator():
    record = {"scenario": "WristSuppress-v0:hold+narrowband-parkinsonian", "reference": "hold",
              "tremor": "narrowband-parkinsonian"}
    assert report.describe(record) == "bare wrist: holding still, narrow-band Parkinsonian tremor"
    assert report.hardware("WristGym/TAWESuppress-v0") == report.hardware("TAWE-v1") == "TAWE exoskeleton"
    assert report.hardware("WristGym/Wrist-v1") == "bare wrist"


def _cells(page, section):
    """The reduction table's rows of a page: {(device, motion, tremor): {controller: cell}}."""
    body = page.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in body.splitlines() if line.startswith("|")]
    head = [c.strip().strip("`") for c in lines[0].strip("|").split("|")]
    rows = {}
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[tuple(cells[:3])] = dict(zip(head[3:], cells[3:]))
    return head[3:], rows


def test_the_tables_show_every_controller_with_the_sample_sd(pages):
    """Every controller that ran has a column of the reduction table and rows in the metrics table; each cell is
    the mean ± sample sd (ddof = 1) of that scenario's seeds, recomputed here from the records."""
    for folder in _folders():
        settings, records = report.load_results(folder)
        page = pages[f"{DOCS}/{settings['suite']}.md"].decode()
        task = settings["task"]
        baseline = "no-device" if task == "suppress" else "none"
        ran = [n for n in report.controller_order(r["controller"] for r in records) if n not in ("intent", baseline)]
        names, rows = _cells(page, "Tremor-power reduction")
        assert names == ran
        metrics = page.split("## Every metric", 1)[1]
        for name in ran + [baseline]:
            assert f"| {name} |" in metrics, name
        scored = report.with_reduction(records)
        checked = 0
        for scenario in dict.fromkeys(r["scenario"] for r in scored):
            mine = [r for r in scored if r["scenario"] == scenario]
            if mine[0]["tremor"] == "none":
                continue
            key = (report.hardware(scenario.split(":")[0]), report.REFERENCE_WORDS.get(mine[0]["reference"]),
                   report.TREMOR_WORDS.get(mine[0]["tremor"]))
            for name in ran:
                values = [r["reduction_db"] for r in mine if r["controller"] == name and r["reduction_db"] is not None]
                if len(values) < 2:
                    continue
                expected = f"{np.mean(values):.1f} ± {np.std(values, ddof=1):.1f}"
                assert rows[key][name].startswith(expected), (scenario, name, rows[key][name], expected)
                checked += 1
        if len({r["seed"] for r in records}) >= 2:        # one seed: no sd to check (the page says n/a)
            assert checked >= 10, (folder, checked)


def test_the_readme_holds_the_generated_headline(pages):
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 200
    block = text.split(report.README_BEGIN, 1)[1].split(report.README_END, 1)[0]
    assert "| controller |" in block and "docs/results/figures/suppress_headline.svg" in block
    assert report.REGENERATE in block
    assert (ROOT / "docs/results/figures/suppress_headline.svg").is_file()
    with pytest.raises(ValueError, match="readme: NOTES.md must hold one <!-- results:begin --> line"):
        report._splice("no markers\n", "", "NOTES.md")


def test_no_result_table_is_typed_by_hand_in_the_docs():
    """A table of dB or RMSE numbers in README.md or docs/*.md is either a generated page or the README's
    generated block."""
    number = re.compile(r"^\|.*\b(dB|RMSE)\b.*\|", re.I)
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text()
        if "<!-- generated by wrist-gym validate" in text:      # the validation page: generated as well
            continue
        if path.name == "README.md":
            text = text.split(report.README_BEGIN)[0] + text.split(report.README_END)[1]
        lines = text.splitlines()
        for i, line in enumerate(lines):
            if number.match(line) and i + 2 < len(lines):
                row = lines[i + 2]
                assert not re.search(r"\|\s*[-−+]?\d+\.\d", row), f"{path.name}: a hand-typed result table: {line}"


def test_export_writes_a_results_folder_that_the_pages_read(tmp_path):
    """A bench folder's records become a results folder: in the suite's order, with the suite file, its
    settings read from the suite itself; a suite file of another content is refused."""
    suite = suites.get_suite("suppress-smoke")
    template = json.loads((next(f for f in _folders()) / "results.jsonl").read_text().splitlines()[0])
    bench = tmp_path / "bench"
    bench.mkdir()
    scenario = suite.scenarios[0]
    lines = []
    for controller in ("bmflc", "none", "no-device", "intent", "damping"):      # not in the suite's order
        for seed in (1, 0):
            record = dict(template, suite=suite.name, suite_version=suite.version, suite_hash=suite.content_hash,
                          scenario=scenario.name, scenario_index=0, scenario_group=scenario.name,
                          env_id=scenario.env_id, tremor=scenario.tremor, reference=scenario.reference,
                          task=suite.task, controller=controller, seed=seed,
                          tremor_band_power=1e-6 if controller == "no-device" else 1e-7 * (1 + seed))
            record["key"] = f"{suite.name}@v{suite.version}|{scenario.name}|{controller}|{seed}"
            lines.append(json.dumps(record) + "\n")
    (bench / "results.jsonl").write_text("".join(lines))
    dest = report.export_results(bench, tmp_path / "results" / "suppress-smoke")
    records = [json.loads(line) for line in (dest / "results.jsonl").read_text().splitlines()]
    assert [(r["controller"], r["seed"]) for r in records][:4] == [("no-device", 0), ("no-device", 1),
                                                                  ("intent", 0), ("intent", 1)]
    assert (dest / "suite.toml").read_text() == suites.shipped_suite_path("suppress-smoke").read_text()
    settings, loaded = report.load_results(dest)
    assert (settings["suite"], settings["hash"], settings["seeds"]) == (suite.name, suite.content_hash, [0, 1])
    assert [s["device"] for s in settings["scenarios"]] == [s.device for s in suite.scenarios]
    assert settings["command"].startswith("wrist-gym bench --suite suppress-smoke --seeds 2 --controllers none damping "
                                          "bmflc ")
    (tmp_path / "README.md").write_text(f"# x\n{report.README_BEGIN}\nold\n{report.README_END}\nafter\n")
    pages = report.result_pages(["results"], docs="site/results", readme="README.md", root=tmp_path)
    assert "\nold\n" not in pages["README.md"].decode() and pages["README.md"].decode().endswith("after\n")
    # bmflc: 10 dB (seed 0) and 10·log10(5) dB (seed 1): mean 8.5, sample sd 2.1 (the population sd would be 1.5);
    # none and damping reduce exactly as much on every seed: a three-way tie, no best mark
    rows = {line.split(" | ")[0].strip("|* `"): [c.strip() for c in line.strip("|").split(" | ")]
            for line in pages["README.md"].decode().splitlines() if line.startswith("| `") or line.startswith("| **")}
    card = json.loads((ROOT / "controllers" / "tuned" / f"bmflc@{scenario.env_id.replace('/', '_')}.json").read_text())
    assert rows["bmflc"][1:5] == [f"{card['budget_steps']:,} (tuned)", "8.5", "tied with `none` (+0.0 [0.0, 0.0], "
                                  "p = 1.000)", "8.5 [8.5, 8.5]"], rows["bmflc"]
    assert "**" not in pages["README.md"].decode().split(report.README_END)[0].split("\n\n*")[0]
    page = pages["site/results/suppress-smoke.md"].decode()
    assert "| bare wrist | holding still | narrow-band Parkinsonian tremor | " in page
    assert _cells(page, "Tremor-power reduction")[1][("bare wrist", "holding still",
                                                      "narrow-band Parkinsonian tremor")]["bmflc"] == "8.5 ± 2.1"
    # the suite file changed since the bench: refused, naming both hashes
    other = tmp_path / "other.toml"
    other.write_text(suites.shipped_suite_path("suppress-smoke").read_text().replace("episode_seconds = 2.0",
                                                                                     "episode_seconds = 3.0"))
    with pytest.raises(ValueError, match=f"but the records in .* ran suppress-smoke v{suite.version} with hash "
                                         f"{suite.content_hash}"):
        report.export_results(bench, tmp_path / "again", suite=other)
    shutil.rmtree(bench)
    with pytest.raises(ValueError, match="out: .* has no results.jsonl"):
        report.export_results(bench, tmp_path / "again")


def test_the_learned_policies_cards_say_what_the_tracked_results_measured():
    """Each shipped policy of the current ids carries its benchmark and where it fails, as
    ``python -m studies.policy_cards`` derives them from the tracked results (never typed into a card)."""
    import subprocess
    import sys
    result = subprocess.run([sys.executable, "-m", "studies.policy_cards", "--check"], cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "ars_WristSuppress-v1:" in result.stdout and "sac_TAWESuppress-v1:" in result.stdout


def test_the_performance_page_covers_every_current_id_and_controller():
    """docs/performance.md is generated by ``studies.env_speed --docs`` and is not stale: its one-env table has
    every current id, and its controller table a row for every controller of each id's task (the MPCs on both
    QP backends; the learned policies shipped for the id)."""
    import gymnasium

    import wrist_gym
    from wrist_gym import controllers
    text = (ROOT / "docs" / "performance.md").read_text()
    assert text.startswith("# Performance\n\nGenerated by `python -m studies.env_speed --docs docs/performance.md")
    one_env = text.split("## One env")[1].split("\n## ")[0]
    for env_id in wrist_gym.CURRENT_IDS:
        assert f"| `{env_id}` |" in one_env, env_id
    table = text.split("## Controllers on one core")[1].split("\n## ")[0]
    rows = {tuple(cell.strip(" `") for cell in line.split("|")[1:3]) for line in table.splitlines()
            if line.startswith("| `")}
    for env_id in wrist_gym.CURRENT_IDS:
        task = gymnasium.make(env_id).unwrapped.task.name
        short = env_id.split("/")[1]
        expected = {n for n in controllers.all_names() if task in controllers.controller_tasks(n)}
        expected -= {"sac", "ppo"} if task == "assist" else {"ppo"}          # no such policy shipped for the id
        expected |= {f"{n}[osqp]" for n in ("mpc", "mpc-bmflc") if n in expected}
        assert {c for i, c in rows if i == short} == expected, short
