# p5: the two commands a new user needs are `make reproduce` and `make test`.
# Both set up .venv first when it is missing or older than pyproject.toml.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup test test-fast fuzz reproduce identify bench clean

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

reproduce: setup
	$(BIN)/p5 reproduce --out results --force --with-sensitivity --with-speed-curve

identify: setup
	$(BIN)/p5 identify --out results/identify --force --write-plant experiments/plant-identified.toml

bench: setup
	$(BIN)/python benchmarks/bench_plant.py
	$(BIN)/python benchmarks/bench_frames.py
	$(BIN)/python benchmarks/bench_runs.py

clean:
	rm -rf $(VENV) build *.egg-info
