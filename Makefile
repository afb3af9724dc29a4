# p5: the two commands a new user needs are `make reproduce` and `make test`.
# Both set up .venv first when it is missing or older than pyproject.toml.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NPROC  := $(shell nproc 2>/dev/null || echo 2)

.PHONY: setup test test-fast fuzz reproduce sensitivity sweep identify bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

# The whole suite on both cores (pytest-xdist; the quick reproduction's tests share one
# worker), the 25 slowest tests listed at the end.  test-fast leaves out the slow ones.
test: setup
	$(BIN)/pytest -q -n 2 --dist loadgroup --durations=25

test-fast: setup
	$(BIN)/pytest -q -n 2 --dist loadgroup -m "not slow"

# Hypothesis with new random examples (make test draws the same ones every run).
fuzz: setup
	HYPOTHESIS_PROFILE=random $(BIN)/pytest -q tests/test_fuzz.py

# Every experiment, the films and REPORT.md; the studies (the sensitivity, the speed curve,
# the grasp speed sweep) are kept where results/ holds one this code made on this plant
# (REPORT.md says which commit made each), run again where stale.  The targets after it
# run one study again whatever results/ holds.
reproduce: setup
	$(BIN)/p5 reproduce --out results --force --with-sensitivity --with-speed-curve --with-grasp-sweep

sensitivity: setup
	$(BIN)/p5 sensitivity --out results/sensitivity --force

sweep: setup
	$(BIN)/p5 grasp-sweep --out results/grasp-sweep --force --workers $(NPROC)

identify: setup
	$(BIN)/p5 identify --out results/identify --force --write-plant experiments/plant-identified.toml

bench: setup
	$(BIN)/python benchmarks/bench_plant.py
	$(BIN)/python benchmarks/bench_frames.py
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_runs.py

clean:
	rm -rf $(VENV) build *.egg-info
