# The two commands of the README:
#   make quickstart   bootstrap .venv, build stlc, check and explain the paper's tasks
#   make test         everything CI runs: format, lints, Rust tests
#
# CARGO_TARGET_DIR may point outside the clone (CI caches it there).

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
TARGET_DIR := $(or $(CARGO_TARGET_DIR),target)
TASKS := $(wildcard tasks/*.task)

.PHONY: quickstart test venv build bench fuzz

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)

venv: $(VENV)/bin/python

# Builds the release binary and puts it on the virtualenv's PATH as .venv/bin/stlc.
build: venv
	cargo build --release --locked -p stlc-compiler
	install -m 755 $(TARGET_DIR)/release/stlc $(VENV)/bin/stlc

quickstart: build
	@echo "== stlc check: the paper's tasks"
	$(VENV)/bin/stlc check $(TASKS)
	@echo
	@echo "== stlc show tasks/panda_reach.task (the quick-start task)"
	$(VENV)/bin/stlc show tasks/panda_reach.task
	@echo
	@echo "== a mistake, as stlc check reports it"
	-$(VENV)/bin/stlc check tests/fixtures/diagnostics/18_unknown_obs_field.task

test: venv
	cargo fmt --all -- --check
	cargo clippy --locked --workspace --all-targets -- -D warnings
	cargo test --locked --workspace
	cargo build --release --locked -p stlc-compiler
	install -m 755 $(TARGET_DIR)/release/stlc $(VENV)/bin/stlc
	$(VENV)/bin/stlc check $(TASKS)
	$(VENV)/bin/pip install --quiet -r python/requirements.txt
	$(VENV)/bin/python -m pytest tests/lsp

bench:
	cargo bench -p stlc-compiler --bench check

# Needs nightly and cargo-fuzz; not part of CI.
fuzz:
	cd compiler && cargo +nightly fuzz run check -- -max_total_time=60
