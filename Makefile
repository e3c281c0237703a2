# Set-up and everyday commands. Each target creates the virtual environment on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo headless test lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/omnisurf demo

headless: $(STAMP)
	$(BIN)/omnisurf run scenarios/pipe_brushing.toml --out out/pipe_brushing

# Two test processes (pytest-xdist), a test file each at a time: most tests wait on other
# processes (a controller, a browser), so two keep both cores busy. The slowest ten are listed
# at the end.
test: $(STAMP)
	$(BIN)/lint-imports --no-cache
	$(BIN)/python -m pytest -q -n 2 --dist loadfile --durations=10

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports --no-cache

bench: $(STAMP)
	$(BIN)/omnisurf bench controller

clean:
	rm -rf $(VENV) out build *.egg-info
