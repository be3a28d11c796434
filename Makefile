# Two commands do everything on a fresh machine (see README.md):
#   make bench  -- create/update .venv from the lock file, then run the suppress benchmark (1 seed)
#   make test   -- create/update .venv from the lock file, then run the test suite (2 processes; the slow
#                  tests are left to make test-slow, which CI runs too)
# Also: make docs (the docs site, strict), make demo (the ellipsoidal-joint paper's Figs. 6-10), make bench-full (3 seeds),
# make results (rerun the suites behind docs/results/ and the README's headline, then regenerate them).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= out/demo

BENCH_OUT ?= out/bench

.PHONY: venv demo bench bench-full bench-assist results results-pages docs test test-slow clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

venv: $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[all,test,docs]'

demo: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m wrist_gym.demo --out $(OUT)

bench: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/wrist-gym bench --suite suppress --seeds 1 --jobs 2 --out $(BENCH_OUT)

bench-full: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/wrist-gym bench --suite suppress --seeds 3 --jobs 2 --out $(BENCH_OUT)

bench-assist: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/wrist-gym bench --suite default --seeds 3 --jobs 2 --out out/bench-assist

# the tracked results (results/<suite>/) and the pages made from them (docs/results/, the README's headline):
# each suite's bench runs from scratch in out/results/<suite> (stale episodes of an older plant or controller are
# never reused; RESUME=1 keeps that folder, to continue a bench that was stopped), is exported to results/<suite>,
# then every page is regenerated. results-pages: the pages alone, from the tracked results files.
RESULTS_SUITES ?= suppress default assist-realistic
RESULTS_SEEDS ?= 3
RESULTS_JOBS ?= 2
# a suite's own seed count where RESULTS_SEEDS is too slow (RESULTS_SEEDS_<suite> ?= N). On 2 shared cores,
# suppress with 3 seeds takes about 25 min; default (MPC on TAWE) about 12 min a seed, so 2 seeds here
RESULTS_SEEDS_default ?= 2
RESULTS_SEEDS_assist-realistic ?= 2

define bench_results
	[ -n "$(RESUME)" ] || rm -rf out/results/$(1)
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/wrist-gym bench --suite $(1) --seeds $(or $(RESULTS_SEEDS_$(1)),$(RESULTS_SEEDS)) \
	  --jobs $(RESULTS_JOBS) --out out/results/$(1)
	$(BIN)/wrist-gym report out/results/$(1) --export results/$(1)

endef

results: venv
	$(foreach suite,$(RESULTS_SUITES),$(call bench_results,$(suite)))
	$(MAKE) results-pages

results-pages: venv
	$(BIN)/wrist-gym report results --docs docs/results --readme README.md
	$(BIN)/python -m studies.policy_cards

# the docs site (docs/, mkdocs.yml), strict: a warning fails the build (a test of make test builds it too)
docs: venv
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet -d out/site

# pytest's console script, not `python -m pytest`: the repository root stays off sys.path, so the tests import
# the installed names (wrist_gym.controllers, wrist_gym.benchmarks), never the source folders
test: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/pytest -q -n 2 -m "not slow"

test-slow: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/pytest -q -m slow

clean:
	rm -rf $(VENV) out build site *.egg-info
