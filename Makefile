# make setup: build .venv (idempotent); make test: every test; make demo: the end-to-end run.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PKGS   := $(sort $(dir $(wildcard ros2_ws/src/*/setup.py)))
STAMP  := $(VENV)/.installed
# A real ROS 2 Jazzy next to the checkout (a test peer, never a dependency): when it is
# there, setup installs what its Python tools need and the interop tests run against it.
ROS2_JAZZY ?= $(abspath ../shared/ros2-jazzy)
ifneq ($(wildcard $(ROS2_JAZZY)/activate.sh),)
export HAND_ROS2_JAZZY := $(ROS2_JAZZY)
JAZZY_STAMP := $(VENV)/.jazzy-installed
endif
PYTEST_ARGS ?=
# make demo ARGS="--grasp lateral" picks the grasps; make demo ARGS=--help says more
ARGS ?=

.PHONY: setup test demo colcon-check bench clean

setup: $(STAMP) $(JAZZY_STAMP)

$(STAMP): requirements.txt $(wildcard ros2_ws/src/*/setup.py)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24" "setuptools>=68"
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps $(foreach p,$(PKGS),-e $(p))
	touch $(STAMP)

$(VENV)/.jazzy-installed: $(STAMP) $(ROS2_JAZZY)/requirements.txt
	$(BIN)/python -m pip install -q -r $(ROS2_JAZZY)/requirements.txt
	touch $@

test: setup
	$(BIN)/python -m pytest $(PYTEST_ARGS)

demo: setup
	$(BIN)/python -m hand_bringup.demo $(ARGS)

colcon-check: setup
	bash .ci/colcon_check.sh

bench: setup
	for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build install log .pytest_cache
