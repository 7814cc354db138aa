# Two commands for a newcomer: `make run` (the main job) and `make test` (the whole suite).
# Each creates .venv from this repository's own files on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-test
OUT    ?= out

.PHONY: run test lint bench lab clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@echo "installing tricycle-workbench and its test tools into $(VENV) (log: $(VENV)/install.log)"
	@$(BIN)/python -m pip install --upgrade pip > $(VENV)/install.log 2>&1 \
	  && $(BIN)/python -m pip install -e '.[test]' >> $(VENV)/install.log 2>&1 \
	  || { tail -n 40 $(VENV)/install.log; exit 1; }
	@touch $(STAMP)

run: $(STAMP)
	$(BIN)/tricycle validate --scenario paper-track --errors paper --out $(OUT)/paper-track

test: $(STAMP)
	$(BIN)/ruff check .
	@# the project passes its own gate: every committed gain table
	@for f in validation/data/gains_*.json; do \
	  out=$$($(BIN)/tricycle check $$f --failures-only); rc=$$?; \
	  echo "tricycle check $$f: $$(echo "$$out" | tail -n 1)"; \
	  [ $$rc -eq 0 ] || { echo "$$out"; exit 1; }; \
	done
	$(BIN)/python -m pytest -q -n 2

lint: $(STAMP)
	$(BIN)/ruff check .

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py --quick

lab: $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test,notebooks]' > $(VENV)/install-lab.log 2>&1 \
	  || { tail -n 40 $(VENV)/install-lab.log; exit 1; }
	@# jupyter lab refuses to start as root (the usual container user) without --allow-root
	$(BIN)/jupyter lab $$([ "$$(id -u)" -eq 0 ] && echo --allow-root) notebooks/

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .ruff_cache .hypothesis
