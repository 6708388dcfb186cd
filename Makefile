# Two commands: `make demo` (install + start the viewer) and `make test` (install + run the whole suite).
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: demo test install install-dev lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[viz,sim]'
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[viz,sim,dev]'
	touch $@ $(VENV)/.installed

install: $(VENV)/.installed
install-dev: $(VENV)/.installed-dev

demo: install
	$(BIN)/c2g-viz --object mug.obj

test: install-dev
	$(BIN)/python -m pytest

lint: install-dev
	$(BIN)/ruff check c2g_core c2g_viz tests tools

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
