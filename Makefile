# One command means the same everywhere: the README, CI (.ci/run) and developers call these.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
RESULTS ?= results

# Torch on a 2-core machine: one thread, or training times swing by 10x.
export OMP_NUM_THREADS := 1
# Headless rendering everywhere.
export MPLBACKEND := Agg
export SDL_VIDEODRIVER := dummy

.PHONY: install demo test lint type docs bench mutation clean

install: $(STAMP)

# torch==2.13.0 first: it is a CPU build on local disk here; any other torch
# (asked for by stable-baselines3) would pull a multi-GB CUDA build.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e ".[viz,rl,distributed,dev,bench,docs]"
	touch $(STAMP)

# A reduced evaluation: every experiment at 5 trials per condition, under each of the five
# noise models of the pre-registered family (about 6 minutes).
demo: install
	$(BIN)/formation-env evaluate --experiment all --trials 5 --workers 2 --sweep noise --no-videos --out $(RESULTS)
	@echo "reports: $(RESULTS)/*/report.md"

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

type: install
	$(BIN)/mypy formation_env

test: install lint type
	$(BIN)/python -m pytest

# The documentation site (docs/, mkdocs.yml) into site/; strict: a broken link or
# reference, or a warning of any kind, fails the build (about 7 s).
docs: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

bench: install
	$(BIN)/python benchmarks/bench_graph.py
	$(BIN)/python benchmarks/bench_env.py
	$(BIN)/python benchmarks/bench_vector.py
	$(BIN)/python benchmarks/bench_allocation.py
	$(BIN)/python benchmarks/bench_diagnosis.py
	$(BIN)/python benchmarks/bench_reassignment.py

# Mutation testing of the modules that decide results ([tool.mutmut] in
# pyproject.toml); long (hours on two cores), resumable, not part of `test`.
mutation: install
	$(BIN)/python .ci/mutation.py --max-children 2

clean:
	rm -rf $(VENV) $(RESULTS) site .pytest_cache .mypy_cache .ruff_cache .hypothesis mutants .mutation
