# hx: `make run` and `make test` are the quickstart; both install into .venv when they must.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TORCH_VERSION := 2.13.0
TORCH  := torch==$(TORCH_VERSION)

.PHONY: install run test test-fast bench ui ui-shot server lint clean check-install

# Python writes a module's bytecode (.pyc) the first time a process imports it and later processes read
# it; an environment with PYTHONDONTWRITEBYTECODE set (some containers set it) would have each of the
# hundreds of processes a test run starts compile torch's and MLflow's modules again (imports 13 s of
# CPU against 7 s). Empty is off, for every command below and the processes they start.
export PYTHONDONTWRITEBYTECODE :=

install: $(STAMP)

# One resolve with uv (`uv==0.13.15`, bootstrapped with the venv's own pip): torch pinned to 2.13.0 and the
# extras, unpacked in parallel. uv reads no pip configuration, so the wheel folders pip is configured with
# (`pip config get global.find-links`: on this workplace's machines the CPU build of torch 2.13.0 lies there)
# are handed to it; without them torch==2.13.0 would come from PyPI, on Linux a multi-GB CUDA build.
# No bytecode is compiled here (uv's --compile-bytecode took about 45 s of a fresh install's 52 on 2 cores,
# most of it for modules no command imports): Python writes each module's .pyc the first time a process
# imports it (below). The check after it names the torch that was installed. WHEELS is expanded only when
# the venv is (re)made, so other targets start no pip to read it.
UV     := uv==0.13.15
EXTRAS := dev,mujoco,robotics,video,cluster,ray,server,tune
WHEELS  = $(shell $(PYTHON) -m pip config get global.find-links 2>/dev/null)
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check $(UV)
	$(BIN)/uv pip install --quiet --python $(BIN)/python $(addprefix --find-links ,$(WHEELS)) \
		$(TORCH) -e '.[$(EXTRAS)]'
	$(BIN)/python -c "import torch; assert torch.__version__.startswith('$(TORCH_VERSION)'), torch.__version__"
	touch $(STAMP)

run: install
	$(BIN)/hx-run $(ARGS)

# One worker per core, each file on one worker; one thread per worker (OMP_NUM_THREADS=1 unless
# set), since the workers already fill the cores. PYTEST_ARGS="-n 0 -k name" for a single process.
PYTEST_ARGS ?= -n auto --dist loadfile
test: install
	OMP_NUM_THREADS=$${OMP_NUM_THREADS:-1} $(BIN)/python -m pytest $(PYTEST_ARGS)

# The fast tier: every test that does not start a real job, server or notebook (tests/conftest.py
# marks the others slow); a few minutes. `make test` is the whole suite, what CI runs.
test-fast: install
	OMP_NUM_THREADS=$${OMP_NUM_THREADS:-1} $(BIN)/python -m pytest $(PYTEST_ARGS) -m "not slow"

# The benchmark suite (benchmarks/, issue 7): one process, every figure a ratio against a reference
# measured in the same run; writes benchmarks/results.json and prints a table. ARGS=--quick: seconds.
bench: install
	$(BIN)/python -m benchmarks.run $(ARGS)

# ruff over the code (pycodestyle, pyflakes, bugbear, pyupgrade, ruff's rules, import order, a complexity bound:
# [tool.ruff.lint]) and mypy over hx/ ([tool.mypy]); both from the dev extra. CI runs it first.
lint: install
	$(BIN)/ruff check hx benchmarks hydra_plugins tests
	$(BIN)/mypy

# The MLflow UI over the default store (sqlite:///<this directory>/mlflow.db), on loopback only, without
# MLflow 3's server jobs (GenAI scorers, which hx has none of; they start ten huey worker processes).
ui: install
	$(BIN)/python -c "import mlflow.server" 2>/dev/null || $(BIN)/python -m pip install --quiet -e '.[ui]'
	MLFLOW_SERVER_ENABLE_JOB_EXECUTION=false $(BIN)/mlflow ui --backend-store-uri sqlite:///$(CURDIR)/mlflow.db --host 127.0.0.1 --port 5000

# docs/ui_grouped_by_method.png, the runs table of a smoke sweep grouped by method (docs/ui_shot.py: a
# temporary store, `mlflow ui` on a free port, headless chromium). Installs the UI server and Debian's
# chromium when they are missing (apt-get, as root or through sudo); a few minutes.
ui-shot: install
	$(BIN)/python -c "import mlflow.server" 2>/dev/null || $(BIN)/python -m pip install --quiet -e '.[ui]'
	command -v chromium >/dev/null || { [ "$$(id -u)" = 0 ] || sudo=sudo; $$sudo apt-get update -qq && \
	    $$sudo apt-get install -y -qq chromium; }
	PATH="$(CURDIR)/$(BIN):$$PATH" OMP_NUM_THREADS=1 $(BIN)/python docs/ui_shot.py $(ARGS)

# MLflow on PostgreSQL with served artifacts (hx/store/server.py, docs/tracking.md); data in ./hx-server.
# ARGS="--host 0.0.0.0 --port 5000" for a cluster's nodes. Prints the tracking.uri to pass to hx-run.
server: install
	$(BIN)/hx-server $(ARGS)

# A user's install, not the development one (not part of `make test`; minutes): a fresh venv in a
# temporary directory, the CPU torch, then `pip install .` with no extras, and the chain's smoke run
# into a temporary MLflow store; env=halfcheetah must stop with its install hint. Nothing in .venv is used or changed.
check-install:
	@set -e; tmp=$$(mktemp -d); trap 'rm -rf "$$tmp"' EXIT; start=$$(date +%s); \
	$(PYTHON) -m venv "$$tmp/venv"; \
	"$$tmp/venv/bin/python" -m pip install --quiet --upgrade pip; \
	"$$tmp/venv/bin/python" -m pip install --quiet $(TORCH); \
	"$$tmp/venv/bin/python" -m pip install --quiet '$(CURDIR)'; \
	if "$$tmp/venv/bin/python" -c "import mujoco" 2>/dev/null; then echo "check-install: mujoco came with the base install" >&2; exit 1; fi; \
	cd "$$tmp" && MLFLOW_TRACKING_URI= "$$tmp/venv/bin/hx-run" env=chain method=ours scale=smoke \
	    hydra.run.dir="$$tmp/run" tracking.uri="sqlite:///$$tmp/mlflow.db"; \
	if "$$tmp/venv/bin/hx-run" env=halfcheetah scale=smoke hydra.run.dir="$$tmp/run2" 2>"$$tmp/err"; then exit 1; fi; \
	grep -F "env=halfcheetah needs mujoco: pip install 'hx[mujoco]'" "$$tmp/err"; \
	echo "check-install: passed in $$(( $$(date +%s) - start )) s"

clean:
	rm -rf outputs multirun .pytest_cache
