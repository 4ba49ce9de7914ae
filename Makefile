# goalbayes: every target sets up .venv itself (idempotent: a second call reinstalls nothing).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PIP    := $(BIN)/python -m pip
CONSTRAINTS := constraints.txt

.PHONY: demo test test-slow bench lint format clean reproduce recognition completion irl

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

# Runtime install (what `make demo` needs).
$(VENV)/.stamp-base: pyproject.toml $(CONSTRAINTS) | $(BIN)/python
	$(PIP) install --quiet -c $(CONSTRAINTS) -e .
	touch $@

# Runtime + tests + lint + cross-checks + dask.
$(VENV)/.stamp-dev: $(VENV)/.stamp-base
	$(PIP) install --quiet -c $(CONSTRAINTS) -e '.[test,dev,crosscheck,dask,peers]'
	touch $@

demo: $(VENV)/.stamp-base
	$(BIN)/goalbayes demo

# Both cores (pytest-xdist); the smoke runs share one worker (tests/conftest.py).
PYTEST_PARALLEL := -n auto --dist loadgroup

test: $(VENV)/.stamp-dev
	$(BIN)/python -m pytest -q $(PYTEST_PARALLEL)

test-slow: $(VENV)/.stamp-dev
	$(BIN)/python -m pytest -q -m slow $(PYTEST_PARALLEL)

bench: $(VENV)/.stamp-dev
	$(BIN)/python -m benchmarks

lint: $(VENV)/.stamp-dev
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(VENV)/.stamp-dev
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

# Full paper runs (minutes each); results in runs/NAME/.
completion: $(VENV)/.stamp-base
	$(BIN)/goalbayes run fig10_completion --out runs/fig10_completion
	$(BIN)/goalbayes run fig11_hypothetical_bounds --out runs/fig11_hypothetical_bounds
	$(BIN)/goalbayes run fig12_single_shot --out runs/fig12_single_shot
	$(BIN)/goalbayes run completion_ablations --out runs/completion_ablations

recognition: $(VENV)/.stamp-base
	$(BIN)/goalbayes run fig06_recognition --out runs/fig06_recognition

irl: $(VENV)/.stamp-base
	$(BIN)/goalbayes run fig13_irl --out runs/fig13_irl

reproduce: $(VENV)/.stamp-base
	$(BIN)/goalbayes reproduce --out runs/reproduce

clean:
	rm -rf $(VENV) build *.egg-info runs .pytest_cache
