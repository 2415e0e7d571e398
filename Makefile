# mrsus: make demo | make test | make study | make bench
SHELL := /bin/bash
.ONESHELL:
.SHELLFLAGS := -eu -o pipefail -c
PYTHON ?= python3
OUT ?=
VENV := .venv
VENV_STAMP := $(VENV)/.installed
BUILD_STAMP := ros2_ws/install/.built
PKG_FILES := $(shell find ros2_ws/src -name package.xml -o -name setup.py -o -name setup.cfg \
               -o -path '*/config/*' -o -path '*/weights/*' -o -path '*/launch/*' -o -path '*/resource/*' | sort)
ENV := . scripts/env.sh

.PHONY: setup demo test study bench clean
setup: $(BUILD_STAMP)

$(VENV_STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

# colcon with --symlink-install: code edits need no rebuild; metadata and share files do.
$(BUILD_STAMP): $(VENV_STAMP) $(PKG_FILES)
	$(ENV)
	(cd ros2_ws && colcon --log-base log build --symlink-install --event-handlers console_direct- \
	  > build.log 2>&1) || { tail -40 ros2_ws/build.log; exit 1; }
	touch $@

# The demo runs the profile calibrated to the paper's passive row (see results/report.md).
DEMO_ARGS ?= --gains-profile paper_calibrated --laws passive,skyhook,fuzzy,ours
demo: setup
	$(ENV)
	run_graph $(DEMO_ARGS) $(if $(OUT),--out $(OUT),)

test: setup
	$(ENV)
	python -m pytest -q tests

STUDY_ARGS ?=
study: setup
	$(ENV)
	run_study $(STUDY_ARGS) $(if $(OUT),--out $(OUT),)

bench: setup
	$(ENV)
	python benchmarks/run_all.py $(if $(OUT),--out $(OUT),)

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .cache
