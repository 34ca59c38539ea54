# The two commands of README.md: `make run` (main job, default config) and `make test`.
# `make test-slurm`: the mini config through the SLURM profile on a one-node test cluster (root; README "On a cluster").
VENV ?= $(if $(VIRTUAL_ENV),$(VIRTUAL_ENV),.venv)
CORES ?= 2
CONFIGS ?=  # add-on configs merged over the default, e.g. CONFIGS=config/all_scenes.yaml (README, "Configs")
STAMP := $(VENV)/.probeinterp-installed

.PHONY: setup run mini test test-slurm lint report

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	./scripts/setup.sh

run: $(STAMP)
	$(VENV)/bin/snakemake -c$(CORES) all $(if $(strip $(CONFIGS)),--configfile config/config.yaml $(CONFIGS))

mini: $(STAMP)
	$(VENV)/bin/snakemake -c$(CORES) all --configfile config/mini.yaml

# The smoke run's copy is kept in build/smoke: make test-slurm reuses it as its local reference run.
SMOKE_DIR ?= build/smoke

# pytest workers take a test file at a time, so the smoke module's one DAG run (and the viewer's browser test on
# it, tests/test_workflow.py) stays in one worker; its tests are collected first (tests/conftest.py), so the
# unit tests run in the other worker beside the DAG.
test: $(STAMP)
	PROBEINTERP_SMOKE_DIR=$(SMOKE_DIR) $(VENV)/bin/python -m pytest -q --durations=15 -n $(CORES) --dist loadfile

test-slurm: $(STAMP)
	VENV=$(VENV) SMOKE_DIR=$(SMOKE_DIR) ./scripts/test_slurm.sh

lint: $(STAMP)
	$(VENV)/bin/snakemake --lint

report: $(STAMP)
	$(VENV)/bin/snakemake --report results/report.html
