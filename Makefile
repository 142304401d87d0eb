# Build / test plumbing for sb3-trpo-replay.
#
#   make install   create .venv (only if missing) and install the project, editable, with all extras
#   make test      lint + format check + mypy + pytest (what CI runs, see .ci/run)
#   make train ENV=Hopper-v5 STEPS=1000000 SEED=0
#   make benchmark JOBS=2 [SEEDS="0 1"]     the published suites into docs/benchmarks/results (resumable;
#                                            SEEDS: only those of the suites' seeds)
#   make benchmark-report                    their tables and plots in docs/benchmarks (and the evaluation's, paper8/evaluate.py)
#
# Everything runs through $(VENV)/bin, so no venv needs to be activated.

PYTHON ?= python3
VENV = .venv
BIN = $(VENV)/bin
STAMP = $(VENV)/.installed

# `make train` defaults
ENV ?= Walker2d-v5
STEPS ?= 1000000
SEED ?= 0
# full checkpoints (exact resume with `python -m sb3_trpo_replay resume RUN_DIR`) every SAVE_FREQ steps
SAVE_FREQ ?= 100000

# `make benchmark` settings: the suites of docs/benchmarks (finished runs are skipped, so it resumes)
SUITES ?= core replay ddpg
SEEDS ?=
JOBS ?= 2
RESULTS ?= docs/benchmarks/results

# Extra pytest arguments, e.g. `make test PYTEST_ARGS="-k cli -x"`
PYTEST_ARGS ?=

.PHONY: wheel-check install test lint format type pytest train benchmark benchmark-report constraints clean distclean

install: $(STAMP)

# The stamp is redone whenever the packaging files change. An existing venv is reused
# (only created when $(BIN)/python is missing), the project is always (re)installed editable.
# torch goes first, on its own, so that the pinned CPU build is what satisfies `torch>=...`
# later (see the header of constraints.txt).
$(STAMP): setup.cfg pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -c constraints.txt torch==2.13.0
	$(BIN)/python -m pip install -c constraints.txt -e ".[extra,tests,bench,zoo,box2d,minatar,postgres]"
	touch $@

lint: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

type: install
	$(BIN)/mypy sb3_trpo_replay docs/benchmarks/paper8/evaluate.py docs/benchmarks/paper8/fit.py

pytest: install
	$(BIN)/python -m pytest -n 2 --durations=20 tests $(PYTEST_ARGS)

test: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy sb3_trpo_replay docs/benchmarks/paper8/evaluate.py docs/benchmarks/paper8/fit.py
	$(BIN)/python -m pytest -n 2 --durations=20 tests $(PYTEST_ARGS)

format: install
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

train: install
	$(BIN)/python -m sb3_trpo_replay train --env $(ENV) --n-timesteps $(STEPS) --seed $(SEED) --save-freq $(SAVE_FREQ)

benchmark: install
	$(BIN)/python -m sb3_trpo_replay benchmark run --suite $(SUITES) $(if $(strip $(SEEDS)),--seeds $(SEEDS)) --jobs $(JOBS) --results $(RESULTS)

benchmark-report: install
	$(BIN)/python -m sb3_trpo_replay benchmark report --results $(RESULTS) --out docs/benchmarks
	if [ -d $(RESULTS)/paper8 ]; then $(BIN)/python docs/benchmarks/paper8/evaluate.py --results $(RESULTS) --out docs/benchmarks; fi

# Re-pin constraints.txt to what is installed in the venv now (keeps the comment header).
constraints:
	{ grep '^#' constraints.txt; \
	  $(BIN)/pip freeze --exclude-editable \
	    | grep -viE '^sb3[-_]trpo[-_]replay' \
	    | sed -E 's/^torch==([0-9.]+)\+cpu$$/torch==\1/'; } > constraints.txt.new
	if cmp -s constraints.txt.new constraints.txt; then rm constraints.txt.new; else mv constraints.txt.new constraints.txt; fi

# Build and tool caches; keeps .venv and logs/ (trained agents).
clean:
	rm -rf build dist .eggs *.egg-info .mypy_cache .ruff_cache .pytest_cache .hypothesis
	find . -path ./$(VENV) -prune -o -type d -name __pycache__ -prune -exec rm -rf {} +

# Also removes the venv.
distclean: clean
	rm -rf $(VENV)

# The built wheel in a fresh venv, used from outside the clone (what CI runs after `make test`; see .ci/wheel_check)
wheel-check:
	bash .ci/wheel_check
