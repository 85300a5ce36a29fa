# Every target creates the virtual environment and installs the pinned dependencies itself.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow bench bench-quick lint generate clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

# The ALINA-like powered descent, slosh model and rigid variant (regenerated only when needed):
# figures and summary in results/alina/; then the study "when does slosh matter here"
# (attitude bandwidth, rigid design vs slosh-aware LQG): results/study/study_slosh.png.
demo: $(STAMP)
	$(BIN)/python -m runtime casestudy alina
	$(BIN)/python -m runtime study alina

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: $(STAMP)
	$(BIN)/python -m runtime bench

# every figure of the bench in seconds (the test suite runs it: tests/test_bench.py)
bench-quick: $(STAMP)
	$(BIN)/python -m runtime bench --quick --out results/bench_quick.json

lint: $(STAMP)
	$(BIN)/ruff check generator runtime tests scenarios

generate: $(STAMP)
	for f in vehicles/*.yaml; do $(BIN)/python -m generator build $$f || exit 1; done

clean:
	rm -rf $(VENV) build results
