# The two commands: `make run` (the cell on the simulator, the two-panel assembly job) and `make test`.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run run-realtime test lint bench results schemas clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[dev]'
	touch $(STAMP)

# The simulated controller in lock-step (it waits for each answer): on a 2-core machine the whole
# cell in real time still misses the EGM watchdog now and then (docs/design.md, EGM loop), and a
# fault mid-job is not what `make run` is for. `make run-realtime` runs it against the clock.
# The gripper's load is identified first if ft has none saved (the robot visits six poses).
JOB ?= assembly
run: $(STAMP)
	$(BIN)/cell up --lockstep --identify --run-job --job $(JOB)

run-realtime: $(STAMP)
	$(BIN)/cell up --identify --run-job --job $(JOB)

test: $(STAMP)
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check schemas services tests bench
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
