# ctgplan: `make demo` flies the default example (log + summary, and its CTG map);
# `make test` runs the tests.
# Both create the virtual environment .venv when it is missing.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO_MISSION ?= missions/examples/city_block.yaml
OUT    ?= out

.PHONY: demo test bench terrain venv clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,bench]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/ctgplan fly $(DEMO_MISSION) --out $(OUT)/demo --overwrite
	$(BIN)/ctgplan ctg-map $(DEMO_MISSION) --out $(OUT)/demo/ctg

# pytest exits 5 when it collected no test: fail loudly instead of passing.
test: $(STAMP)
	@$(BIN)/python -m pytest -q; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: no tests were collected" >&2; exit 1; fi; exit $$rc

bench: $(STAMP)
	mkdir -p bench-results
	$(BIN)/python tests/bench/run.py --out bench-results
	$(BIN)/python tests/bench/planner.py --out bench-results
	$(BIN)/python tests/bench/fly.py --out bench-results

terrain: $(STAMP)
	$(BIN)/python missions/examples/make_terrain.py

clean:
	rm -rf $(OUT) bench-results .pytest_cache .hypothesis
