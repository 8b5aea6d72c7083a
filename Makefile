# Quick start: `make demo` (reproduce the paper into results/) and `make test` (the test suite); `make docs` builds the docs.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# extras installed into the venv; CI adds the optional ones (`make test EXTRAS=dev,andes`, see .ci/run)
EXTRAS ?= dev

.PHONY: demo test test-slow docs lint bench clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(EXTRAS)]'
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/retrofit reproduce --out results

test: $(STAMP)
	$(VENV)/bin/ruff check src tests $(wildcard benchmarks)
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -q -m "not slow"

test-slow: $(STAMP)
	$(PY) -m pytest -q -m slow || test $$? -eq 5

# The user guide, the gallery (its examples run) and the API reference (Sphinx, numpydoc, MyST, sphinx-gallery) with
# warnings as errors; no network needed (-D plot_gallery=0 skips running the examples).
docs: $(STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "docs/_build/html/index.html"

bench: $(STAMP)
	$(VENV)/bin/retrofit bench

clean:
	rm -rf $(VENV) results build docs/_build *.egg-info src/*.egg-info
