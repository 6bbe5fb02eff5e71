# pendgen: the two commands (demo, test) set everything up on a fresh machine.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp

.PHONY: demo test lint regenerate bench sil clean

$(STAMP): pyproject.toml
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q -e ".[test]"
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/pendgen reproduce --out report/

lint: $(STAMP)
	$(VENV)/bin/ruff check src derivations tests $(wildcard benchmarks)

test: $(STAMP) lint
	$(PY) -m pytest -q

regenerate: $(STAMP)
	$(VENV)/bin/pendgen regenerate

bench: $(STAMP)
	$(PY) benchmarks/run.py

# Software in the loop: export the DSP step of every system and controller, build it, drive it
# with the generated plant and compare with the simulated encoder loop (SIL_ARGS: see --help).
sil: $(STAMP)
	$(PY) scripts/sil.py --timing $(SIL_ARGS)

clean:
	rm -rf $(VENV) build dist report *.egg-info src/*.egg-info
