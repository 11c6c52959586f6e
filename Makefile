# The README's two commands: `make demo` (the main job) and `make test`. Both create .venv by themselves.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test test-experiments lint bench compare clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/sqkf demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n 2 --durations=15 -q

test-experiments: $(STAMP)
	$(BIN)/python -m pytest -m experiment -s -q

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/sqkf bench all

compare: $(STAMP)
	$(BIN)/sqkf compare --rounds 10000 --seeds 10 --out runs/compare

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
