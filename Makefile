# hexleg: `make lab` opens the course, `make test` runs every test, `make bench` measures speed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-from-environment.txt
PURELIB = $(shell $(BIN)/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
# Deterministic notebook outputs (sympy orders some terms by hash).
export PYTHONHASHSEED := 0
export MPLBACKEND := Agg

# The course's notebooks: the fixed list in tests/tools/course.py, not a pattern, so a student's own
# notebook in notebooks/ (Untitled.ipynb, 03-jacobian-Copy1.ipynb) is never run, rewritten or published.
NOTEBOOKS := $(shell $(PYTHON) tests/tools/course.py)
NB ?= $(NOTEBOOKS)
FORCE ?=
PYTEST_ARGS ?=

.PHONY: venv lab test bench notebooks site clean

# The venv is rebuilt only when environment.txt changes; the .pth line makes
# `import hexleg_utils` work from any notebook, kernel or test run in this venv.
$(STAMP): environment.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r environment.txt
	touch $(STAMP)

venv: $(STAMP)
	@echo "$(CURDIR)" > "$(PURELIB)/hexleg.pth"

# JupyterLab refuses to run as root unless told to (containers, CI machines).
ALLOW_ROOT = $(if $(filter 0,$(shell id -u)),--allow-root)

lab: venv
	$(BIN)/jupyter lab --notebook-dir=notebooks --ServerApp.ip=127.0.0.1 $(ALLOW_ROOT)

# notebooks before tests: nbval runs 06 and 07, which write build/*.html, before the browser tests open those files.
# nbval's options (current env, tests/sanitize.cfg, cell timeout) and the choice of notebooks are in
# notebooks/conftest.py, so a plain `pytest --nbval ...` runs them the same way.
test: venv
	$(BIN)/python -m pytest -p no:cacheprovider -rs --doctest-modules --nbval \
	  hexleg_utils.py notebooks tests $(PYTEST_ARGS)

bench: venv
	$(BIN)/python tests/tools/bench.py

# Re-run course notebooks top to bottom in a fresh kernel and store their outputs (what nbval compares
# against), widget IDs made stable so a second run changes nothing. `make notebooks NB=notebooks/03-jacobian.ipynb`
# for one. A notebook whose outputs are neither git's last commit's nor the last run's (a student ran cells)
# is refused unless FORCE=1, and one outside the course always is (tests/tools/run_notebooks.py).
notebooks: venv
	$(BIN)/python tests/tools/run_notebooks.py $(if $(filter-out 0,$(FORCE)),--force) $(NB)

# The course as a static website in build/site/: every course notebook as HTML with its committed
# outputs, an index in course order, the 3D animations (made by running 06/07 when missing or stale).
# It deletes and rebuilds only a site folder it made itself (tests/tools/build_site.py).
site: venv
	$(BIN)/python tests/tools/build_site.py

clean:
	rm -rf build
