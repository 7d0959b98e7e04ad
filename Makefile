# One-command set-up and use. `make demo` starts the app; `make test` runs everything CI runs.
VENV ?= .venv
PY := $(VENV)/bin/python
APT_PACKAGES := libusb-1.0-0 libportaudio2 wordnet-base wordnet-sense-index espeak-ng sox chromium libgl1 libgomp1 pulseaudio libasound2-plugins

.PHONY: install system-deps demo test lint typecheck weights weights-full bench eval clean

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

system-deps:
	@if [ "$$(id -u)" = "0" ]; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(APT_PACKAGES); \
	else \
		for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
		if [ -n "$$missing" ]; then echo "Please run: sudo apt-get install -y$$missing"; fi; \
	fi

install: system-deps $(VENV)/.installed

demo: install
	$(VENV)/bin/refground app

lint: install
	$(VENV)/bin/ruff check app grounding dialog sim tests
	$(VENV)/bin/ruff format --check app grounding dialog sim tests

typecheck: install
	$(VENV)/bin/mypy

test: lint typecheck
	$(VENV)/bin/pytest -q

# Trains grounding/weights/refground.pt from scratch on this machine's 2 cores: the shipped
# weights' recipe with 7 stage-2 epochs, not 10 (about 30-35 minutes; on the 2,000-scene recipe
# before, the 3 epochs fewer cost 1.3 points of the generated test: README, model card).
# `make weights-full` is the shipped weights' own recipe (54 min 28 s in stop 41, beside other
# work). Each prints its own wall time at the end (one shell, so that the clock spans every step).
weights: install
	@start=$$(date +%s); set -ex; \
	rm -rf data/weights-train runs/weights; \
	$(VENV)/bin/refground data generate --scenes 2500 --stacked-every 5 --seed 0 --out data/weights-train --workers 2; \
	$(VENV)/bin/torchrun --standalone --nproc_per_node 2 -m app.cli train \
		--data data/weights-train --seed 2 --out runs/weights --spatial-epochs 7; \
	cp runs/weights/refground.pt grounding/weights/refground.pt; \
	set +x; wall=$$(( $$(date +%s) - start )); \
	echo "make weights: $$((wall / 60)) min $$((wall % 60)) s wall on $$(nproc) cores (load $$(cut -d' ' -f1-3 /proc/loadavg))"

weights-full: install
	@start=$$(date +%s); set -ex; \
	rm -rf data/weights-train runs/weights; \
	$(VENV)/bin/refground data generate --scenes 2500 --stacked-every 5 --seed 0 --out data/weights-train --workers 2; \
	$(VENV)/bin/torchrun --standalone --nproc_per_node 2 -m app.cli train \
		--data data/weights-train --seed 2 --out runs/weights; \
	cp runs/weights/refground.pt grounding/weights/refground.pt; \
	set +x; wall=$$(( $$(date +%s) - start )); \
	echo "make weights-full: $$((wall / 60)) min $$((wall % 60)) s wall on $$(nproc) cores (load $$(cut -d' ' -f1-3 /proc/loadavg))"

bench: install
	$(VENV)/bin/refground bench --suite all

eval: install
	$(VENV)/bin/refground eval

clean:
	rm -rf $(VENV) build *.egg-info
