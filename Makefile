# regrasp — the two commands: `make demo` and `make test` (each sets up what is missing).
SHELL := /bin/bash
.DEFAULT_GOAL := help

OBJECT ?= mug
OUT ?= results/demo

.PHONY: help setup build test test-unit demo bench clean distclean

help:
	@echo "make demo   set up what is missing, model '$(OBJECT)' end to end, print the result"
	@echo "make test   set up what is missing, run the whole test suite"
	@echo "make setup  venv + system packages + colcon build (quick when nothing changed)"
	@echo "make bench  run the benchmarks (JSON under results/bench)"
	@echo "make clean  remove build/ install/ log/ (keeps the venv)"

setup:
	@scripts/setup.sh

build: setup

test:
	@scripts/setup.sh --with-tests
	@scripts/run_tests.sh

test-unit:
	@scripts/setup.sh --with-tests
	@scripts/run_tests.sh -m "not integration and not e2e"

demo: setup
	@scripts/demo.sh $(OBJECT) $(OUT)

bench: setup
	@scripts/run_benchmarks.sh results/bench

clean:
	rm -rf build install log .setup-stamps/build

distclean: clean
	rm -rf .venv .setup-stamps results
