# The two commands: `make run` (the cell on the simulator, the two-panel assembly job) and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run run-lockstep run-realtime test lint bench results schemas clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

# The simulated controller never waits, as a real IRC5: a packet every 4 ms on the wall clock
# (bench/realtime.py --scenario job: 19 of 20 two-panel jobs on 2 cores, 0 watchdog trips).
# `make run-lockstep` has it wait for each answer instead: reproducible robot time, what the
# tests and the cycle-time benches use. The gripper's load is identified first if ft has none
# saved (the robot visits six poses).
JOB ?= assembly
run: $(STAMP)
	$(BIN)/cell up --identify --run-job --job $(JOB)

run-lockstep: $(STAMP)
	$(BIN)/cell up --lockstep --identify --run-job --job $(JOB)

run-realtime: run

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check schemas services tests bench
	$(BIN)/lint-imports
	$(BIN)/mypy schemas services

bench: $(STAMP)
	$(BIN)/python bench/loop_latency.py

# docs/results.md and its plots: seed §6 reproduced on the lock-step simulator (20 rounds, ~40 min on 2 cores)
# and the fault campaign; `bench/results.py` alone redraws the page from the JSON.
results: $(STAMP)
	$(BIN)/python -m bench.assembly --out docs/bench/assembly.json
	$(BIN)/python -m bench.faults --out docs/bench/faults.json
	$(BIN)/python -m bench.results

schemas: $(STAMP)
	$(BIN)/python -m schemas.export docs/schemas

clean:
	rm -rf $(VENV)
