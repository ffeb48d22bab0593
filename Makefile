# make setup: build .venv (idempotent); make test: every test; make demo: the end-to-end run.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PKGS   := $(sort $(dir $(wildcard ros2_ws/src/*/setup.py)))
STAMP  := $(VENV)/.installed

.PHONY: setup test demo colcon-check bench clean

setup: $(STAMP)

$(STAMP): requirements.txt $(wildcard ros2_ws/src/*/setup.py)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24" "setuptools>=68"
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps $(foreach p,$(PKGS),-e $(p))
	touch $(STAMP)

test: setup
	$(BIN)/python -m pytest

demo: setup
	$(BIN)/python -m hand_bringup.demo

colcon-check: setup
	bash .ci/colcon_check.sh

bench: setup
	for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build install log .pytest_cache
