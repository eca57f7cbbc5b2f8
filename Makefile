# Surveillance-evasion synthesis toolkit.  Two commands do everything on a fresh machine:
#   make synth [MAP=...] [SPEC=...]   the main job (the paper's case study by default)
#   make test                         set up .venv, build tools/slugs, run the whole suite
SHELL   := /bin/bash
PYTHON  ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.stamp-installed
# chromium: Debian's headless browser for the test of `synth play` (tests/cli/test_play_browser.py)
APT_PKGS := libbdd-dev g++ make chromium
SLUGS   := tools/slugs/build/slugs
SPEC    ?= specs/case_study.surv
MAP     ?=
JOBS    ?= 2

.PHONY: all setup system-deps venv slugs test synth bench lint clean gain-data gain-train gain-eval

all: setup

setup: venv slugs

# Debian packages: only call apt-get when something is missing (idempotent and fast).
system-deps:
	@missing=""; for p in $(APT_PKGS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "[setup] apt-get install$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

venv: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.txt
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	@touch $(STAMP)

slugs: system-deps
	@if [ -f tools/slugs/Makefile ]; then $(MAKE) -s -C tools/slugs; else echo "[setup] tools/slugs not present yet"; fi

test: setup
	$(VENV)/bin/ruff check -q synth gain_model tests bench tools/import_graph.py
	$(PY) -m pytest

synth: setup
	$(PY) -m synth main --spec $(SPEC) $(if $(MAP),--map $(MAP),)

bench: setup
	@for b in bench/bench_*.py; do echo "== $$b"; $(PY) $$b || exit 1; done

# The gain U-Net's pipeline (docs/gain-model.md), in two stages: stage 1 learns on 64x64 crops,
# stage 2 fine-tunes on 128x128 crops (the evaluation's and the paper's size).  Data: ~5 min +
# ~21 min; training: ~30 min + ~25 min on 2 idle cores; evaluation on held-out maps: ~1 min.
# Training exports to out/ first; copy out/gain_train_128/gain_unet.pt to gain_model/weights/ to
# replace the shipped weights.
GAIN_DATA := out/gain_data/train.npz
GAIN_DATA_128 := out/gain_data/train128.npz
# SCHEDULER=tcp://host:port (or local) runs the chunks on Dask through the sweep engine (same data)
gain-data: venv
	$(PY) -m gain_model.data --maps 4500 --size 64 --seed 0 --families city,rooms,clutter --workers $(JOBS) $(if $(SCHEDULER),--scheduler $(SCHEDULER),) --out $(GAIN_DATA)
	$(PY) -m gain_model.data --maps 2400 --size 128 --seed 10000 --families city,rooms,clutter,oblique --workers $(JOBS) $(if $(SCHEDULER),--scheduler $(SCHEDULER),) --out $(GAIN_DATA_128)

gain-train: venv
	@for f in $(GAIN_DATA) $(GAIN_DATA_128); do test -f $$f || { echo "$$f: missing; run make gain-data first"; exit 2; }; done
	$(PY) -m gain_model.train --data $(GAIN_DATA) --steps 10000 --threads $(JOBS) --seed 0 --out out/gain_train --export out/gain_train/gain_unet.pt
	$(PY) -m gain_model.train --data $(GAIN_DATA_128) --init out/gain_train/gain_unet.pt --batch 8 --lr 1e-3 --steps 8000 --peak-weight 2 --threads $(JOBS) --seed 0 --out out/gain_train_128 --export out/gain_train_128/gain_unet.pt

gain-eval: venv
	$(PY) -m gain_model.evaluate --starts 2 --threads 1 --out out/gain_eval --img-dir out/gain_eval $(if $(WEIGHTS),--weights $(WEIGHTS),)

lint: venv
	$(VENV)/bin/ruff check synth gain_model tests bench tools/import_graph.py

clean:
	rm -rf out tools/slugs/build
