# The targets are the project's interface: demo, test, fmu, ssp, paper, bench.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-$(shell cksum < pyproject.toml | cut -d' ' -f1)

.PHONY: all demo test fmu ssp paper bench regen clean venv

all: demo

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[dev]"
	rm -f $(VENV)/.installed-*
	touch $@

venv: $(STAMP)

build/CoalShearer.fmu: $(STAMP) fmu_src/coal_shearer_fmu.py fmu_src/shearer_fmi_glue.py \
		$(wildcard shearer_core/*.py) $(wildcard shearer_host/*.py)
	$(PY) -m shearer_host.build CoalShearer

fmu: build/CoalShearer.fmu

ssp: $(STAMP)
	$(PY) -m shearer_host.build
	$(PY) -m shearer_host.ssp

demo: fmu
	$(PY) -m shearer_cli.cli demo --out out

test: $(STAMP)
	$(PY) -m pytest

paper: fmu
	$(PY) -m shearer_cli.cli paper --out out/paper
	$(PY) -m shearer_cli.cli paper --preset guided --out out/paper-guided

# Figures and ratios measured side by side in one run (bench/README.md); never asserts a time.
bench: fmu
	$(PY) bench/run_all.py --out out/bench

regen: $(STAMP)
	$(PY) -m shearer_codegen.codegen

clean:
	rm -rf build out
