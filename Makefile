# hexleg: `make lab` opens the course, `make test` runs every test, `make bench` measures speed.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-from-environment.txt
TEST_STAMP := $(VENV)/.installed-from-tests-requirements.txt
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

.PHONY: venv test-venv lab test bench notebooks site clean

# Two pinned files, one venv: environment.txt is what a student needs (`make lab`); tests/requirements.txt
# adds what only the tests and `make site` use (pytest, nbval, Playwright, Jupyter Book, repo2docker).
# Each is installed again only when it changes; the .pth line makes `import hexleg_utils` work from any
# notebook, kernel or test run in this venv.
$(STAMP): environment.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -r environment.txt
	touch $(STAMP)

$(TEST_STAMP): $(STAMP) tests/requirements.txt
	$(BIN)/python -m pip install --quiet -r environment.txt -r tests/requirements.txt
	touch $(TEST_STAMP)

venv: $(STAMP)
	@echo "$(CURDIR)" > "$(PURELIB)/hexleg.pth"

# JupyterLab refuses to run as root unless told to (containers, CI machines).
ALLOW_ROOT = $(if $(filter 0,$(shell id -u)),--allow-root)
# A quiet start: no news or update check, no PyPI extension manager, no search for language servers (npm), and
# kernels whose TCP sockets are encrypted (CurveZMQ): ipykernel warns at every kernel start when they are not.
LAB_QUIET = --LabApp.news_url=None \
  --LabApp.check_for_updates_class=jupyterlab.handlers.announcements.NeverCheckForUpdate \
  --LabApp.extension_manager=readonly --LanguageServerManager.autodetect=False --KernelManager.transport_encryption=auto \
  --ServerApp.tornado_settings='{"ws_ping_timeout": 30000}'
# (the last: jupyter-server 2.21.2 hands Tornado 6.5 its kernel websockets' ping timeout as 3 intervals, which
# Tornado refuses with a warning and cuts to one interval; giving it that one interval says the same, quietly)
LAB_ARGS ?=
# ... and no "Would you like to receive official Jupyter news?" toast: its plugin disabled in the venv
LAB_PAGE_CONFIG := $(VENV)/etc/jupyter/labconfig/page_config.json

$(LAB_PAGE_CONFIG): $(STAMP)
	$(BIN)/jupyter labextension disable --level=sys_prefix "@jupyterlab/apputils-extension:announcements"
	touch $@

# the tests' venv; the quiet-lab test runs `make lab`, so the page config is made here, not by that test
test-venv: venv $(TEST_STAMP) $(LAB_PAGE_CONFIG)

# JupyterLab opens the student's working copies in .mywork/notebooks/ (made or brought up to date first,
# tests/tools/workspace.py), never the course's own files, so `git pull` always brings the next version.
lab: venv $(LAB_PAGE_CONFIG)
	$(BIN)/python tests/tools/workspace.py --trust
	$(BIN)/jupyter lab --notebook-dir=.mywork/notebooks --ServerApp.ip=127.0.0.1 $(ALLOW_ROOT) $(LAB_QUIET) $(LAB_ARGS)

# notebooks before tests: nbval runs 06 and 07, which write build/*.html, before the browser tests open those files.
# nbval's options (current env, tests/sanitize.cfg, cell timeout) and the choice of notebooks are in
# notebooks/conftest.py, so a plain `pytest --nbval ...` runs them the same way.
test: test-venv
	$(BIN)/python -m pytest -p no:cacheprovider -rs --doctest-modules --nbval \
	  hexleg_utils.py notebooks tests $(PYTEST_ARGS)

bench: test-venv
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
site: test-venv
	$(BIN)/python tests/tools/build_site.py

clean:
	rm -rf build
