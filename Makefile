# battctl -- the two quick-start commands are `make demo` and `make test`.
# Both create .venv and make sure SUNDIALS is present (installing Debian's libsundials-dev
# with apt when it is missing and we are allowed to).  `make demo` installs battctl alone (what
# `battctl demo` needs); `make test` installs it with the DEV_EXTRAS (tests, PyBaMM, Dask, Sphinx).

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
# One stamp per install level, so `make demo` then `make test` (or the reverse) each get theirs.
# The dev install is a superset of the demo's: making it marks the demo's up to date as well.
DEV_EXTRAS ?= test,bench,dask,docs
STAMP_DEMO := $(VENV)/.battctl-demo
STAMP_DEV  := $(VENV)/.battctl-dev
BUILD_DEPS := "setuptools>=77" wheel "numpy>=1.25"
SOURCES := $(shell find csrc battctl -name '*.c' -o -name '*.h' -o -name '*.py' 2>/dev/null) setup.py pyproject.toml

.PHONY: demo test test-c test-fast bench sundials install install-demo clean sanitize-test sanitize-fuzz fuzz \
        test-sundials7 dist-check

demo: install-demo
	$(VENV)/bin/battctl demo

test: test-c install
	$(PY) -m pytest $(PYTEST_ARGS)

test-fast: install
	$(PY) -m pytest -m "not slow" $(PYTEST_ARGS)

bench: install
	$(PY) -m battctl.bench $(BENCH_ARGS)

# The API reference and the chapter pages (docs/), warnings as errors; the docs extra is one of the
# DEV_EXTRAS.  Output: docs/_build/html/index.html.  (tests/test_docs_build.py runs the same build.)
.PHONY: docs
docs: install
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

install: $(STAMP_DEV)

install-demo: $(STAMP_DEMO)

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

# SUNDIALS: found via SUNDIALS_DIR, CONDA_PREFIX or the system; else apt-get if we may.
sundials:
	@if [ -n "$$SUNDIALS_DIR" ]; then \
	  if [ -f "$$SUNDIALS_DIR/include/sundials/sundials_config.h" ]; then \
	    echo "SUNDIALS: using SUNDIALS_DIR=$$SUNDIALS_DIR"; \
	  else \
	    echo "SUNDIALS_DIR=$$SUNDIALS_DIR holds no include/sundials/sundials_config.h: fix it or unset it" >&2; \
	    exit 1; \
	  fi; \
	elif [ -n "$$CONDA_PREFIX" ] && [ -f "$$CONDA_PREFIX/include/sundials/sundials_config.h" ]; then \
	  echo "SUNDIALS: using CONDA_PREFIX=$$CONDA_PREFIX"; \
	elif [ -f /usr/include/sundials/sundials_config.h ] || [ -f /usr/local/include/sundials/sundials_config.h ] \
	     || [ -f /opt/homebrew/include/sundials/sundials_config.h ]; then \
	  echo "SUNDIALS: found in the system prefix"; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
	  tools/apt_install.sh libsundials-dev; \
	elif command -v apt-get >/dev/null 2>&1 && command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then \
	  sudo tools/apt_install.sh libsundials-dev; \
	else \
	  echo "SUNDIALS is missing. Install it with one of:"; \
	  echo "  apt:   sudo apt-get install libsundials-dev"; \
	  echo "  conda: conda install -c conda-forge sundials"; \
	  echo "  brew:  brew install sundials"; \
	  echo "or set SUNDIALS_DIR to its prefix, then run make again."; \
	  exit 1; \
	fi

$(STAMP_DEMO): $(PY) $(SOURCES) | sundials
	$(PIP) install --quiet --upgrade $(BUILD_DEPS)
	$(PIP) install --quiet --no-build-isolation -e .
	@touch $@

$(STAMP_DEV): $(PY) $(SOURCES) | sundials
	$(PIP) install --quiet --upgrade $(BUILD_DEPS)
	$(PIP) install --quiet --no-build-isolation -e ".[$(DEV_EXTRAS)]"
	@touch $@ $(STAMP_DEMO)

