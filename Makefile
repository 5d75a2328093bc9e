# The two commands of the README: `make run` and `make test`. Each installs
# what is missing (scripts/install-deps.sh), configures and builds first.
PRESET ?= release
BUILD  := build/$(PRESET)
JOBS   ?= 2
LISTEN ?= 127.0.0.1:50051
DATA   ?= var/jointlimits

.PHONY: all deps configure build run test bench format clean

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
test: build
	@cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

## The core's benchmark (figures, not a test).
bench: build
	$(BUILD)/bench/jointlimits-bench

format:
	@git ls-files '*.cc' '*.h' | xargs clang-format -i

clean:
	rm -rf build
