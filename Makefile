# ctgplan: `make demo` flies the default example (log + summary, its CTG map, the report);
# `make test` runs the tests.
# Both create the virtual environment .venv when it is missing.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO_MISSION ?= missions/examples/city_block.yaml
OUT    ?= out

.PHONY: demo test test-fast lint typecheck docs bench terrain venv clean browser

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,lint,bench,dask,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/ctgplan fly $(DEMO_MISSION) --out $(OUT)/demo --overwrite
	$(BIN)/ctgplan ctg-map $(DEMO_MISSION) --out $(OUT)/demo/ctg --overwrite
	$(BIN)/ctgplan report $(OUT)/demo --out $(OUT)/demo/report --overwrite

# The report test opens a report in headless Chromium (Debian's package): install it
# where it is missing and we may; otherwise that one test is skipped and says why.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	(command -v apt-get >/dev/null 2>&1 && (apt-get install -y -q chromium >/dev/null 2>&1 || \
	 (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -q chromium >/dev/null 2>&1))) || \
	echo "make test: chromium not installed; the browser test will be skipped" >&2

# pytest exits 5 when it collected no test: fail loudly instead of passing.
# -n auto: one pytest-xdist worker per core (the example flights are flown once and shared).
test: $(STAMP) browser
	@$(BIN)/python -m pytest -q -n auto --dist worksteal; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test: no tests were collected" >&2; exit 1; fi; exit $$rc

# What to run while working: everything but the closed-loop flights, batches and reports.
test-fast: $(STAMP)
	@$(BIN)/python -m pytest -q -n auto tests/missions tests/terrain tests/planner \
	  tests/cli/test_validate_cli.py tests/cli/test_mutated_missions.py tests/test_readme.py; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "make test-fast: no tests were collected" >&2; exit 1; fi; exit $$rc

# ruff and mypy (both configured in pyproject.toml): clean, and kept clean.
lint: $(STAMP) typecheck
	$(BIN)/ruff check .

# mypy through .lint/ctgplan -> the repository root (the package maps ctgplan.<sub> to the
# top-level folders, which mypy cannot follow through the editable install).
typecheck: $(STAMP)
	@mkdir -p .lint && ln -sfn .. .lint/ctgplan
	$(BIN)/mypy -p ctgplan.cli -p ctgplan.planner -p ctgplan.missions -p ctgplan.terrain -p ctgplan.reports

# The documentation site into site/: offline, warnings are errors; the reference pages are
# generated from the code at build time (docs/gen_reference.py).
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true $(BIN)/mkdocs build --strict --quiet

bench: $(STAMP)
	mkdir -p bench-results
	$(BIN)/python tests/bench/run.py --out bench-results
	$(BIN)/python tests/bench/planner.py --out bench-results
	$(BIN)/python tests/bench/fly.py --out bench-results
	$(BIN)/python tests/bench/batch.py --out bench-results
	$(BIN)/python tests/bench/startup.py --out bench-results
	$(BIN)/python tests/bench/comparison.py --out bench-results
	$(BIN)/python tests/bench/city.py --out bench-results
	$(BIN)/python tests/bench/speed.py --out bench-results
	$(BIN)/python tests/bench/table.py --results bench-results

terrain: $(STAMP)
	$(BIN)/python missions/examples/make_terrain.py

clean:
	rm -rf $(OUT) bench-results site .pytest_cache .hypothesis
