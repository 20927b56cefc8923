# Every target bootstraps what it needs: a .venv from the system Python, the
# package in editable mode with its test extras, and the navigator in release mode.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
CARGO ?= cargo
NAV_BIN := nav/target/release/orthonav
KERNELS := kernels/target/release/libhil_kernels.so

.PHONY: all venv nav kernels test test-py test-nav test-load lint demo bench mutants fuzz fuzz-parsers soak clean

all: test

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The emitter's writer at an absolute instant without Python's lock (emulators/pacewrite.py).
PACE_SO := emulators/_pace_write.so
$(PACE_SO): emulators/pace_write.c
	$(CC) -O2 -shared -fPIC -Wall -Wextra -o $@ $<

venv: $(STAMP) $(PACE_SO)

nav: $(NAV_BIN) $(KERNELS)

# The harness's compiled ray caster (harness/kernel.py loads it; without it numpy does the work).
kernels: $(KERNELS)

$(KERNELS): $(shell find kernels/src -name '*.rs' 2>/dev/null) kernels/Cargo.toml
	cd kernels && $(CARGO) build --release --locked 2>&1 | tail -n 3
	@test -f $(KERNELS)

$(NAV_BIN): $(shell find nav/src nav/benches -name '*.rs' 2>/dev/null) nav/Cargo.toml
	cd nav && $(CARGO) build --release --locked 2>&1 | tail -n 3
	@test -x $(NAV_BIN)

lint: venv
	$(PY) -m ruff check harness emulators examples tests tools
	$(PY) tools/cite_docs.py --check
	cd nav && $(CARGO) fmt --check
	cd nav && $(CARGO) clippy --release --locked --all-targets --features bench -- -D warnings
	cd kernels && $(CARGO) fmt --check
	cd kernels && $(CARGO) clippy --release --locked --all-targets -- -D warnings

# Beside pytest under `make -j2` the jobserver's descriptors are not passed on, and rustdoc
# warns of the MAKEFLAGS that still name them: cargo keeps its own parallelism instead.
test-nav: nav
	cd nav && MAKEFLAGS= $(CARGO) test --release --locked

# In parallel, a worker per core and one more: a part of the suite waits on the wall (real-time
# flights, time-outs), which the extra worker fills. A file's tests stay on one worker (module
# fixtures fly once).
PYTEST_WORKERS ?= $(shell echo $$(( $$(nproc 2>/dev/null || echo 1) + 1 )))
test-py: venv nav
	HIL_KERNEL=require $(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile

# The environment and the programs side by side (pip mostly waits on downloads while cargo
# compiles), the lints, then the Rust tests beside the Python suite for the same reason.
test:
	$(MAKE) --no-print-directory -j2 --output-sync=line venv nav
	$(MAKE) --no-print-directory lint
	$(MAKE) --no-print-directory -j2 --output-sync=line test-nav test-py

# The same Python suite with every core kept busy, as on a shared CI machine.
test-load: venv nav
	HIL_KERNEL=require $(PY) tools/load.py -- $(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile

# The main job: fly the office loop with the reference navigator in lockstep, print the verdict
# and the paths of the report, the PNG and the MCAP recording.
demo: venv nav
	$(VENV)/bin/hil run fixtures/scenarios/office_loop.toml --mode lockstep --out runs/demo

# Every figure of docs/BENCHMARKS.md in one run, plus the benchmark tests' printed figures.
bench: venv nav
	$(PY) -m pytest -q -m benchmark -s
	$(PY) tools/bench.py

# Realistic bugs patched into scratch copies of the navigator, each proved to be the mutant (its
# binary's hash), its cargo test run, and flown through the acceptance battery until a run the
# reference passes fails a criterion judged against the truth: every one must be caught
# (docs/MUTANTS.md).
mutants: venv nav
	$(PY) tests/mutants/run.py

# A hundred lockstep flights ending every way a run can end; nothing may build up.
soak: venv nav
	$(PY) tools/soak.py --runs 100

# Generated buildings and missions flown in lockstep on every core; the first failure shrunk to a
# scenario file in runs/fuzz/failures, failures kept in runs/fuzz/examples (docs/FUZZ.md).
FUZZ_BUDGET ?= 200
FUZZ_SEED ?= 0
fuzz: venv nav
	$(VENV)/bin/hil fuzz --budget $(FUZZ_BUDGET) --seed $(FUZZ_SEED) --out runs/fuzz

# Every parser of the navigator (SCIP replies and streams, MAVLink input, mission and config
# files) fed 10^7 mutated inputs from the corpus in nav/fuzz/corpus; a panic fails the job.
fuzz-parsers:
	cd nav && $(CARGO) build --release --locked --example fuzz_parsers
	cd nav && ./target/release/examples/fuzz_parsers all 10000000 1

clean:
	rm -rf $(VENV) nav/target kernels/target $(PACE_SO)
