# The two set-up commands of README.md:
#   make demo   install what is missing, then run the main job on shipped data
#   make test   install what is missing, then run every test (ctest + pytest)
# Other targets: make lint (ruff and clang-format check the tracked files; make test runs it
# first), make format (fixes what they can), make fuzz [FUZZ_SECONDS=60] (every fuzz target),
# make bench (benchmarks, side by side with peers), make clean.

PY      := .venv/bin/python
CPP_BUILD := build/cpp
PY_BUILD  := build/python
# The pinned linters (requirements-lint.txt) and what they check: every tracked file of theirs.
RUFF         := .venv/bin/ruff
CLANG_FORMAT := .venv/bin/clang-format
PY_FILES     = git ls-files -z '*.py' '*.pyi'
CXX_FILES    = git ls-files -z '*.h' '*.cc'

.PHONY: demo test setup setup-test setup-lint setup-bench lint lint-check format cpp-build cpp-test py-install py-test fuzz fuzz-smoke bench clean

demo: setup py-install
	$(PY) -m motionrecon demo --out build/demo

test: setup-test lint-check cpp-test py-test fuzz-smoke

setup:
	@scripts/setup.sh

setup-test:
	@scripts/setup.sh test

setup-lint:
	@scripts/setup.sh lint

setup-bench:
	@scripts/setup.sh bench

# ruff check with the rules of pyproject.toml (no ruff format: CONTRIBUTING.md) and clang-format
# with .clang-format, changing nothing; make format applies their fixes.
lint: setup-lint lint-check

lint-check:
	$(PY_FILES) | xargs -0 $(RUFF) check --force-exclude --no-cache
	$(CXX_FILES) | xargs -0 $(CLANG_FORMAT) --dry-run --Werror
	@echo "lint: ruff and clang-format found nothing"

format: setup-lint
	$(PY_FILES) | xargs -0 $(RUFF) check --force-exclude --no-cache --fix
	$(CXX_FILES) | xargs -0 $(CLANG_FORMAT) -i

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
	$(PY) benchmarks/run_batch_benchmarks.py
	$(PY) benchmarks/profiles_benchmark.py

clean:
	rm -rf build
