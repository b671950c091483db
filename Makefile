# Two entry points (see README): `make walk` runs the main job, `make test` the whole suite.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed

.PHONY: install walk stand test lint bench clean

$(STAMP): setup.cfg pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,bench,lint]'
	touch $(STAMP)

install: $(STAMP)

walk: $(STAMP)
	$(BIN)/conductor run configs/mini_hubo_mujoco.yaml scripts/walk.py --out runs/walk

stand: $(STAMP)
	$(BIN)/conductor run configs/mini_hubo_mujoco.yaml scripts/stand.py --out runs/stand

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python bench/loop.py

clean:
	rm -rf $(VENV) runs .pytest_cache
