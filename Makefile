# Two commands do all the set-up on a fresh machine:
#   make demo   the main job (see README)
#   make test   the test suite
# Both create .venv, install torch's CPU build first (torch==2.13.0; a bare "torch"
# would pull a CUDA build of several GB), then the package with its extras.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
export MUJOCO_GL ?= egl

.PHONY: setup demo showcase test docs-check lint bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -e ".[test,examples,zoo,ray]"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(PY) examples/compose_point_mass.py

showcase: $(STAMP)
	$(PY) examples/showcase.py --out docs/showcase

test: lint
	$(PY) -m pytest -q -p no:cacheprovider -n auto --durations=20 -m "not docs"

docs-check: $(STAMP)
	$(PY) -m pytest -q -p no:cacheprovider -m docs

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .
	$(PY) -m mypy mompo_sb3 envs teachers

bench: $(STAMP)
	$(PY) benchmarks/env_throughput.py
	$(PY) benchmarks/update_speed.py
	$(PY) benchmarks/training_loop.py

clean:
	rm -rf $(VENV) build *.egg-info
