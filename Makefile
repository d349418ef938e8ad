# practica: two commands. `make lab` (the notebooks) and `make test` (everything).
# Each target sets up what it needs first; nothing is installed by hand.
PYTHON ?= python3
VENV   ?= .venv
PORT   ?= 8888
export PYTHON
# the notebooks `make test` also runs on live ROS 2 and ROS 1, each against a fresh
# `practica sim WORLD --ros2|--ros1` (tests/live_notebooks.py)
LIVE_NOTEBOOKS = notebooks/00_getting_started.ipynb notebooks/01_topics.ipynb \
                 notebooks/02_manual_control.ipynb notebooks/03_potential_fields.ipynb

# The test tiers (CONTRIBUTING.md). test-fast: no sandbox, browser, ROS or slow test, in the base
# venv plus the test tools. test: everything; its main suite runs test modules in parallel, one
# module (and one notebook kernel) per worker at a time, so module fixtures run once
# (TEST_WORKERS=1 runs it serially).
FAST_MARKERS = not sandbox and not browser and not ros2 and not ros1 and not slow
FAST_WORKERS ?= 2
TEST_WORKERS ?= 4
XDIST = $(if $(filter-out 0 1,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadscope)

.PHONY: lab demo notebooks test test-deploy test-fast test-py313 test-ros1 bench setup setup-fast setup-test setup-ros1 setup-browser setup-sandbox setup-hub clean

setup:            ## the venv with the notebooks' dependencies
	@scripts/bootstrap_venv.sh $(VENV) lab,record,viewer
	@if $(VENV)/bin/python -c "import rclpy" 2>/dev/null; then $(VENV)/bin/practica setup ros2 \
	    || echo "practica: tf2_msgs could not be built; /tf is skipped on ROS 2 (see above)" >&2; fi

setup-fast:       ## the base venv plus the test tools: all `make test-fast` needs
	@scripts/bootstrap_venv.sh $(VENV) test,lab,record

setup-test: setup-sandbox   ## everything the instructor's tests and grading need (bubblewrap too)
	@scripts/bootstrap_venv.sh $(VENV) test,ros2,lab,record,viewer,ament-lint,cluster,hub
	@$(VENV)/bin/practica setup ros2   # tf2_msgs for /tf over the PyPI ROS 2 (built once, cached)

setup-ros1:       ## Debian's rospy + a venv that sees it (.venv-ros1)
	@scripts/setup_ros1.sh

setup-browser:    ## Debian's chromium for the JupyterLab browser test
	@sh scripts/setup_browser.sh

setup-sandbox:    ## Debian's bubblewrap: the grader's sandbox for student code
	@sh scripts/setup_sandbox.sh

setup-hub:        ## node/npm, python3-venv, useradd: the class JupyterHub's test (deploy/jupyterhub/)
	@sh scripts/setup_hub.sh

lab: setup        ## JupyterLab on notebook 00 with the lab's settings (`practica lab`: what a student runs)
	$(VENV)/bin/practica lab --port=$(PORT)

demo: setup       ## headless: a robot drives itself through a world; writes practica-demo/demo.png
	$(VENV)/bin/practica demo --gif

notebooks: setup-test  ## regenerate notebooks/*.ipynb from their sources notebooks/.src/*.py
	$(VENV)/bin/python scripts/build_notebooks.py

test: setup-test setup-ros1 setup-browser setup-sandbox setup-hub   ## every test: unit, simulator, ROS 2, ROS 1, notebooks, browser, sandbox, hub
	$(VENV)/bin/python -m pytest -q $(XDIST) --durations=25 --ignore=tests/deploy tests notebooks --nbval-lax
	if [ -d practica_instructor ]; then PRACTICA_USE_REFERENCE=1 $(VENV)/bin/python -m pytest -q --nbval-lax notebooks/03_potential_fields.ipynb; fi
	$(MAKE) --no-print-directory test-deploy
	PRACTICA_BACKEND=ros2 $(VENV)/bin/python -m pytest -q -p tests.live_notebooks --nbval-lax $(LIVE_NOTEBOOKS)
	PRACTICA_BACKEND=ros1 .venv-ros1/bin/python -m pytest -q -p no:cacheprovider -p tests.live_notebooks --nbval-lax $(LIVE_NOTEBOOKS)
	.venv-ros1/bin/python -m pytest -q -p no:cacheprovider $(if $(filter-out 0 1,$(TEST_WORKERS)),-n 2 --dist loadscope) tests/ros1
	$(MAKE) --no-print-directory test-py313   # the fast tier and notebooks 00-03 on Python 3.13, where one is here

# The course's deployments, built from scratch: a release committed and cloned fresh passes its own
# README's two commands; the student's Binder environment; the class JupyterHub (tests/deploy/).
test-deploy: setup-test setup-browser setup-hub   ## a release's fresh clone, Binder, the class JupyterHub
	$(VENV)/bin/python scripts/test_release.py
	$(VENV)/bin/python -m pytest -q $(if $(filter-out 0 1,$(TEST_WORKERS)),-n 2 --dist loadscope) tests/deploy

test-fast: setup-fast  ## units, simulator, worlds, the checks' pure parts: under 2 min
	$(VENV)/bin/python -m pytest -q -n $(FAST_WORKERS) --dist loadscope -m "$(FAST_MARKERS)" \
	    --ignore=tests/ros2 --ignore=tests/ros1 --ignore=tests/browser --ignore=tests/deploy tests

# The fast tier and notebooks 00-03 on Python 3.13, in .venv-py313, where a 3.13 is installed
# (`python3.13` may be a pyenv shim that fails: each candidate must run `-c 1`); none: says so, passes.
PY313_CANDIDATES = python3.13 $(wildcard $(HOME)/.pyenv/versions/3.13*/bin/python3.13)
test-py313:       ## the fast tier + notebooks 00-03 on Python 3.13 (skipped, with a line, without one)
	@py=""; for p in $(PY313_CANDIDATES); do if "$$p" -c 1 >/dev/null 2>&1; then py=$$p; break; fi; done; \
	if [ -z "$$py" ]; then echo "test-py313: no Python 3.13 here (tried: $(PY313_CANDIDATES)); skipped"; exit 0; fi; \
	echo "test-py313: $$py ($$("$$py" -c 'import sys; print(sys.version.split()[0])'))"; \
	PYTHON=$$py scripts/bootstrap_venv.sh .venv-py313 test,lab,record && \
	.venv-py313/bin/python -m pytest -q -n $(FAST_WORKERS) --dist loadscope -m "$(FAST_MARKERS)" \
	    --ignore=tests/ros2 --ignore=tests/ros1 --ignore=tests/browser --ignore=tests/deploy tests && \
	.venv-py313/bin/python -m pytest -q -p no:cacheprovider --nbval-lax notebooks/0[0-3]_*.ipynb

bench: setup-test
	$(VENV)/bin/python bench/sim_speed.py
	$(VENV)/bin/python bench/foxglove_cost.py

clean:
	rm -rf $(VENV) .venv-ros1 .venv-py313 practica-demo .pytest_cache
