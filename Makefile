# The two commands of the README: `make run` and `make test`. Both create .venv and install into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
# workers for the in-process tests: one per core, at most 4 (the serial ones, live processes, run after them)
TEST_WORKERS ?= $(shell n=$$(nproc 2>/dev/null || echo 2); [ $$n -gt 4 ] && n=4; echo $$n)

.PHONY: run test test-interop bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(STAMP)

# The main job: the default live mission (3 JSBSim drones, 3 carriers, a supplier) as processes over an
# embedded Zenoh router, 300 simulated seconds at 6x real time (about a minute), then its report.
run: $(STAMP)
	$(BIN)/hrt mission --headless --speed 6 --out out/mission

# The paper: Section IV evaluated, then its simulation experiment (four scenarios x 10 trials).
experiment: $(STAMP)
	$(BIN)/hrt theory && $(BIN)/hrt experiment --out out/

test: $(TEST_STAMP)
	@command -v tmux >/dev/null || (apt-get update && apt-get install -y tmux) || echo "tmux could not be installed: the terminal test of the console will be skipped"
	$(BIN)/python -m pytest -m "not serial and not interop" -n $(TEST_WORKERS) --dist loadfile
	$(BIN)/python -m pytest -m "serial and not interop"

# MAVProxy as a second ground station (tests marked interop). Without its optional GUI and map dependencies
# (which pull about 1 GB: opencv, vtk, wxPython): MAVProxy's console needs only these few MB.
test-interop: $(TEST_STAMP)
	$(BIN)/python -m pip install --quiet --no-deps 'mavproxy>=1.8.70'
	$(BIN)/python -m pip install --quiet 'pyserial>=3.0' 'defusedxml>=0.7.1' 'pynmeagps>=1.0'
	$(BIN)/python -m pytest -m interop

bench: $(STAMP)
	@for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info
