# The Anticipation Testbed. `make demo` runs the main job, `make test` the tests; both create/update .venv first.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export SDL_VIDEODRIVER := offscreen
export HF_HUB_OFFLINE := 1
export TRANSFORMERS_OFFLINE := 1
export PYTHONHASHSEED := 0

.PHONY: venv demo test test-fast lint bench model lock clean

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -c constraints.txt -e '.[test,ray,search]'
	touch $(STAMP)

demo: venv
	$(BIN)/testbed demo --out out/demo

test: venv lint
	$(BIN)/python -m pytest -q -p no:cacheprovider tests

# Style and types, configured in pyproject.toml ([tool.ruff], [tool.mypy]); part of `make test`, so CI runs them.
lint: venv
	$(BIN)/ruff check .
	$(BIN)/mypy

# The quick local selection: everything but the tests marked slow.
test-fast: venv
	$(BIN)/python -m pytest -q -p no:cacheprovider -m "not slow" tests

bench: venv
	$(BIN)/python bench/run_all.py

# Both shipped checkpoints from their recipes, on one set of clips (out/model-data): the second build reuses them.
model: venv
	$(BIN)/testbed build-model --recipe model/recipes/default.yaml --workers 2
	$(BIN)/testbed build-model --recipe model/recipes/objects.yaml --workers 2

# Regenerate the exact pins from the current venv (then commit constraints.txt).
lock:
	$(BIN)/pip freeze --exclude-editable | grep -v '^-e' > constraints.txt

clean:
	rm -rf $(VENV) out
