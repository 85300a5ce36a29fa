# Every target creates the virtual environment and installs the pinned dependencies itself.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow bench lint generate clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m generator build vehicles/alina_like.yaml
	$(BIN)/python -m runtime simulate scenarios/alina_like_coast.yaml

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: $(STAMP)
	$(BIN)/python -m runtime bench

lint: $(STAMP)
	$(BIN)/ruff check generator runtime tests

generate: $(STAMP)
	for f in vehicles/*.yaml; do $(BIN)/python -m generator build $$f || exit 1; done

clean:
	rm -rf $(VENV) build results
