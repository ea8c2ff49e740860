# envshade: `make demo` sets everything up and renders the demo; `make test` runs every check.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
CORE := src/envshade/conventions.py src/envshade/limits.py src/envshade/checks.py src/envshade/threads.py src/envshade/envmap src/envshade/light \
        src/envshade/shade src/envshade/geom src/envshade/subdiv \
        src/envshade/capture
# Debian/Ubuntu packages that give headless OpenGL through EGL (Mesa's llvmpipe on CPU-only machines).
GL_PACKAGES := libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri
LDCONFIG := $(shell command -v ldconfig 2>/dev/null || echo /sbin/ldconfig)
# Debian package that Mitsuba 3 (the path tracer's test peer, a test dependency) needs at import.
TEST_PACKAGES := libatomic1
# Debian packages of the headless browser that `envshade view`'s tests drive (Selenium).
BROWSER_PACKAGES := chromium chromium-driver

# Test-only JavaScript readers of the engine bakes (ktx-parse, three), pinned in tests/node.
NODE_DIR := tests/node

.PHONY: demo test lint typecheck pytest gl-libs test-libs browser node-deps setup bench clean

setup: $(VENV)/.installed gl-libs test-libs browser

$(VENV)/.installed: pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	@touch $@

gl-libs:
	@libs=$$($(LDCONFIG) -p 2>/dev/null); \
	if echo "$$libs" | grep -q 'libEGL.so.1 ' && echo "$$libs" | grep -q 'libEGL_mesa.so.0' \
	    && echo "$$libs" | grep -q 'libGL.so.1 '; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing the system OpenGL libraries: $(GL_PACKAGES)"; \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(GL_PACKAGES) >/dev/null; \
	else \
	    echo "envshade needs headless OpenGL; run: sudo apt-get install -y $(GL_PACKAGES)"; exit 1; \
	fi

test-libs:
	@if $(LDCONFIG) -p 2>/dev/null | grep -q 'libatomic.so.1 '; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing the system library of the path tracer's test peer: $(TEST_PACKAGES)"; \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(TEST_PACKAGES) >/dev/null; \
	else \
	    echo "the path tracer's tests import Mitsuba 3, which needs: sudo apt-get install -y $(TEST_PACKAGES)"; exit 1; \
	fi

browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "installing the headless browser for the viewer's tests: $(BROWSER_PACKAGES)"; \
	    DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(BROWSER_PACKAGES) >/dev/null; \
	else \
	    echo "the viewer's browser tests need Chromium; run: sudo apt-get install -y $(BROWSER_PACKAGES)"; \
	    echo "(or skip them with ENVSHADE_SKIP_BROWSER=1)"; \
	    [ "$$ENVSHADE_SKIP_BROWSER" = 1 ] || exit 1; \
	fi

node-deps:
	@if [ "$$ENVSHADE_SKIP_NODE" = 1 ]; then :; \
	elif ! command -v node >/dev/null || ! command -v npm >/dev/null; then \
	    if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	        echo "installing node and npm for the engine-bake tests"; \
	        DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm >/dev/null; \
	    else \
	        echo "the engine-bake tests need node and npm; run: sudo apt-get install -y nodejs npm"; \
	        echo "(or skip them with ENVSHADE_SKIP_NODE=1)"; exit 1; \
	    fi; \
	fi; \
	if [ "$$ENVSHADE_SKIP_NODE" != 1 ] && [ ! -f $(NODE_DIR)/node_modules/.package-lock.json ]; then \
	    npm ci --prefix $(NODE_DIR) --no-audit --no-fund --loglevel=error; \
	fi

demo: setup
	$(BIN)/envshade demo

lint: $(VENV)/.installed
	$(BIN)/ruff check src tests bench
	$(BIN)/ruff format --check src tests bench

typecheck: $(VENV)/.installed
	$(BIN)/mypy $(CORE)

pytest: setup node-deps
	$(BIN)/pytest

test: lint typecheck pytest

bench: setup
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	@for f in bench/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) out .mypy_cache .ruff_cache .pytest_cache
