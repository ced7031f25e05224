# hx: `make run` and `make test` are the quickstart; both install into .venv when they must.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
TORCH  := torch==2.13.0

.PHONY: install run test bench ui server lint clean

install: $(STAMP)

# torch first: 2.13.0 is a CPU build on this machine's disk; an unpinned torch pulled in by a
# dependency would download a multi-GB CUDA build instead.
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet $(TORCH)
	$(BIN)/python -m pip install --quiet -e '.[dev,robotics,cluster,ray,server]'
	touch $(STAMP)

run: install
	$(BIN)/hx-run $(ARGS)

test: install
	$(BIN)/python -m pytest $(PYTEST_ARGS)

# The benchmark suite (benchmarks/, issue 7): one process, every figure a ratio against a reference
# measured in the same run; writes benchmarks/results.json and prints a table. ARGS=--quick: seconds.
bench: install
	$(BIN)/python -m benchmarks.run $(ARGS)

# The MLflow UI over the default store (sqlite:///<this directory>/mlflow.db), on loopback only.
ui: install
	$(BIN)/python -c "import mlflow.server" 2>/dev/null || $(BIN)/python -m pip install --quiet -e '.[ui]'
	$(BIN)/mlflow ui --backend-store-uri sqlite:///$(CURDIR)/mlflow.db --host 127.0.0.1 --port 5000

# MLflow on PostgreSQL with served artifacts (hx/server.py, docs/tracking.md); data in ./hx-server.
# ARGS="--host 0.0.0.0 --port 5000" for a cluster's nodes. Prints the tracking.uri to pass to hx-run.
server: install
	$(BIN)/hx-server $(ARGS)

clean:
	rm -rf outputs multirun .pytest_cache
