# The targets are the project's interface: demo, test, fmu, ssp, paper, bench.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
# the installed tool's own commands (`shearer build ...`): what a user of the wheel runs
SHEARER := $(PY) -m shearer_cli.cli
STAMP  := $(VENV)/.installed-$(shell cksum < pyproject.toml | cut -d' ' -f1)

.PHONY: all demo test fmu fmu-native ssp ssp-native paper bench bench-targets regen clean venv

all: demo

# PYTHONWARNINGS: setuptools' "Editable installation ... be careful with folders" block, for the
# package-dir mapping (fmu_src as shearer_host.fmu_src), is information only: nothing to act on
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	PYTHONWARNINGS="ignore:Editable installation" $(PY) -m pip install --quiet -e ".[dev]"
	rm -f $(VENV)/.installed-*
	touch $@

venv: $(STAMP)

build/CoalShearer.fmu: $(STAMP) fmu_src/coal_shearer_fmu.py $(wildcard fmu_src/shearer_fmi_glue/*.py) \
		$(wildcard fmu_src/shim/*.c) $(wildcard fmu_src/native/*.h) \
		$(wildcard shearer_core/*.py) $(wildcard shearer_core/_dostep.*) $(wildcard shearer_host/*.py)
	$(SHEARER) build fmu

fmu: build/CoalShearer.fmu

# The native twin: C FMI layer + the generated doStep, no Python inside (docs/fmu.md).
build/native/CoalShearer.fmu: $(STAMP) $(wildcard fmu_src/native/*.[ch]) $(wildcard shearer_core/_dostep.*) \
		$(wildcard shearer_core/_jacobian.*) \
		$(wildcard shearer_core/*.py) shearer_host/native.py shearer_host/native_description.py \
		shearer_host/lifecycle_c.py shearer_host/model_description.py shearer_host/toolchain.py \
		shearer_host/layout.py shearer_host/version.py
	$(SHEARER) build native --fmi 2

# The same instance code behind the FMI 3.0 front: x86_64-linux/-windows/-darwin, aarch64-darwin.
build/native/fmi3/CoalShearer.fmu: $(STAMP) $(wildcard fmu_src/native/*.[ch]) $(wildcard shearer_core/_dostep.*) \
		$(wildcard shearer_core/_jacobian.*) \
		$(wildcard shearer_core/*.py) shearer_host/native.py shearer_host/native_description.py \
		shearer_host/lifecycle_c.py shearer_host/model_description.py shearer_host/toolchain.py \
		shearer_host/layout.py shearer_host/version.py
	$(SHEARER) build native --fmi 3

fmu-native: build/native/CoalShearer.fmu build/native/fmi3/CoalShearer.fmu

ssp: $(STAMP)
	$(SHEARER) build ssp

# The same systems with the native CoalShearer swapped in: build/native/*.ssp.
ssp-native: fmu-native
	$(SHEARER) build fmu CuttingLoad HydraulicCylinder
	$(SHEARER) ssp --native

# rows 10 ms apart in the CSVs (2 MB, not 23): the runs and the figure still step by 1 ms
demo: fmu
	$(SHEARER) demo --out out --output-interval 0.01

# -m "not wheel": the wheel's install test takes minutes (pip, a cold zig cache); .ci/run runs it after
test: $(STAMP)
	$(PY) -m pytest -m "not wheel"

paper: fmu
	$(SHEARER) paper --out out/paper
	$(SHEARER) paper --preset guided --out out/paper-guided

# Figures and ratios measured side by side in one run (bench/README.md); never asserts a time.
bench: fmu fmu-native
	$(PY) bench/run_all.py --out out/bench

# Issue 27's targets alone (core / bare C, cold start / no-physics FMU, the bits): 5 rounds, about a minute
bench-targets: fmu
	$(PY) bench/run_all.py targets --out out/bench

regen: $(STAMP)
	$(PY) -m shearer_codegen.codegen

clean:
	rm -rf build out
