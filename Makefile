# p5: the two commands a new user needs are `make reproduce` and `make test`.
# Both set up .venv first when it is missing or older than pyproject.toml.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup test reproduce identify bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

test: setup
	$(BIN)/pytest -q

reproduce: setup
	$(BIN)/p5 reproduce --out results --force --with-sensitivity --plant experiments/plant-identified.toml

identify: setup
	$(BIN)/p5 identify --out results/identify --force --write-plant experiments/plant-identified.toml

bench: setup
	$(BIN)/python benchmarks/bench_plant.py
	$(BIN)/python benchmarks/bench_runs.py

clean:
	rm -rf $(VENV) build *.egg-info
