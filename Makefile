# The two commands of README.md: `make run` (main job, default config) and `make test`.
VENV ?= $(if $(VIRTUAL_ENV),$(VIRTUAL_ENV),.venv)
CORES ?= 2
STAMP := $(VENV)/.probeinterp-installed

.PHONY: setup run mini test lint report

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/setup.sh
	./scripts/setup.sh

run: $(STAMP)
	$(VENV)/bin/snakemake -c$(CORES) all

mini: $(STAMP)
	$(VENV)/bin/snakemake -c$(CORES) all --configfile config/mini.yaml

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/snakemake --lint

report: $(STAMP)
	$(VENV)/bin/snakemake --report results/report.html
