# Two commands do all the set-up on a fresh machine:
#   make fit   - create .venv if needed, prepare the bundled data, train HAD
#   make test  - create .venv if needed, run the test suite (its fast tier, ~10 min on 2 cores)
#   make test-slow - the slow tier (training, subprocesses, servers, notebooks); CI runs both
#   make demo  - create .venv if needed, reconstruct, score and draw the bundled example (~1 min)
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DATA ?= ../shared/data/mocap
export WANDB_MODE ?= offline
export WANDB_SILENT ?= true

.PHONY: env fit test test-slow test-all demo data notebooks clean

LOCKS := requirements/runtime.lock requirements/dev.lock

$(STAMP): $(LOCKS) pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# One pip call with both pinned sets (CPU torch==2.13.0 in runtime.lock) so that pip
	# never resolves torch on its own and pulls a CUDA build.
	$(PY) -m pip install -q $(addprefix -r ,$(LOCKS))
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

env: $(STAMP)

data: $(STAMP)
	$(PY) -m had_lightning data prepare --source $(DATA)

fit: $(STAMP)
	$(PY) -m had_lightning fit "data.sources=[$(DATA)]"

# The suite in two tiers (tests/conftest.py SLOW marks the slow end-to-end cases).
test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow

test-all: $(STAMP)
	$(PY) -m pytest -q

demo: $(STAMP)
	$(PY) -m had_lightning demo

# Re-run the table notebooks in place on results/ (their saved outputs are what GitHub shows).
notebooks: $(STAMP)
	$(PY) -m had_lightning.sweeps.notebooks

clean:
	rm -rf $(VENV) cache runs
