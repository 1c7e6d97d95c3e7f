# mislab: the commands a newcomer needs (see README.md).
# Later issues add: experiments, plots, check.

CARGO ?= cargo
MISLAB := target/release/mislab

.PHONY: run test bench build fmt clippy

## Build in release and run the main job on a built-in default scene.
## (For now one render of `cornell` with path tracing + NEE; later an experiment.)
run: build
	mkdir -p results/render
	$(MISLAB) render --scene cornell --estimator nee --spp 64 --out results/render/cornell-nee.exr

## The test suite (the command .ci/run runs).
test:
	$(CARGO) test --release

## Whole-render benchmark (`mislab bench`: paths/s, rays/s, peak RSS per
## estimator and thread count, see README "Benchmarks"), then the criterion
## micro-benchmarks (BVH traversal, one BDPT sample).
bench: build
	$(MISLAB) bench
	$(CARGO) bench

build:
	$(CARGO) build --release

fmt:
	$(CARGO) fmt

clippy:
	$(CARGO) clippy --release --all-targets -- -D warnings
