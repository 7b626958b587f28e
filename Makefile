# One Makefile for people and CI. `make demo` and `make test` set up .venv on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: setup demo test test-slow lint bench maps clean

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch from this machine's wheel store (a CPU run needs no more); see README "Installing".
	$(PY) -m pip install -q torch==2.14.1 torchvision==0.29.1
	$(PY) -m pip install -q -e '.[dev]' --config-settings editable_mode=compat
	touch $@

setup: $(VENV)/.installed

demo: setup
	$(PY) examples/drive_all_routes.py --out runs/demo

test: setup
	$(PY) -m pytest -q $(PYTEST_ARGS)

test-slow: setup
	$(PY) -m pytest -q -m slow $(PYTEST_ARGS)

lint: setup
	$(VENV)/bin/ruff check town_gym dreamer_plugin cli tests bench examples

bench: setup
	$(PY) bench/env_speed.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
