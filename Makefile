# Two commands set everything up on a fresh machine: `make demo` and `make test`.
# Both create the virtual environment (pinned dependencies) when it is missing.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The real ros2cli and launch (wheels built from their jazzy sources), when present: the
# tests that run `ros2 run/launch/topic/param/service` use them and skip without them.
# launch_testing is left out: its pytest plugin does not load under pytest 9.
ROS2_TOOLS ?= ../shared/wheels/ros2-jazzy-tools
ROS2_TOOL_WHEELS := ros2cli ros2pkg ros2run ros2topic ros2node ros2param ros2service \
	ros2interface rosidl_runtime_py launch launch_xml launch_yaml launch_ros ros2launch \
	composition_interfaces_stub

# Network rule: every process that may initialise ROS 2 stays on loopback, in its own
# DDS domain.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= 42
export PYTHONDONTWRITEBYTECODE := 1

.PHONY: demo test bench soak report quality lint clean venv

venv: $(STAMP)

$(STAMP): requirements/base.txt requirements/test.txt requirements/ros.txt \
		requirements/report.txt requirements/ros2-tools.txt setup.py
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check \
		-r requirements/ros.txt -r requirements/test.txt
	$(VPY) -m pip install --quiet --disable-pip-version-check --no-deps -e .
	if [ -d "$(ROS2_TOOLS)" ]; then \
		$(VPY) -m pip install --quiet --disable-pip-version-check \
			-r requirements/ros2-tools.txt && \
		$(VPY) -m pip install --quiet --disable-pip-version-check --no-deps --no-index \
			--find-links "$(ROS2_TOOLS)" $(ROS2_TOOL_WHEELS); \
	else \
		echo "note: $(ROS2_TOOLS) not found: tests through the ros2 CLI will skip"; \
	fi
	touch $(STAMP)

# The five-node graph on the default task; `make demo OUT=DIR` keeps the bag in DIR.
demo: $(STAMP)
	$(VENV)/bin/irl-msd demo $(if $(OUT),--out $(OUT))

test: $(STAMP)
	$(VPY) -m pytest -q test

bench: $(STAMP)
	$(VPY) benchmarks/bench_core.py
	$(VPY) benchmarks/bench_bags.py
	$(VPY) benchmarks/bench_latency.py
	$(VPY) benchmarks/summary.py

# Chapter 5 of the thesis re-run (about 3 minutes, README "Set-up"): docs/results/README.md,
# results.json and the figures.  matplotlib (the `report` extra) is installed with the environment.
report: $(STAMP)
	$(VENV)/bin/irl-msd reproduce --out docs/results

# The evaluation suite (irl-msd evaluate): every method and matching on 16 tasks, N = 5,
# 10, 20, 50 (and 7 on up to 4 joints), 10 seeds, known statistics.  Writes
# docs/evaluation/README.md, results.json and suite.png.  49.5 minutes on 2 cores in
# the latest run (ac1a6ad, 16 tasks: the 100 Hz task's 491 steps are the most of it);
# 34.7 on 78cebc2 with 14; 76.9-108.8 on the slower kernels and hosts of earlier runs
# (README, "Evaluation suite").
quality: $(STAMP)
	$(VENV)/bin/irl-msd evaluate --out docs/evaluation

# Not part of `make test` (about 9 minutes): 10,000 demonstrations into a live inference
# node; memory and latency per window of 1000.  Writes benchmarks/results_soak.json.
soak: $(STAMP)
	$(VPY) benchmarks/soak.py

# ament_flake8 and ament_pep257 as colcon test runs them (test/test_lint.py runs the same)
lint: $(STAMP)
	$(VENV)/bin/ament_flake8 irl_msd_ros test benchmarks setup.py
	$(VENV)/bin/ament_pep257 irl_msd_ros test benchmarks setup.py

clean:
	rm -rf $(VENV) build install log *.egg-info
