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
	$(PIP) install --quiet -c $(CONSTRAINTS) -e '.[test,dev,crosscheck,dask]'
	touch $@

demo: $(VENV)/.stamp-base
	$(BIN)/goalbayes demo

test: $(VENV)/.stamp-dev
	$(BIN)/python -m pytest -q

test-slow: $(VENV)/.stamp-dev
	$(BIN)/python -m pytest -q -m slow

bench: $(VENV)/.stamp-dev
	$(BIN)/python -m benchmarks

lint: $(VENV)/.stamp-dev
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(VENV)/.stamp-dev
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

clean:
	rm -rf $(VENV) build *.egg-info runs .pytest_cache
