# The two commands of the README: `make demo` (set up, then serve the demo data)
# and `make test` (set up, then run the whole test suite).  Set-up is one venv.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# PyTorch wheels this project is tested with (CPU or CUDA, pip picks).
TORCH_PACKAGES ?= torch==2.14.1 torchvision==0.29.1
STAMP := $(VENV)/.installed
NODE_STAMP := node_modules/.installed
# make demo HOST=... PORT=...
HOST ?= 127.0.0.1
PORT ?= 5000

.PHONY: install demo serve test bench scorer lint clean

$(STAMP): pyproject.toml Makefile
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet $(TORCH_PACKAGES)
	$(BIN)/pip install --quiet -e '.[dev,cluster]'
	$(BIN)/python -c "from latte.compiled import warm_up; warm_up()"  # numba's kernels, compiled once
	touch $(STAMP)

$(NODE_STAMP): package.json package-lock.json
	npm ci --no-audit --no-fund
	touch $(NODE_STAMP)

# The page's modules and three.js in one minified file (esbuild): the page starts faster
# from it.  The server serves the modules themselves whenever one is newer than this file.
PAGE_BUNDLE := app/static/build/page.js
$(PAGE_BUNDLE): $(NODE_STAMP) $(wildcard app/static/js/*.js app/static/js/*/*.js)
	npm run --silent build

# The page tests drive Debian's Chromium (Playwright's own browser download is not used).
CHROMIUM ?= /usr/bin/chromium
$(CHROMIUM):
	@if [ "$$(id -u)" = 0 ]; then apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	elif command -v sudo >/dev/null; then sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	else echo "install Debian's chromium (apt-get install chromium) for the page tests"; exit 1; fi

install: $(STAMP) $(NODE_STAMP) $(PAGE_BUNDLE)

demo: install
	$(BIN)/latte demo --host $(HOST) --port $(PORT)

test: install $(CHROMIUM)
	$(BIN)/pytest

bench: install $(CHROMIUM)
	$(BIN)/python bench/run_all.py

# The proposals' learned scorer (latte/proposals/scorer.json), fitted again on the real frames'
# tuning part ($$LATTE_KITTI_DATA, else ../shared/data): after changing the proposal rules.
scorer: install
	cd bench && ../$(BIN)/python train_scorer.py --check

lint: install
	$(BIN)/ruff check latte app tests bench tools

clean:
	rm -rf $(VENV) node_modules demo_data demo_annotations .pytest_cache test-artifacts app/static/build
