# amrdock: two commands. Both create .venv and install the pinned project first.
PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: demo test lint bench clean ros ros-lock ros-clean test-ros

# ROS 2 (issue 11): a venv of its own, because the ros-jazzy-* wheels' .pth re-executes every
# Python process of their venv. Interfaces are built straight into it (no env vars at run time).
VENV_ROS   := .venv-ros
ROS_BIN    := $(VENV_ROS)/bin
ROS_STAMP  := $(VENV_ROS)/.installed
ROS_IFACES := $(VENV_ROS)/.interfaces
ROS_AMRDOCK := $(VENV_ROS)/.amrdock
ROS_NODES  := $(VENV_ROS)/.amrdock_ros
ROS_BUILD  := build/ros2
ROS_IFACE_SRC := $(shell find ros2/amrdock_interfaces ros2/tf2_msgs ros2/nav2_msgs_compat \
                   ros2/ros2_aruco_interfaces_compat -type f 2>/dev/null) ros2/scripts/build_interfaces.sh

$(STAMP): pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/amrdock demo --out demo_out

test: $(STAMP)
	$(BIN)/python -m pytest -q
	$(MAKE) test-ros

# the ROS 2 tests: real rclpy over Fast DDS; here they must run (no skip when the venv is missing)
test-ros: ros
	AMRDOCK_ROS_REQUIRED=1 $(ROS_BIN)/python -m pytest -q ros2/tests

lint: $(STAMP)
	$(BIN)/ruff check src tests ros2
	$(BIN)/ruff format --check src tests ros2
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/amrdock bench sim --json bench_out/sim.json

$(ROS_STAMP): ros2/requirements.lock.txt
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	test -x $(ROS_BIN)/python || $(PYTHON) -m venv $(VENV_ROS)
	$(ROS_BIN)/python -m pip install --quiet --prefer-binary -r ros2/requirements.lock.txt \
	  > $(VENV_ROS)/pip.log 2>&1 || { grep -v "^WARNING: Location" $(VENV_ROS)/pip.log | tail -30; exit 1; }
	touch $@

# amrdock itself; a dependency pyproject.toml gained since the last `make ros-lock` is added
# (the lock's pins hold: a conflicting pin is an error naming both)
$(ROS_AMRDOCK): $(ROS_STAMP) pyproject.toml
	$(ROS_BIN)/python -m pip install --quiet --prefer-binary -c ros2/requirements.lock.txt -e . \
	  >> $(VENV_ROS)/pip.log 2>&1 || { grep -v "^WARNING: Location" $(VENV_ROS)/pip.log | tail -30; exit 1; }
	touch $@

$(ROS_IFACES): $(ROS_STAMP) $(ROS_IFACE_SRC)
	bash ros2/scripts/build_interfaces.sh $(VENV_ROS) $(ROS_BUILD)
	touch $@

$(ROS_NODES): $(ROS_STAMP) ros2/amrdock_ros/setup.py ros2/amrdock_ros/package.xml
	$(ROS_BIN)/python -m pip install --quiet --no-deps -e ros2/amrdock_ros \
	  >> $(VENV_ROS)/pip.log 2>&1 || { grep -v "^WARNING: Location" $(VENV_ROS)/pip.log | tail -30; exit 1; }
	touch $@

# .venv-ros: the pinned ROS 2 Jazzy wheels + amrdock + our interfaces + amrdock_ros
ros: $(ROS_STAMP) $(ROS_AMRDOCK) $(ROS_IFACES) $(ROS_NODES)

# re-resolve ros2/requirements.in + pyproject.toml into ros2/requirements.lock.txt (in a scratch venv)
ros-lock:
	rm -rf build/ros-lock-venv && $(PYTHON) -m venv build/ros-lock-venv
	build/ros-lock-venv/bin/python -m pip install --quiet --prefer-binary -r ros2/requirements.in -e . \
	  > build/ros-lock.log 2>&1 || { grep -v "^WARNING: Location" build/ros-lock.log | tail -30; exit 1; }
	build/ros-lock-venv/bin/python ros2/scripts/write_lock.py > ros2/requirements.lock.txt
	rm -rf build/ros-lock-venv

ros-clean:
	rm -rf $(VENV_ROS) $(ROS_BUILD)

clean:
	rm -rf $(VENV) $(VENV_ROS) $(ROS_BUILD) demo_out bench_out .pytest_cache .mypy_cache .ruff_cache
