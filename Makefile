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

# torch is pinned in requirements.txt; PyPI's wheel of it pulls the multi-GB CUDA build. Where
# the machine has no local CPU wheel of that version (pip's find-links), take the CPU build
# from PyTorch's CPU index first, as the Dockerfile does.
TORCH_CPU_INDEX ?= https://download.pytorch.org/whl/cpu
$(VENV_STAMP): requirements.txt
	$(PYTHON) -m venv $(VENV)
	torch_pin=$$(grep -E '^torch==' requirements.txt)
	probe=$$(mktemp -d)
	if ! $(VENV)/bin/pip download --quiet --no-deps --no-index -d "$$probe" "$$torch_pin" \
	    >/dev/null 2>&1; then
	  echo "no local wheel for $$torch_pin: installing the CPU build from $(TORCH_CPU_INDEX)"
	  $(VENV)/bin/pip install --quiet --disable-pip-version-check --index-url \
	    $(TORCH_CPU_INDEX) "$$torch_pin"
	fi
	rm -rf "$$probe"
	$(VENV)/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
	touch $@

# colcon with --symlink-install: code edits need no rebuild; metadata and share files do.
$(BUILD_STAMP): $(VENV_STAMP) $(PKG_FILES)
	$(ENV)
	(cd ros2_ws && colcon --log-base log build --symlink-install --event-handlers console_direct- \
	  > build.log 2>&1) || { tail -40 ros2_ws/build.log; exit 1; }
	touch $@

# The demo runs the profile calibrated to the paper's passive row (see results/report.md).
DEMO_ARGS ?= --gains-profile paper_calibrated --laws passive,skyhook,fuzzy,band_skyhook
demo: setup
	$(ENV)
	run_graph $(DEMO_ARGS) --force $(if $(OUT),--out $(OUT),)

# Each package's test/ folder, linters included (the same tests `colcon test` runs).
test: setup
	$(ENV)
	scripts/run_tests.sh

STUDY_ARGS ?=
study: setup
	$(ENV)
	run_study $(STUDY_ARGS) --force $(if $(OUT),--out $(OUT),)
	# A full study rewrites study.json; its causal references are added afterwards.
	$(if $(findstring --quick,$(STUDY_ARGS)),,run_study --causal-references-only --profiles as_printed paper_calibrated $(if $(OUT),--out $(OUT),))

bench: setup
	$(ENV)
	python benchmarks/run_all.py $(if $(OUT),--out $(OUT),) $(if $(QUICK),--quick,)

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .cache
