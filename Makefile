# railhunt — two commands do all the set-up on a fresh machine with python3 and make.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: run test test-slow bench report-check warm-up clean docs docs-test readme-numbers validation-tables

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

## the install compiles the kernels into numba's cache (__pycache__ beside the sources) and builds the
## Y25's contact table once, so that no later command waits for them (railhunt warm-up)
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test]'
	$(BIN)/railhunt warm-up
	touch $(STAMP)

## make warm-up: fill the caches again after editing a kernel. numba's on-disk cache is keyed on the
## file of the function compiled, not on the files of the functions it inlines (an edit of
## vehicle/wheel_contact.py leaves vehicle/kernel.py's cached kernel stale), so its files are removed first
warm-up: $(STAMP)
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
	$(BIN)/railhunt warm-up

## make run: the main job on the embedded default: critical speeds of the empty Y25 wagon
run: $(STAMP)
	$(BIN)/railhunt critical-speed --out $(OUT)/critical-speed

## make test: the default test suite (slow tests excluded), on every core (pytest-xdist; WORKERS=0 runs
## it in this process, in file order)
WORKERS ?= auto
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(WORKERS) --dist worksteal

## make test-slow: only the long runs
test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow -n $(WORKERS) --dist worksteal

## make report-check [REPORT=DIR]: check a report's page: every figure is a file beside it, and (where
## Chromium is installed) headless Chromium loads every image; writes DIR/report.png, a screenshot.
## Without an existing DIR/report.html it first builds a small one (contact and a 25 m/s run, ~1 min).
REPORT ?= $(OUT)/report-check
report-check: $(STAMP)
	test -f $(REPORT)/report.html || $(BIN)/railhunt report --sections contact,run --quick --out $(REPORT)
	$(BIN)/python -m railhunt.report.check $(REPORT)/report.html

## make docs: the documentation site (Sphinx, docs/) with its examples gallery executed, warnings as
## errors, into docs/_build/html; GALLERY=0 builds the pages without running the examples
DOCS_STAMP := $(VENV)/.installed-docs
GALLERY ?= 1
$(DOCS_STAMP): $(STAMP) pyproject.toml
	$(BIN)/python -m pip install --quiet -e '.[test,docs]'
	touch $(DOCS_STAMP)
docs: $(DOCS_STAMP)
	RAILHUNT_DOCS_GALLERY=$(GALLERY) NUMBA_NUM_THREADS=1 $(BIN)/sphinx-build -b html -W --keep-going -q docs docs/_build/html
	@echo "docs: open docs/_build/html/index.html"

## make docs-test: the tests of the built site (headless Chromium where installed); after make docs
docs-test: $(DOCS_STAMP)
	RAILHUNT_DOCS_BUILT=1 $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_docs_site.py

## make readme-numbers [MACHINE="2 cores, otherwise idle"]: run the commands behind the README's numbers
## (8-15 min) and write docs/readme_numbers.json, then the documentation's tables read from it
## (docs/validation/tables: paper, critical-speeds, cycles, chaos)
readme-numbers: $(STAMP)
	$(BIN)/python docs/readme_numbers.py --out $(OUT)/readme-numbers $(if $(MACHINE),--machine "$(MACHINE)")
	$(BIN)/python docs/validation/make_tables.py --only paper,critical-speeds,cycles,chaos

## make validation-tables: the comparisons with outside references of docs/validation.md
validation-tables: $(STAMP)
	$(BIN)/python docs/validation/make_tables.py

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py
	$(BIN)/python benchmarks/vehicles.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache docs/_build docs/api docs/auto_examples
