# offroad: the README's two commands.
#   make demo   set everything up, then run `offroad demo` on the embedded real data
#   make test   set everything up, then run all tests: CTest (plain, with
#               AddressSanitizer + UndefinedBehaviorSanitizer, and with ThreadSanitizer),
#               the installed-package consumer, and pytest
# Both install the missing Debian packages (as root directly, else with sudo) and
# build into a local virtual environment (.venv).

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
PYTHON ?= python3
VENV ?= .venv
BUILD ?= build
JOBS ?= $(shell nproc 2>/dev/null || echo 2)
VPY := $(VENV)/bin/python
VBIN := $(abspath $(VENV))/bin
CMAKE := $(VBIN)/cmake
# libompl-dev: OMPL's Reeds-Shepp state space, the oracle of tests/cpp/test_reeds_shepp.cpp (tests only)
DEB_PACKAGES := g++ make libeigen3-dev libsundials-dev doctest-dev libompl-dev
# dask[distributed], pyarrow, bokeh: offroad sweep (bokeh serves the Dask dashboard); zarr: the tiled solve's
# store; geopandas: the tests read the sweep's GeoParquet with it
PY_PACKAGES := scikit-build-core pybind11 cmake ninja numpy scipy rasterio "laspy[lazrs]" pyproj matplotlib \
  "dask[distributed]" pyarrow bokeh zarr pytest hypothesis geopandas

.PHONY: all deps venv install cpp-test cpp-sanitize cpp-tsan cpp-consumer py-test test demo bench clean

all: test

deps:
	@missing=""; \
	for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if ! command -v $(PYTHON) >/dev/null; then missing="$$missing python3"; fi; \
	if ! $(PYTHON) -c 'import ensurepip, sysconfig, os, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' 2>/dev/null; then \
	  missing="$$missing python3-venv python3-dev"; fi; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then sudo=""; \
	  elif command -v sudo >/dev/null; then sudo="sudo"; \
	  else echo "error: missing Debian packages:$$missing; run as root or install sudo" >&2; exit 1; fi; \
	  echo "installing Debian packages:$$missing"; \
	  $$sudo apt-get update -qq; \
	  $$sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	fi

$(VENV)/.deps: pyproject.toml | deps
	$(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install -q --upgrade pip
	$(VPY) -m pip install -q $(PY_PACKAGES)
	touch $@

venv: deps $(VENV)/.deps

# Always re-run: scikit-build-core keeps its build directory, so this is quick
# when nothing changed.
install: venv
	$(VPY) -m pip install -q --no-build-isolation --no-deps .

cpp-test: venv
	$(CMAKE) -S . -B $(BUILD)/cpp -DCMAKE_BUILD_TYPE=Release -DOFFROAD_BUILD_TESTS=ON
	$(CMAKE) --build $(BUILD)/cpp -j $(JOBS)
	$(VBIN)/ctest --test-dir $(BUILD)/cpp --output-on-failure

cpp-sanitize: venv
	$(CMAKE) -S . -B $(BUILD)/asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DOFFROAD_BUILD_TESTS=ON \
	  -DOFFROAD_SANITIZE=address,undefined
	$(CMAKE) --build $(BUILD)/asan -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  $(VBIN)/ctest --test-dir $(BUILD)/asan --output-on-failure

cpp-tsan: venv
	$(CMAKE) -S . -B $(BUILD)/tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DOFFROAD_BUILD_TESTS=ON -DOFFROAD_SANITIZE=thread
	$(CMAKE) --build $(BUILD)/tsan -j $(JOBS)
	TSAN_OPTIONS=halt_on_error=1 $(VBIN)/ctest --test-dir $(BUILD)/tsan --output-on-failure

# Install the C++ package to a prefix and build a separate project against it.
cpp-consumer: cpp-test
	rm -rf $(BUILD)/prefix $(BUILD)/consumer
	$(CMAKE) --install $(BUILD)/cpp --prefix $(abspath $(BUILD))/prefix
	$(CMAKE) -S tests/cpp/consumer -B $(BUILD)/consumer -DCMAKE_PREFIX_PATH=$(abspath $(BUILD))/prefix
	$(CMAKE) --build $(BUILD)/consumer -j $(JOBS)
	$(VBIN)/ctest --test-dir $(BUILD)/consumer --output-on-failure

py-test: install
	$(VPY) -m pytest

test: cpp-test cpp-sanitize cpp-tsan cpp-consumer py-test

demo: install
	$(VBIN)/offroad demo --out offroad-demo

bench: install
	$(VPY) -m pip install -q scikit-image
	$(VPY) bench/bench_route.py

clean:
	rm -rf $(BUILD) $(VENV)
