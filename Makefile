# Set-up, tests, demo and benchmarks.  `make demo` and `make test` install what is missing first:
# Debian packages (octomap-tools for graph2tree, libusb-1.0-0 for Open3D) and a .venv from requirements.txt.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
CORES  ?= 2

.PHONY: setup system test demo bench dry-run lint clean

setup: system $(STAMP)

system:
	@if ! command -v graph2tree >/dev/null 2>&1 || ! ldconfig -p | grep -q libusb-1.0; then \
	  echo "installing Debian packages: octomap-tools libusb-1.0-0"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq octomap-tools libusb-1.0-0; \
	fi

$(STAMP): requirements.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -r requirements.txt
	$(BIN)/pip install -q --no-deps -e .
	touch $(STAMP)

test: setup
	$(BIN)/python -m pytest -q -p no:cacheprovider

demo: setup
	$(BIN)/snakemake -j$(CORES) --configfile configs/demo.yaml
	$(BIN)/snakemake --configfile configs/demo.yaml --report results/report.html

bench: setup
	$(BIN)/python benchmarks/bench_all.py

dry-run: setup
	$(BIN)/snakemake -n --quiet rules

lint: setup
	$(BIN)/snakemake --lint

clean:
	rm -rf results .snakemake
