# hexleg: `make lab` opens the course, `make test` runs every test, `make bench` measures speed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-from-environment.txt
PURELIB = $(shell $(BIN)/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
# Deterministic notebook outputs (sympy orders some terms by hash).
export PYTHONHASHSEED := 0
export MPLBACKEND := Agg

NOTEBOOKS := $(sort $(wildcard notebooks/[0-9][0-9]-*.ipynb))
NB ?= $(NOTEBOOKS)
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
test: venv
	$(BIN)/python -m pytest -p no:cacheprovider -rs \
	  --doctest-modules --nbval --nbval-current-env --nbval-cell-timeout=300 \
	  --nbval-sanitize-with tests/sanitize.cfg \
	  hexleg_utils.py notebooks tests $(PYTEST_ARGS)

bench: venv
	$(BIN)/python tests/tools/bench.py

# Re-run notebooks top to bottom in a fresh kernel and store their outputs
# (what nbval compares against). `make notebooks NB=notebooks/03-jacobian.ipynb` for one.
notebooks: venv
	cd notebooks && for nb in $(notdir $(NB)); do \
	  ../$(BIN)/jupyter nbconvert --to notebook --execute --inplace \
	    --ExecutePreprocessor.timeout=600 --ExecutePreprocessor.kernel_name=python3 --ExecutePreprocessor.record_timing=False "$$nb" || exit 1; \
	done

# The course as a static website in build/site/: every notebook as HTML with its committed
# outputs, an index in course order, the 3D animations (made by running 06/07 when missing or stale).
site: venv
	$(BIN)/python tests/tools/build_site.py

clean:
	rm -rf build
