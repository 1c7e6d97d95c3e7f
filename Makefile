# mislab: the commands a newcomer needs (see README.md).
# Targets: run, experiments, plots, check, test, golden, bench, build, fmt, clippy, mutants.

CARGO ?= cargo
MISLAB := target/release/mislab
MISLAB_DIST := target/dist/mislab

.PHONY: run experiments plots check test golden bench build fmt clippy mutants

## Build in release and run the main job: the built-in default experiment
## (experiments/quick.json) into results/quick/.
run: build
	$(MISLAB) run

## Every experiment of experiments/ (the bitterli-* ones need MISLAB_SCENES or ../shared/scenes).
experiments: build
	for s in experiments/*.json; do $(MISLAB) run $$s || exit 1; done

## The regression suite (mislab check --suite regression): the experiments of
## experiments/regression/ run afresh and checked; fails on any detected bias
## or when some strategy up to 5 vertices is not detectable at 1 %.
check: build
	$(MISLAB) check --suite regression --quiet

## Mutation testing (cargo-mutants, `cargo install cargo-mutants`) of the
## transport, camera, lights, sampling and materials (3245 mutants on 2026-12-15), with the
## regression suite as the test (tests/it/regression.rs, the ignored test that
## runs `mislab check --suite regression`): in place, so that each mutant is
## an incremental rebuild of the release profile (it edits src/ while it
## runs: commit first), a timeout per mutant. Results in target/mutants/.
## Days in full on 2 cores; MUTANTS_ARGS narrows it, e.g.
## MUTANTS_ARGS="-f src/camera.rs --re importance" or "--shard 0/50".
MUTANTS_FILES := -f 'src/transport/**' -f src/camera.rs -f src/light.rs -f 'src/light/**' -f src/sampling.rs -f 'src/material/**'
MUTANTS_ARGS ?= $(MUTANTS_FILES)
mutants:
	$(CARGO) mutants --in-place --no-shuffle --profile release --timeout 900 --build-timeout 1800 \
	  --output target/mutants $(MUTANTS_ARGS) \
	  -- --test it -- --ignored --exact regression::regression_suite_passes

## The test suite (the command .ci/run runs), in the same release profile as
## `make run`, so the dependency tree built by one is reused by the other
## (the first run also builds criterion, a dev-dependency); then the report
## viewer in a real headless Chromium (tests/browser/run.sh installs it with
## apt-get when missing); then the cluster test against a real single-node
## Slurm (tests/slurm/run.sh installs slurm-wlm and munge when missing).
test:
	$(CARGO) test --release
	bash tests/browser/run.sh
	bash tests/slurm/run.sh

## Regenerate the golden references tests/golden/<name>/ (the check's
## regression against a trusted build, README "Golden references") from
## this build: `mislab golden save` on every tests/golden/*.json, its
## GOLDEN_RUNS runs rendered afresh (with the golden seed) into
## target/golden-runs/. Only
## when a change of the expected images is intentional; the commit says why.
GOLDEN_SPECS := $(wildcard tests/golden/*.json)
GOLDEN_RUNS ?= 64
golden: build
	rm -rf target/golden-runs
	for s in $(GOLDEN_SPECS); do \
	  n=$$(basename $$s .json); \
	  $(MISLAB) golden save $$s --out tests/golden/$$n --store target/golden-runs/$$n --runs $(GOLDEN_RUNS) --quiet || exit 1; \
	done

## Whole-render benchmark (`mislab bench`: paths/s, rays/s, peak RSS per
## estimator and thread count, see README "Benchmarks") of the fat-LTO
## `dist` build, then the criterion micro-benchmarks (BVH traversal, one
## BDPT sample).
bench:
	$(CARGO) build --profile dist
	$(MISLAB_DIST) bench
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
