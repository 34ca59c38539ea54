# The two commands of README.md: `make run` (main job, default config) and `make test`.
# `make test-slurm`: the mini config through the SLURM profile on a one-node test cluster (root; README "On a cluster").
VENV ?= $(if $(VIRTUAL_ENV),$(VIRTUAL_ENV),.venv)
CORES ?= 2
STAMP := $(VENV)/.probeinterp-installed

.PHONY: setup run mini test test-slurm lint report

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	./scripts/setup.sh

run: $(STAMP)
	$(VENV)/bin/snakemake -c$(CORES) all

mini: $(STAMP)
	$(VENV)/bin/snakemake -c$(CORES) all --configfile config/mini.yaml

# The smoke run's copy is kept in build/smoke: make test-slurm reuses it as its local reference run.
SMOKE_DIR ?= build/smoke

# The tests of the smoke DAG's one run (tests/test_workflow.py, the browser test of tests/test_viewer.py) form one
# xdist group, which a worker takes whole; it is collected first (tests/conftest.py), so the unit tests run
# in the other worker beside the DAG.
test: $(STAMP)
	PROBEINTERP_SMOKE_DIR=$(SMOKE_DIR) $(VENV)/bin/python -m pytest -q --durations=15 -n $(CORES) --dist loadgroup

test-slurm: $(STAMP)
	VENV=$(VENV) SMOKE_DIR=$(SMOKE_DIR) ./scripts/test_slurm.sh

lint: $(STAMP)
	$(VENV)/bin/snakemake --lint

report: $(STAMP)
	$(VENV)/bin/snakemake --report results/report.html
