# Convenience targets; the README's two commands work without make.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup fmus run test table2 bench clean

$(BIN)/pyneuromech: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q -e '.[test]'

setup: $(BIN)/pyneuromech

fmus: setup
	$(BIN)/pyneuromech build-fmus

run: setup
	$(BIN)/pyneuromech run

test: setup
	$(BIN)/python -m pytest

table2: setup
	$(BIN)/pyneuromech table2 --out runs/table2

bench: setup
	$(BIN)/python bench/bench_press.py

clean:
	rm -rf fmus/*.fmu fmus/.stamp fmus/build runs out
