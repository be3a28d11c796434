# Two commands do everything on a fresh machine (see README.md):
#   make demo   -- create/update .venv from the lock file, then run the demo
#   make test   -- create/update .venv from the lock file, then run the test suite
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= out/demo

.PHONY: venv demo test clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

venv: $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[test,daqp]'

demo: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m wrist_gym.demo --out $(OUT)

test: venv
	MUJOCO_GL=$${MUJOCO_GL:-egl} $(BIN)/python -m pytest -q

clean:
	rm -rf $(VENV) out build *.egg-info
