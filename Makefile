# mislab: the commands a newcomer needs (see README.md).
# Later issues add: experiments, check.

CARGO ?= cargo
MISLAB := target/release/mislab

.PHONY: run test bench build fmt clippy plots

## Build in release and run the main job on a built-in default scene.
## (For now one render of `cornell` with path tracing + NEE; later an experiment.)
run: build
	mkdir -p results/render
	$(MISLAB) render --scene cornell --estimator nee --spp 64 --out results/render/cornell-nee.exr

## The test suite (the command .ci/run runs).
test:
	$(CARGO) test --release

## Micro-benchmarks (criterion); later also `mislab bench`.
bench:
	$(CARGO) bench

build:
	$(CARGO) build --release

## Regenerate every experiment's charts and report (and results/index.html)
## from the stored results alone: `mislab plot` on each results/*/ with a
## summary.json, except results/references.
plots: build
	@found=0; for d in results/*/; do \
	  d=$${d%/}; \
	  [ "$$d" = results/references ] && continue; \
	  [ -f "$$d/summary.json" ] || continue; \
	  found=1; $(MISLAB) plot "$$d" || exit 1; \
	done; [ $$found = 1 ] || echo "no results/*/summary.json yet (run make experiments)"

fmt:
	$(CARGO) fmt

clippy:
	$(CARGO) clippy --release --all-targets -- -D warnings
