# mislab: the commands a newcomer needs (see README.md).
# Later issues add: experiments, plots, check.

CARGO ?= cargo
MISLAB := target/release/mislab

.PHONY: run experiments check test bench build fmt clippy

## Build in release and run the main job: the built-in default experiment
## (experiments/quick.json) into results/quick/.
run: build
	$(MISLAB) run

## Every experiment of experiments/ (the bitterli-* ones need MISLAB_SCENES or ../shared/scenes).
experiments: build
	for s in experiments/*.json; do $(MISLAB) run $$s || exit 1; done

## Statistical unbiasedness checks (mislab check) over the fast experiments;
## runs what is missing, fails on any detected bias.
CHECK_SPECS ?= experiments/quick.json experiments/furnace.json
check: build
	for s in $(CHECK_SPECS); do $(MISLAB) check $$s --quiet || exit 1; done

## The test suite (the command .ci/run runs).
test:
	$(CARGO) test --release

## Micro-benchmarks (criterion); later also `mislab bench`.
bench:
	$(CARGO) bench

build:
	$(CARGO) build --release

fmt:
	$(CARGO) fmt

clippy:
	$(CARGO) clippy --release --all-targets -- -D warnings
