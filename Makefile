# Two commands do all the set-up on a fresh machine:
#   make fit   - create .venv if needed, prepare the bundled data, train HAD
#   make test  - create .venv if needed, run the test suite
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DATA ?= ../shared/data/mocap
export WANDB_MODE ?= offline
export WANDB_SILENT ?= true

.PHONY: env fit test data clean

$(STAMP): requirements/lock.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	# One pip call with the full pinned set (torch==2.13.0 included) so that pip never
	# resolves torch on its own and pulls a CUDA build.
	$(PY) -m pip install -q -r requirements/lock.txt
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	touch $(STAMP)

env: $(STAMP)

data: $(STAMP)
	$(PY) -m had_lightning data prepare --source $(DATA)

fit: $(STAMP)
	$(PY) -m had_lightning fit "data.sources=[$(DATA)]"

test: $(STAMP)
	$(PY) -m pytest -q

clean:
	rm -rf $(VENV) cache runs
