# The two set-up commands of README.md:
#   make demo   install what is missing, then run the main job on shipped data
#   make test   install what is missing, then run every test (ctest + pytest)
# Other targets: make fuzz [FUZZ_SECONDS=60] (every fuzz target), make bench (benchmarks, side
# by side with peers), make clean.

PY      := .venv/bin/python
CPP_BUILD := build/cpp
PY_BUILD  := build/python

.PHONY: demo test setup setup-test setup-bench cpp-build cpp-test py-install py-test fuzz fuzz-smoke bench clean

demo: setup py-install
	$(PY) -m motionrecon demo --out build/demo

test: setup-test cpp-test py-test fuzz-smoke

setup:
	@scripts/setup.sh

setup-test:
	@scripts/setup.sh test

setup-bench:
	@scripts/setup.sh bench

$(CPP_BUILD)/build.ninja:
	cmake -S . -B $(CPP_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release

cpp-build: $(CPP_BUILD)/build.ninja
	cmake --build $(CPP_BUILD)

cpp-test: cpp-build
	ctest --test-dir $(CPP_BUILD) --output-on-failure -j2

# No build isolation: the build uses .venv's pybind11 and scikit-build-core,
# and an unchanged tree reinstalls in about a second.
py-install:
	@echo "py-install: building the C++ core and the Python module into .venv (about a minute the first time)"
	$(PY) -m pip install -q --no-build-isolation -Cbuild-dir=$(PY_BUILD) .

py-test: py-install
	$(PY) -m pytest

# Every fuzz target for FUZZ_SECONDS each (docs/fuzzing.md); fuzz-smoke: the short run of make test.
FUZZ_SECONDS ?= 60
fuzz: setup-test py-install
	scripts/fuzz.sh $(FUZZ_SECONDS)

fuzz-smoke: py-install
	scripts/fuzz.sh --smoke

bench: setup-bench cpp-build py-install
	$(PY) benchmarks/run_fk_benchmarks.py --build-dir $(CPP_BUILD)
	$(PY) benchmarks/run_solver_benchmarks.py --build-dir $(CPP_BUILD)
	$(PY) benchmarks/run_mba_benchmarks.py --build-dir $(CPP_BUILD)
	$(PY) benchmarks/run_pipeline_benchmarks.py
	$(PY) benchmarks/run_cli_benchmarks.py

clean:
	rm -rf build
