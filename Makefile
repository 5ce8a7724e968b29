# The two commands of the README:
#   make quickstart   bootstrap .venv, build stlc and the Python module, check and explain
#                     the paper's tasks, evaluate a trace, learn PandaReach with AL-STL
#   make test         everything CI runs: format, lints, type checks, Rust and Python tests
#
# CARGO_TARGET_DIR may point outside the clone (CI caches it there).

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
TARGET_DIR := $(or $(CARGO_TARGET_DIR),target)
TASKS := $(wildcard tasks/*.task)

.PHONY: results results-page quickstart test venv build develop bench bench-robustness fuzz

# The virtualenv, with every pinned Python dependency (python/requirements.txt).
$(VENV)/.installed: python/requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r python/requirements.txt
	grep '^# no-deps:' python/requirements.txt | sed 's/^# no-deps: *//' | \
		xargs -r $(PY) -m pip install --quiet --disable-pip-version-check --no-deps
	touch $@

venv: $(VENV)/.installed

# The release binary on the virtualenv's PATH as .venv/bin/stlc.
build: venv
	cargo build --release --locked -p stlc-cli
	install -m 755 $(TARGET_DIR)/release/stlc $(VENV)/bin/stlc

# The Python module, installed in develop mode.
develop: venv
	VIRTUAL_ENV=$(abspath $(VENV)) PATH=$(abspath $(VENV))/bin:$$PATH \
		$(VENV)/bin/maturin develop --release --locked -m python/Cargo.toml

quickstart: build develop
	@echo "== stlc check: the paper's tasks"
	$(VENV)/bin/stlc check $(TASKS)
	@echo
	@echo "== stlc show tasks/panda_reach.task (the quick-start task)"
	$(VENV)/bin/stlc show tasks/panda_reach.task
	@echo
	@echo "== stlc eval: each spec's robustness on a recorded trace"
	$(VENV)/bin/stlc eval tasks/panda_reach.task --trace tests/fixtures/traces/reach.csv
	@echo
	@echo "== the same from Python"
	$(PY) -c 'import numpy as np, stlc; d = np.array([1.0, 0.5, 0.1, 0.05]); print("rho =", stlc.robustness("eventually (d <= 0.2)", {"d": d}))'
	@echo
	@echo "== a mistake, as stlc check reports it"
	-$(VENV)/bin/stlc check tests/fixtures/diagnostics/18_unknown_obs_field.task
	@echo
	@echo "== stlc run: AL-STL on the quick-start task (PandaReach-v3, 5 demos, 10k steps, 2-4 minutes)"
	rm -rf runs/quickstart
	$(VENV)/bin/stlc run tasks/panda_reach.task --set learn.timesteps=10000 --out runs/quickstart
	@echo
	@echo "== the report: runs/quickstart/report.md (plots in runs/quickstart/plots/)"
	$(PY) -c 'import json; s = json.load(open("runs/quickstart/summary.json")); print({k: s[k] for k in ("success_rate", "spec_satisfaction", "episodes", "timesteps", "wall_s")})'

# pytest --durations lists the slowest tests, so that what fills the 25-minute budget of
# `make test` is visible in every run.
test: build develop
	cargo fmt --all -- --check
	cargo clippy --locked --workspace --all-targets -- -D warnings
	cargo test --locked --workspace
	$(VENV)/bin/stlc check $(TASKS)
	$(VENV)/bin/stlc fmt --check $(TASKS)
	$(VENV)/bin/ruff check python tests/python tests/lsp benches
	$(VENV)/bin/ruff format --check python tests/python tests/lsp benches
	$(VENV)/bin/mypy python/stlc tests/python --ignore-missing-imports
	$(PY) -m pytest -q -p no:cacheprovider --durations=15 tests/python
	$(PY) -m pytest -q -p no:cacheprovider tests/lsp

# The sweeps of docs/results.md (every variant × 5 seeds; hours on 2 cores, see the
# header of benches/sweeps.sh), then its tables and plots rebuilt from their sweep.json.
# A killed `make results` goes on where it stopped. One sweep: benches/sweeps.sh NAME.
results: build develop
	benches/sweeps.sh

# Only the tables and plots, from the sweep.json files already there.
results-page:
	$(PY) benches/results_page.py sweeps/results

bench:
	cargo bench -p stlc-compiler --bench check

# stlc vs sentil vs RTAMT, one core; about 10 s. Writes docs/performance.{json,png}.
bench-robustness: develop
	$(PY) benches/robustness.py

# Needs nightly and cargo-fuzz; not part of CI. A minute per target.
FUZZ_TARGETS ?= check formula trace lsp_framing
fuzz:
	cd compiler && for t in $(FUZZ_TARGETS); do cargo +nightly fuzz run $$t -- -max_total_time=60 || exit 1; done
