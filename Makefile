# The two-command quick start: `make run` and `make test` set up .venv themselves, and the
# setup compiles every numba kernel (`rtsim compile`), so a first flight starts at once.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: run test test-fast bench mutants setup browser clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	$(VENV)/bin/rtsim compile
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(VENV)/bin/rtsim fly nominal

# The web-viewer test drives Debian's chromium; install it where we may (root with apt-get).
browser:
	@test -x /usr/bin/chromium || { command -v apt-get >/dev/null && [ "$$(id -u)" = 0 ] && \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } || \
	  echo "chromium not installed: the browser test will be skipped"

test: $(STAMP) browser
	$(PY) -m pytest -q

# The quick part, for a developer between edits: no slow or browser tests (~2 min).
test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow and not browser"

# Hand-made mutants of the safety-critical paths, each tried against its tests on a copy of
# the tree (bench/mutants.py); too slow for `make test`.
mutants: $(STAMP)
	$(PY) -m bench.mutants

bench: $(STAMP)
	$(PY) -m bench.run

clean:
	rm -rf $(VENV) build *.egg-info
