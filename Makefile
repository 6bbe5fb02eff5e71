# pendgen: the two commands (demo, test) set everything up on a fresh machine.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# The exact CasADi and SymPy that make generated/ byte-reproducible (users get ranges).
PINS   := constraints/regenerate.txt

.PHONY: demo test lint regenerate bench clean

$(STAMP): pyproject.toml $(PINS)
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q -c $(PINS) -e ".[test]"
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/pendgen reproduce --out report/

lint: $(STAMP)
	$(VENV)/bin/ruff check src derivations tests $(wildcard benchmarks)

test: $(STAMP) lint
	$(PY) -m pytest -q

regenerate: $(STAMP)
	$(PY) -m pip install -q -r $(PINS)
	$(VENV)/bin/pendgen regenerate

bench: $(STAMP)
	$(PY) benchmarks/run.py

clean:
	rm -rf $(VENV) build dist report *.egg-info src/*.egg-info
