# One Makefile for people and CI. `make demo` and `make test` set up .venv on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
PYTEST_ARGS ?=

.PHONY: setup demo drive-routes test test-slow test-package lint docs bench images dist clean

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# torch from this machine's wheel store (a CPU run needs no more); see README "Installing".
	$(PY) -m pip install -q torch==2.14.1 torchvision==0.29.1
	# dev: every extra (agents, ray, docs) and the test tools, everything the test suite needs.
	$(PY) -m pip install -q -e '.[dev]' --config-settings editable_mode=compat
	touch $@

setup: $(VENV)/.installed

# The main job: the best shipped agent (town-gym zoo) and the privileged route follower drive the
# held-out Town03/Town04; the report (runs/demo/report/) and a video per town, MP4 and GIF
# (runs/demo/videos/). `town-gym demo --train` trains a short sem_adv_aux run instead.
demo: setup
	$(VENV)/bin/town-gym demo --out runs/demo

# Drive all 24 routes with the privileged route follower and write a summary.
drive-routes: setup
	$(PY) examples/drive_all_routes.py --out runs/routes

test: setup
	$(PY) -m pytest -q $(PYTEST_ARGS)

test-slow: setup
	$(PY) -m pytest -q -m slow $(PYTEST_ARGS)

# What a user installs and reads (minutes; part of test-slow too): the wheel, built in isolation,
# in a fresh venv without extras (needs the package index), the quickstart's code, and the docs
# site built with --strict and no network.
test-package: setup
	$(PY) -m pytest -q -m slow tests/test_packaging.py tests/test_docs.py

# The wheel and the sdist, checked, into dist/.
dist: setup
	rm -rf dist
	$(PY) -m build --outdir dist .
	$(VENV)/bin/twine check --strict dist/*

lint: setup
	$(VENV)/bin/ruff check town_gym dreamer_plugin cli tests bench examples

# The docs site (mkdocs.yml) into site/: docs/ and the API reference from the docstrings. Needs no
# network; --strict turns a broken link or API path into an error.
docs: setup
	$(VENV)/bin/mkdocs build --strict --site-dir site

# Figures for docs/benchmarks.md (minutes; run on an otherwise idle machine).
bench: setup
	$(PY) bench/env_speed.py
	$(PY) bench/lane_index.py
	$(PY) bench/camera_speed.py
	$(PY) bench/town_load.py
	$(PY) bench/dreamer_speed.py
	$(PY) bench/aux_speed.py
	$(PY) bench/replay_size.py

# The PNGs in docs/images (town maps, camera views, vehicle dynamics).
images: setup
	$(PY) examples/plot_town_maps.py
	$(PY) examples/plot_carla_towns.py
	$(PY) examples/render_camera_views.py
	$(PY) examples/render_camera_views.py --map builtin
	$(PY) examples/plot_dynamics.py

clean:
	rm -rf $(VENV) build dist site *.egg-info .pytest_cache
