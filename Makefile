# Every target installs what is missing first, so a fresh clone needs only `make run` or `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint typecheck unit install system-deps clean

install: $(STAMP)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/carga warmup
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/carga serve

# ruff, and the layer rule (core <- server <- web; only server/app.py imports web) by import-linter
lint: $(STAMP)
	$(BIN)/ruff check core server web tests bench scripts
	$(BIN)/ruff format --check core server web tests bench scripts
	$(BIN)/lint-imports --no-cache

typecheck: $(STAMP)
	$(BIN)/mypy

system-deps:
	tools/install-system-deps

# system-deps installs Chromium, so the browser test must run, never skip
unit: $(STAMP) system-deps
	CARGA_REQUIRE_BROWSER=1 $(BIN)/pytest

test: lint typecheck unit

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
