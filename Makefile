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

# ecos (an interop engine) needs Debian's libtbb12, the native FMUs a C compiler (their tests
# cmake, valgrind and binutils too): installed when run as root (CI), else a hint
system-deps:
	@if ! ldconfig -p | grep -q 'libtbb.so.12'; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq libtbb12 >/dev/null; \
	  else echo "note: ecos needs libtbb12 (sudo apt-get install -y libtbb12); its test is skipped without it"; fi; \
	fi
	@if ! command -v cc >/dev/null || ! command -v cmake >/dev/null || ! command -v valgrind >/dev/null \
	     || ! command -v readelf >/dev/null || ! command -v chromedriver >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && apt-get install -y -qq gcc binutils cmake valgrind chromium chromium-driver >/dev/null; \
	  else echo "note: the native FMUs need a C compiler (sudo apt-get install -y gcc); their tests also use"; \
	       echo "      cmake (a binary-less FMU compiled by fmpy), valgrind and binutils, the report's test Chromium"; \
	       echo "      (chromium chromium-driver), and skip without them"; fi; \
	fi

fmus: $(STAMP) system-deps
	$(BIN)/gantry-cosim build-fmus

demo: fmus
	$(BIN)/gantry-cosim run scenarios/paper/*.toml --quiet --overwrite --estimate-error --out results/paper
	$(BIN)/gantry-cosim paper-figures results/paper
	$(BIN)/gantry-cosim animate results/paper/bang-bang-12m
	@echo "results: results/paper/NAME/ (open NAME/report.html first), the paper's figures: results/paper/figures/,"
	@echo "the 12 m case moving: results/paper/bang-bang-12m/animation.gif"

test: $(STAMP) system-deps
	$(BIN)/python -m pytest -q

# physics and the master on mock slaves: no FMU is built (about 35 s)
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not fmu"

test-slow: $(STAMP) system-deps
	$(BIN)/python -m pytest -q -m slow

clean:
	rm -rf build results
