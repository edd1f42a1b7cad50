# The two commands the README shows (plus the core-only check CI runs). Each creates its venv on a
# fresh clone.
PYTHON    ?= python3
VENV      := .venv
BIN       := $(VENV)/bin
CORE_VENV := .venv-core
EXTRA_MODULES := mujoco gymnasium mcap rosbags ray imageio
export MUJOCO_GL ?= egl

.PHONY: demo test test-core

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

demo: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[sim,io,ray]"
	$(BIN)/thomas demo --out runs/demo

test: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[all]"
	$(BIN)/python -m pytest -q -m "not slow"

# The README's core-only promise: a fresh venv with `pip install .[test]` only (no sim, io, ray
# extras); the suite must collect and pass there, the extras' tests skipping.
test-core:
	rm -rf $(CORE_VENV)
	$(PYTHON) -m venv $(CORE_VENV)
	$(CORE_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(CORE_VENV)/bin/python -m pip install --quiet ".[test]"
	$(CORE_VENV)/bin/python -c "import importlib.util as u, sys; found = [m for m in '$(EXTRA_MODULES)'.split() if u.find_spec(m)]; sys.exit(f'not a core-only venv: {found}' if found else 0)"
	$(CORE_VENV)/bin/python -m pytest -q -m "not slow" -p no:cacheprovider
