# radhar's front door. `make help` lists the targets.
SHELL := bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

VENV   := .venv
PY     := $(VENV)/bin/python
BIN    := $(VENV)/bin
# Real maps and logs made by others, read in place (never copied into the repo).
export RADHAR_DATA ?= $(abspath ../shared/data)
# Randomized tests: count and seed (`make test-random CASES=20000 SEED=7`).
CASES ?= 20000
SEED  ?= 2012
BENCH_OUT ?= bench-results
# The browser test of radhar drive runs Debian's chromium (a test tool's own download fails).
CHROMIUM ?= /usr/bin/chromium
APT_GET  ?= apt-get
SCENARIO ?=

RUST_SOURCES := $(shell find crates bindings/python/src -name '*.rs') Cargo.toml Cargo.lock \
                crates/radhar/Cargo.toml bindings/python/Cargo.toml bindings/python/pyproject.toml

.PHONY: help setup develop test lint test-rust test-python test-random test-fuzz test-aarch64 bench bench-rust peers browser drive sim clean

help: ## Show this help
	@echo "radhar: semi-autonomous wheelchair navigation"
	@echo
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-12s %s\n", $$1, $$2}'

$(VENV)/.tools: requirements-dev.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements-dev.txt
	touch $@

$(VENV)/.built: $(VENV)/.tools $(RUST_SOURCES)
	cd bindings/python && VIRTUAL_ENV=$(abspath $(VENV)) ../../$(BIN)/maturin develop --release --quiet
	touch $@

setup: $(VENV)/.tools ## Create the Python venv with the build and test tools

develop: $(VENV)/.built ## Build the Rust core and install the Python package into .venv

test: develop lint test-rust test-python ## Set everything up, then run every check (CI runs this)

lint: develop ## cargo fmt --check, clippy -D warnings, ruff, mypy, the stubs against the built module
	cargo fmt --all --check
	cargo clippy --workspace --all-targets --quiet -- -D warnings
	$(BIN)/ruff check bindings/python
	$(BIN)/ruff format --check bindings/python
	cd bindings/python && ../../$(PY) -m mypy
	$(PY) -m mypy.stubtest radhar._core

test-rust: ## cargo test of the core (unit, randomized, doc tests)
	cargo test -p radhar --quiet

test-python: develop browser ## pytest of the Python package (the browser test in headless chromium)
	RADHAR_CHROMIUM=$(CHROMIUM) $(BIN)/pytest -q bindings/python/tests

browser: ## Install Debian's chromium for the browser test of radhar drive (RADHAR_NO_BROWSER=1 skips it)
	@if [ "$${RADHAR_NO_BROWSER:-}" = 1 ] || [ -x "$(CHROMIUM)" ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ]; then apt="$(APT_GET)"; elif command -v sudo >/dev/null; then apt="sudo -n $(APT_GET)"; else apt=""; fi; \
	if [ -n "$$apt" ] && command -v $(APT_GET) >/dev/null; then \
	  echo "radhar: installing Debian's chromium for the browser test"; \
	  ($$apt update -qq && DEBIAN_FRONTEND=noninteractive $$apt install -y -qq chromium >/dev/null) \
	    || { echo "radhar: apt-get could not install chromium; the browser test needs it (RADHAR_NO_BROWSER=1 skips it)" >&2; exit 1; }; \
	else \
	  echo "radhar: $(CHROMIUM) is missing and apt-get is not available (not root, no sudo): install chromium, or set RADHAR_NO_BROWSER=1 to skip the browser test" >&2; exit 1; \
	fi

drive: develop ## Drive the simulated chair yourself in the browser (radhar drive; SCENARIO=doorway)
	$(BIN)/radhar drive $(SCENARIO)

sim: ## Deprecated alias of make drive (removed in the next release)
	@echo "radhar: warning: 'make sim' is deprecated and will be removed in the next release; use 'make drive'" >&2
	@$(MAKE) --no-print-directory drive

test-random: ## The randomized tests (table vs reference, safety limiter, haptic overrule) with CASES and SEED
	RADHAR_TEST_CASES=$(CASES) RADHAR_TEST_SEED=$(SEED) cargo test -p radhar --release --test collision_reference --test limiter_safety --test haptic_overrule -- --nocapture

# Fuzz-style tests of every reader: malformed inputs from SEED, FUZZ_CASES per reader
# (make test runs 200 each within test-python).
FUZZ_CASES ?= 10000
test-fuzz: develop ## Every reader fed FUZZ_CASES (10000) seeded malformed inputs (SEED): no panic, traceback or hang
	RADHAR_FUZZ_CASES=$(FUZZ_CASES) RADHAR_FUZZ_SEED=$(SEED) $(BIN)/pytest -q -s bindings/python/tests/test_fuzz.py

# The core cross-built for 64-bit ARM (wheelchair boards) and its tests run under
# Debian's qemu-user: there only the portable kernel path exists.
AARCH64 := aarch64-unknown-linux-gnu
test-aarch64: ## Build the core for aarch64 and run its tests under qemu-user (installs the cross tools with apt-get and rustup)
	@if ! command -v aarch64-linux-gnu-gcc >/dev/null || ! command -v qemu-aarch64 >/dev/null; then \
	  if [ "$$(id -u)" = 0 ]; then apt="$(APT_GET)"; elif command -v sudo >/dev/null; then apt="sudo -n $(APT_GET)"; else apt=""; fi; \
	  [ -n "$$apt" ] || { echo "radhar: install gcc-aarch64-linux-gnu, libc6-dev-arm64-cross and qemu-user (not root, no sudo)" >&2; exit 1; }; \
	  ($$apt update -qq && DEBIAN_FRONTEND=noninteractive $$apt install -y -qq gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user >/dev/null) \
	    || { echo "radhar: apt-get could not install the aarch64 cross tools" >&2; exit 1; }; \
	fi
	rustup target add $(AARCH64)
	CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc \
	CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64 -L /usr/aarch64-linux-gnu" \
	  cargo test -p radhar --release --target $(AARCH64) --quiet

peers: ## Install the benchmark's peer (MRPT, Debian's libmrpt-nav-dev) if possible
	@if ! dpkg -s libmrpt-nav-dev >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get update -qq && apt-get install -y -qq libmrpt-nav-dev cmake g++ >/dev/null) \
	      || echo "radhar: could not install libmrpt-nav-dev; the benchmark runs without its peer"; \
	  else echo "radhar: libmrpt-nav-dev is not installed; the benchmark runs without its peer"; fi; \
	fi

bench: develop peers ## Set everything up, then run the main job (radhar bench: the benchmark of assistance), then bench collision, sim, recognition, tick, ros
	$(BIN)/radhar bench --out $(BENCH_OUT) --force
	$(BIN)/radhar bench collision --out $(BENCH_OUT) --force
	$(BIN)/radhar bench sim --out $(BENCH_OUT) --force
	$(BIN)/radhar bench recognition --out $(BENCH_OUT) --force
	$(BIN)/radhar bench tick --out $(BENCH_OUT) --force
	$(BIN)/radhar bench ros --out $(BENCH_OUT) --force

bench-rust: ## Criterion benchmarks of the core's kernels and of the simulator's phases
	cargo bench -p radhar --bench collision
	cargo bench -p radhar --bench sim

clean: ## Remove build outputs and the venv
	cargo clean
	rm -rf $(VENV) $(BENCH_OUT) .cache
