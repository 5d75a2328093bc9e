# The two commands of the README: `make run` and `make test`. Each installs
# what is missing (scripts/install-deps.sh), configures and builds first.
PRESET ?= release
BUILD  := build/$(PRESET)
JOBS   ?= 2
LISTEN ?= 127.0.0.1:50051
DATA   ?= var/jointlimits

.PHONY: all deps configure build run test test-simd lint test-scalar bench bench-service bench-clients bench-report bench-icount bench-import format clean image test-image test-manifests \
        test-sanitizers fuzz

all: build

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake --preset $(PRESET) >/dev/null

build: configure
	@cmake --build $(BUILD) -j $(JOBS)

## Starts the server on the embedded store in $(DATA), seeded with examples/.
run: build
	$(BUILD)/server/jointlimits-server --listen $(LISTEN) --data-dir $(DATA) --seed-dir examples

## Every test: the core's GoogleTest suite, the server's gRPC integration tests.
## A test that fails runs once more (TEST_ATTEMPTS, 2): the machines are shared
## and a loaded one can starve a server test; a failure that repeats fails the
## run, and a test that passed only the second time is named at the end, with
## its first output printed above (scripts/retried-tests.sh).
TEST_ATTEMPTS ?= 2
test: build
	@cd $(BUILD) && rc=0 && ctest --output-on-failure -j $(JOBS) \
	  --repeat until-pass:$(TEST_ATTEMPTS) || rc=$$?; \
	  $(CURDIR)/scripts/retried-tests.sh Testing/Temporary/LastTest.log; exit $$rc

## The whole suite again under each SIMD cap of SIMD_CAPS (default avx2 and
## scalar; scripts/test-simd.sh): servers, clients and the core capped by
## JOINTLIMITS_SIMD, numpy and OpenBLAS as on such a machine.
SIMD_CAPS ?= avx2 scalar
test-simd: build
	@BUILD=$(BUILD) JOBS=$(JOBS) scripts/test-simd.sh $(SIMD_CAPS)

## The core's benchmark (figures, not a test).
bench: build
	$(BUILD)/bench/jointlimits-bench

## The BVH import: a synthetic 10,000-frame clip of 100 joints and the clips
## in data/mocap/, against reading the file and parsing its numbers.
bench-import: build
	$(BUILD)/bench/jointlimits-bench-import data/mocap/*.bvh

## The service against the null (echo) server, side by side, on the headline
## scenarios (figures, not a test), the real server with its metrics off and
## on (`real+metrics`, a free port) and with its kernel capped at AVX2
## (`real+avx2`: most rented servers have no AVX-512) in the same run;
## bench-report regenerates bench/RESULTS.md.
bench-service: build
	$(BUILD)/bench/load/jointlimits-load \
	  --spawn null=$(BUILD)/bench/load/jointlimits-null-server \
	  --spawn real=$(BUILD)/server/jointlimits-server \
	  --spawn 'real+metrics=$(BUILD)/server/jointlimits-server --metrics-listen 127.0.0.1:0' \
	  --spawn 'real+avx2=$(BUILD)/server/jointlimits-server --simd avx2' \
	  --repeat 2 --duration 3 \
	  --scenarios 'S=1,W=32,B=1,J=30,clamp=1;S=1,W=8,B=64,J=30,clamp=1;S=1,W=1,B=1,J=30,clamp=1'

## Frames/s of the Python client against the C++ client on the same scenarios
## (bench/clients/compare.py; figures, not a test).
bench-clients: build
	/usr/bin/python3 bench/clients/compare.py $(BUILD)/server/jointlimits-server \
	  $(BUILD)/bench/jointlimits-client-fps

bench-report: build
	BUILD=$(BUILD) bench/report.sh

## The kernel's instructions per quaternion under callgrind (AVX2 path).
bench-icount: build
	BUILD=$(BUILD) bench/kernel_icount.sh

## The container image (docker/Dockerfile), with docker where an engine answers,
## podman otherwise: docker/build.sh. IMAGE names it.
IMAGE ?= jointlimits:latest
image:
	@JOINTLIMITS_IMAGE=$(IMAGE) docker/build.sh --jobs $(JOBS)

## Builds the image and tests it in a container from the host's Python client
## and CLI (docker/test-image.sh); CI runs it after `make test`.
test-image: deps
	@JOBS=$(JOBS) JOINTLIMITS_CLI=$${JOINTLIMITS_CLI:-$(BUILD)/client/cpp/jointlimits} docker/test-image.sh

## The sanitizer runs (scripts/sanitizers.sh): the whole suite under
## AddressSanitizer + UBSan (build/asan), the server tests and the concurrency
## test under ThreadSanitizer (build/tsan); fails on any sanitizer report.
## SANITIZERS="asan" or "tsan" runs one. CI runs it after test-image.
SANITIZERS ?=
test-sanitizers: deps
	@JOBS=$(JOBS) scripts/sanitizers.sh $(SANITIZERS)

## The libFuzzer targets (fuzz/run.sh, build/fuzz, clang): the committed
## corpus in fuzz/corpus/ replayed, then a seeded, bounded run of each target
## (FUZZ_SECONDS caps each, FUZZ_SEED=0 for a random seed). CI runs it last.
fuzz: deps
	@JOBS=$(JOBS) fuzz/run.sh

## Validates the Kubernetes manifests in docker/k8s/ (kubeconform, strict).
test-manifests:
	@docker/k8s/validate.sh

## The lint phase (scripts/lint.sh): clang-format check, clang-tidy on every
## translation unit of the project in $(BUILD) (built first; a TU found clean
## before with the same input is not checked again), buf lint and buf
## breaking against the last release tag. CI runs it after `make test`.
LINT_STEPS ?=
lint: build
	@scripts/install-deps.sh --lint
	@BUILD=$(BUILD) JOBS=$(JOBS) scripts/lint.sh $(LINT_STEPS)

## The one-lane build (preset scalar: Highway's EMU128 target only, no SIMD
## code compiled): the core's tests and every conformance vector.
test-scalar: deps
	@cmake --preset scalar >/dev/null
	@cmake --build build/scalar -j $(JOBS) --target jointlimits_core_tests jointlimits_reference_tests jointlimits_vector_tests
	@for t in core/jointlimits_core_tests core/jointlimits_reference_tests conformance/jointlimits_vector_tests; do \
	  echo "== build/scalar/tests/$$t"; build/scalar/tests/$$t --gtest_brief=1 || exit 1; done

format:
	@git ls-files '*.cc' '*.h' | xargs clang-format -i

clean:
	rm -rf build
