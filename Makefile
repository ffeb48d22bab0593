# make setup: build .venv (idempotent); make test: every test; make demo: the end-to-end run.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
PKGS   := $(sort $(dir $(wildcard ros2_ws/src/*/setup.py)))
STAMP  := $(VENV)/.installed
# A real ROS 2 Jazzy next to the checkout (a test peer, never a dependency): when it is
# there, setup installs what its Python tools need and the interop tests run against it.
ROS2_JAZZY ?= $(abspath ../shared/ros2-jazzy)
# Its Python tools run from a venv of their own (.venv-jazzy, CPython 3.11): the wheels'
# rclpy and a sourced Jazzy must never share one interpreter. It also holds the product's
# non-ROS dependencies, for the system-ROS path (colcon build, ros2 run/launch) under test.
PEER_VENV := .venv-jazzy
PEER_PYTHON ?= python3.11
ifneq ($(wildcard $(ROS2_JAZZY)/activate.sh),)
export HAND_ROS2_JAZZY := $(ROS2_JAZZY)
export HAND_ROS2_JAZZY_VENV := $(abspath $(PEER_VENV))
JAZZY_STAMP := $(PEER_VENV)/.installed
endif
PYTEST_ARGS ?=
# make demo ARGS="--grasp lateral" picks the grasps; make demo ARGS=--help says more
ARGS ?=

.PHONY: setup test test-stress demo colcon-check bench clean

setup: $(STAMP) $(JAZZY_STAMP)

$(STAMP): requirements.txt ros2_ws/interfaces/requirements.txt $(wildcard ros2_ws/src/*/setup.py) \
          $(wildcard ros2_ws/interfaces/*/* ros2_ws/interfaces/*/*/*) ros2_ws/interfaces/build_interfaces.py
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade "pip>=24" "setuptools>=68"
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps $(foreach p,$(PKGS),-e $(p))
	$(BIN)/python ros2_ws/interfaces/build_interfaces.py
	touch $(STAMP)

$(PEER_VENV)/.installed: requirements.txt $(ROS2_JAZZY)/requirements.txt
	test -x $(PEER_VENV)/bin/python || $(PEER_PYTHON) -m venv $(PEER_VENV)
	# colcon-core (the peer's colcon) requires setuptools < 80
	$(PEER_VENV)/bin/python -m pip install -q --upgrade "pip>=24" "setuptools>=68,<80"
	grep -v '^ros-jazzy-' requirements.txt > $(PEER_VENV)/requirements-no-wheels.txt
	$(PEER_VENV)/bin/python -m pip install -q -r $(ROS2_JAZZY)/requirements.txt \
	  -r $(PEER_VENV)/requirements-no-wheels.txt
	touch $@

test: setup
	ROS_PYTHON_CHECK_FIELDS=1 $(BIN)/python -m pytest $(PYTEST_ARGS)

# make test-stress: the node and system tests (processes over DDS, timing on the wall
# clock) STRESS_RUNS times with a CPU hog on one core, each run's failures listed (issue
# 26); STRESS_TESTS="tests ros2_ws/src" stresses every test.
STRESS_RUNS ?= 5
SRC := ros2_ws/src
STRESS_TESTS ?= tests/test_launch_system.py tests/test_hardware_loop.py \
  tests/test_capture_to_robot.py tests/test_capture_launch_calibration.py \
  $(SRC)/hand_sim/test/test_sim_node.py $(SRC)/hand_sim/test/test_sim_node_scenes.py \
  $(SRC)/hand_sim/test/test_sim_namespaces.py $(SRC)/hand_sim/test/test_demonstrator_node.py \
  $(SRC)/hand_bag/test/test_recorder.py $(SRC)/hand_bag/test/test_recorder_topics.py \
  $(SRC)/hand_bag/test/test_player.py $(SRC)/hand_control/test/test_controller_node.py \
  $(SRC)/hand_control/test/test_follow_joint_trajectory.py \
  $(SRC)/hand_control/test/test_closed_loop.py $(SRC)/hand_servo_emulator/test/test_nodes.py \
  $(SRC)/hand_skill_capture/test/test_capture_node.py $(SRC)/hand_runtime/test/test_node_main.py
test-stress: setup
	ROS_PYTHON_CHECK_FIELDS=1 $(BIN)/python tests/stress.py --runs $(STRESS_RUNS) -- \
	  $(STRESS_TESTS) $(PYTEST_ARGS)

demo: setup
	$(BIN)/python -m hand_bringup.demo $(ARGS)

colcon-check: setup
	bash .ci/colcon_check.sh

bench: setup
	for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(PEER_VENV) build install log .pytest_cache
