# make setup: install everything (idempotent, quick when nothing changed)
# make demo:  setup + the main job on bundled defaults
# make test:  setup + pytest + the C++ tests (ctest)
# make bench: setup + the speed benchmark
# make regress / make regress-bless: the regression suite; rewrite its goldens
# make tables: the paper's four experiments (K = 200), their figures and docs/experiments.md's tables, resumable
# make sanitize: ASan + UBSan build, its tests, libFuzzer harnesses, a Python smoke run

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
BUILD := build/py

# Debian 12 packages: the toolchain, the C++ libraries, and WordNet's data.
APT_PACKAGES := build-essential cmake python3-dev python3-venv \
  libbox2d-dev libfcl-dev libompl-dev libeigen3-dev nlohmann-json3-dev libgtest-dev \
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev libpng-dev libjemalloc-dev libssl-dev \
  wordnet-base wordnet-sense-index

# Python packages (ray: the optional backend, langrrt[ray], so that its tests run); torch pinned to the CPU build (an unpinned torch pulls a CUDA build of GBs).
PY_PACKAGES := torch==2.13.0 numpy nltk tqdm pytest hypothesis box2d==2.3.10 pillow \
  pybind11 scikit-build-core gymnasium matplotlib ray mypy

DEPS_STAMP := $(VENV)/.deps-stamp
PKG_STAMP := $(VENV)/.package-stamp
CORE_SOURCES := $(wildcard cpp/*/*.cpp cpp/*/*.h tests/cpp/*.cpp tests/cpp/*.h) CMakeLists.txt pyproject.toml

# The shipped models' TorchScript exports (for langrrt-plan and the C++ guide), rebuilt from the
# weights whenever they or the code that scripts them change; kept out of git.
EXPORTS := export/default/torchscript/manifest.json export/default-bow/torchscript/manifest.json

.PHONY: setup apt demo test bench clean regress regress-bless tables sanitize

setup: apt $(PKG_STAMP) $(EXPORTS)

export/%/torchscript/manifest.json: export/%/model.pt $(PKG_STAMP) $(wildcard python/langrrt/models/*.py)
	@echo "make setup: exporting export/$* as TorchScript for the C++ guide (a few seconds)"
	@$(VENV)/bin/langrrt export --model export/$* > /dev/null

apt:
	@missing=""; for p in $(APT_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing Debian packages:$$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	  else \
	    echo "langrrt needs these Debian packages; as root, run:"; \
	    echo "  apt-get install -y$$missing"; \
	    exit 1; \
	  fi; \
	fi

$(DEPS_STAMP): Makefile
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "make setup: installing the Python packages into $(VENV) (torch CPU, ray, ...: a few minutes the first time)"
	@$(PIP) install -q --upgrade pip
	@$(PIP) install -q $(PY_PACKAGES)
	@touch $@

$(PKG_STAMP): $(DEPS_STAMP) $(CORE_SOURCES)
	@echo "make setup: building the C++ core, langrrt._core, langrrt._torch and langrrt-plan into $(BUILD)"
	@echo "            (minutes the first time; about 40 s on 2 cores after a change to one C++ file)"
	@$(PIP) install -q --no-build-isolation -e .
	@$(PY) -c "import langrrt._core" && touch $@

demo: setup
	$(VENV)/bin/langrrt demo --out out/demo.png

test: setup
	$(PY) -m pytest -q
	ctest --test-dir $(BUILD) --output-on-failure

bench: setup
	$(VENV)/bin/langrrt bench

# All four of the paper's tables and their figures, written under docs/ (docs/experiments.md between its
# markers; nothing else); resumes from out/eval.
tables: setup
	$(VENV)/bin/langrrt eval --all --count 200 --seed 7000 --workers 2 --results out/eval

# AddressSanitizer + UndefinedBehaviorSanitizer (clang): the core, its tests, libFuzzer harnesses
# for the map and state loaders and World::extend (FUZZ_SECONDS each), a Python smoke run.
SANITIZE_BUILD := build/sanitize
FUZZ_SECONDS ?= 30
sanitize: setup
	@command -v clang++ >/dev/null && test -n "$$(ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a 2>/dev/null)" || \
	  if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev; \
	  else echo "make sanitize needs clang; as root: apt-get install -y clang libclang-rt-14-dev"; exit 1; fi
	cmake -S . -B $(SANITIZE_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
	  -DLANGRRT_WITH_TORCH=OFF -DLANGRRT_SANITIZE=ON -DLANGRRT_FUZZERS=ON -DSKBUILD=ON \
	  -Dpybind11_DIR=$$($(PY) -m pybind11 --cmakedir) -DPython_EXECUTABLE=$(abspath $(PY)) > /dev/null
	cmake --build $(SANITIZE_BUILD) -j2 > $(SANITIZE_BUILD)/build.log 2>&1 || { tail -30 $(SANITIZE_BUILD)/build.log; exit 1; }
	tests/fuzz/sanitize.sh $(SANITIZE_BUILD) $(FUZZ_SECONDS)

# The scripted regression suite (tests/regression): a table of what changed, exit 1 if anything did.
regress: setup
	$(PY) -m langrrt.evaluation.regress

# After an intended change: rewrite the goldens and print which outcomes moved.
regress-bless: setup
	$(PY) -m langrrt.evaluation.regress --bless

clean:
	rm -rf build out $(VENV)