# The distribution: `python -m build` (sdist, and a wheel built from it), the sdist installed into a
# fresh venv and smoke-tested from outside the tree (plus `battctl demo` without any extra), and the
# wheel repaired by auditwheel and smoke-tested in another fresh venv with the system's SUNDIALS
# hidden from the loader.  Part of CI (.ci/run); see tools/dist_check.sh.
dist-check: | sundials
	PYTHON=$(PYTHON) tools/dist_check.sh

# Development: build with AddressSanitizer + UBSan and run the fast tests under it.
sanitize-test: $(PY) | sundials
	BATTCTL_SANITIZE=1 $(PY) setup.py build_ext --inplace --force
	ASAN_OPTIONS=detect_leaks=0 LD_PRELOAD="$$(gcc -print-file-name=libasan.so)" $(PY) -m pytest -m "not slow" -p no:cacheprovider $(PYTEST_ARGS); \
	  status=$$?; $(PY) setup.py -q build_ext --inplace --force >/dev/null; exit $$status

# The fuzz suite in full (tests/test_fuzz.py): every single-argument mutation of every battctl._core
# function and FUZZ_EXAMPLES random double mutations each, every case in a child process.  `make test`
# runs a fixed-seed slice of it.
FUZZ_EXAMPLES ?= 2000
fuzz: install
	BATTCTL_FUZZ=full BATTCTL_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -p no:cacheprovider tests/test_fuzz.py tests/test_hardening.py $(PYTEST_ARGS)

# The same under AddressSanitizer + UBSan (float-cast-overflow included); any report fails a case,
# since the sanitizers abort the child process (a crash, reported with its input).
sanitize-fuzz: $(PY) | sundials
	BATTCTL_SANITIZE=1 $(PY) setup.py build_ext --inplace --force
	ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
	  LD_PRELOAD="$$(gcc -print-file-name=libasan.so)" BATTCTL_FUZZ=full BATTCTL_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) \
	  $(PY) -m pytest -p no:cacheprovider tests/test_fuzz.py $(PYTEST_ARGS); \
	  status=$$?; $(PY) setup.py -q build_ext --inplace --force >/dev/null; exit $$status

# Development: build a throw-away clone against SUNDIALS 7.x (Debian trixie's packages, unpacked
# into /tmp, the system untouched) and run the quick tests there.
test-sundials7: install
	tools/check_sundials7.sh $(PY)

clean:
	rm -rf build $(VENV) battctl/*.so *.egg-info

# Plain-C tests of the kernels (tests/c/, see its README): no Python, no NumPy, no SUNDIALS.
# Each program links only the kernel sources it tests; any failed check fails the target.
CTEST_CC     ?= gcc
CTEST_CFLAGS ?= -std=c11 -O1 -g -Wall -Wextra -Werror
CTEST_LIBS   := -lm -pthread
CTEST_DIR    := build/ctests
CTESTS       := $(patsubst tests/c/%.c,%,$(sort $(wildcard tests/c/test_*.c)))
CTEST_SRC_test_interp    := csrc/interp/interp.c csrc/core/parallel.c
CTEST_SRC_test_dfn_model := csrc/dfn/model/residual.c csrc/dfn/model/ocp.c csrc/dfn/model/curve.c
CTEST_SRC_test_dfn_balance := $(CTEST_SRC_test_dfn_model)
CTEST_SRC_test_sdp       := csrc/dp/sdp.c csrc/dp/sdp_setup.c csrc/interp/interp.c csrc/core/parallel.c
CTEST_SRC_test_sdp_eval  := $(CTEST_SRC_test_sdp)
CTEST_SRC_test_ddp       := csrc/dp/ddp.c csrc/core/parallel.c
CTEST_HDRS := $(wildcard tests/c/*.h csrc/*/*.h csrc/*/*/*.h)

test-c: $(addprefix $(CTEST_DIR)/,$(CTESTS))
	@failed=""; for t in $(CTESTS); do $(CTEST_DIR)/$$t || failed="$$failed $$t"; done; \
	  if [ -n "$$failed" ]; then echo "C tests failed:$$failed"; exit 1; fi

.SECONDEXPANSION:
$(CTEST_DIR)/%: tests/c/%.c $$(CTEST_SRC_$$*) $(CTEST_HDRS)
	@mkdir -p $(CTEST_DIR)
	$(CTEST_CC) $(CTEST_CFLAGS) -I csrc -o $@ tests/c/$*.c $(CTEST_SRC_$*) $(CTEST_LIBS)
