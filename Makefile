# The two commands of the README:  make demo  (set up, build the FMUs, run the paper's cases
# with plots)  and  make test  (set up, run the test suite). Both use .venv at the repo root.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow fmus clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

fmus: $(STAMP)
	$(BIN)/gantry-cosim build-fmus

demo: fmus
	$(BIN)/gantry-cosim run scenarios/paper/*.toml --quiet --overwrite --out results/paper
	$(BIN)/gantry-cosim paper-figures results/paper
	@echo "results: results/paper/NAME/, the paper's figures: results/paper/figures/"

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

clean:
	rm -rf build results
