# Every set-up step lives here: a fresh clone needs only Python 3.11 and make.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# robosuite runs in an interpreter of its own (it needs MuJoCo 3.x, evobt's simulator 4.0.1):
# evobt starts it behind a process boundary (src/evobt/sims/robosuite/link.py).
RS_VENV := .venv-robosuite
RS_STAMP := $(RS_VENV)/.installed

.PHONY: install demo test lint bench clean gl-deps gl-check browser-check browser-deps

install: $(STAMP) $(RS_STAMP)

$(RS_STAMP): requirements/robosuite.txt
	$(PYTHON) -m venv $(RS_VENV)
	$(RS_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(RS_VENV)/bin/python -m pip install --quiet -r requirements/robosuite.txt
	touch $(RS_STAMP)

$(STAMP): pyproject.toml setup.py src/evobt/fast/_pickplace.c src/evobt/fast/_variation.c src/evobt/engine/_tick.c \
		src/evobt/sims/mujoco/_raycast.c src/evobt/tasks/fitted/_machine.c
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[all]'
	@$(MAKE) --no-print-directory gl-check
	@$(MAKE) --no-print-directory browser-check
	touch $(STAMP)

# Learn a tree for the paper's baseline (scenario 1, stoch3); a second call reports the finished run.
demo: install
	@if [ -e runs/demo/config.toml ]; then $(BIN)/evobt learn --resume runs/demo; \
	else $(BIN)/evobt learn --scenario 1 --faults stoch3 --seed 1 --out runs/demo; fi
	@$(BIN)/python -c "import json; f = json.load(open('runs/demo/final.json')); print('success rate at stoch3 over', f['episodes'], 'fresh episodes:', f['success_rate'])"

lint: install
	$(BIN)/ruff check src tests

# Bytecode is cached even where the environment says not to: the tests start many evobt processes.
test: install lint
	env -u PYTHONDONTWRITEBYTECODE $(BIN)/python -m pytest -q -n auto --dist loadgroup

bench: install
	$(BIN)/evobt bench

clean:
	rm -rf $(VENV) $(RS_VENV) build src/*.egg-info

# Headless OpenGL for `evobt transfer --render`: MuJoCo renders through EGL (Mesa).
# gl-check installs the libraries when they are missing and this is a Debian machine run as root.
gl-check:
	@if ldconfig -p | grep -q 'libEGL_mesa.so.0' && ldconfig -p | grep -q 'libgbm.so.1'; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then $(MAKE) --no-print-directory gl-deps; \
	else echo "note: no EGL/Mesa libraries; 'make gl-deps' as root installs them for evobt transfer --render"; fi

gl-deps:
	apt-get update && apt-get install -y --no-install-recommends libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1

# A headless browser for the tests of `evobt view`: Debian's Chromium, driven by Playwright.
# browser-check installs it when it is missing and this is a Debian machine run as root.
browser-check:
	@if command -v chromium >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then $(MAKE) --no-print-directory browser-deps; \
	else echo "note: no Chromium; 'make browser-deps' as root installs it for the browser tests of evobt view"; fi

browser-deps:
	apt-get install -y --no-install-recommends chromium || (apt-get update && apt-get install -y --no-install-recommends chromium)
