# The two commands of the README:  make demo  (set up, build the FMUs, run the paper's cases
# with plots)  and  make test  (set up, run the test suite). Both use .venv at the repo root.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast test-slow fmus clean system-deps

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,interop,dask]'
	touch $(STAMP)

# ecos (an interop engine) needs Debian's libtbb12, the FMUs' compiled steps a C compiler:
# installed when run as root (CI), else a hint (without cc the FMUs step with numpy)
system-deps:
	@if ! ldconfig -p | grep -q 'libtbb.so.12'; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq libtbb12 >/dev/null; \
	  else echo "note: ecos needs libtbb12 (sudo apt-get install -y libtbb12); its test is skipped without it"; fi; \
	fi
	@if ! command -v cc >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq gcc >/dev/null; \
	  else echo "note: no C compiler (sudo apt-get install -y gcc): the FMUs will step with numpy"; fi; \
	fi

fmus: $(STAMP) system-deps
	$(BIN)/gantry-cosim build-fmus

demo: fmus
	$(BIN)/gantry-cosim run scenarios/paper/*.toml --quiet --overwrite --estimate-error --out results/paper
	$(BIN)/gantry-cosim paper-figures results/paper
	@echo "results: results/paper/NAME/, the paper's figures: results/paper/figures/"

test: $(STAMP) system-deps
	$(BIN)/python -m pytest -q

# physics and the master on mock slaves: no FMU is built (about 35 s)
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not fmu"

test-slow: $(STAMP) system-deps
	$(BIN)/python -m pytest -q -m slow

clean:
	rm -rf build results
