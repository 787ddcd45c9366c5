# facemorph: the two set-up commands of the README are `make demo` and `make test`.
# Both install the Debian packages they need (apt-get, as root or through sudo).

JOBS       ?= 2
BUILD_DIR  ?= build/host
ASAN_DIR   ?= build/asan
CMAKE_ARGS ?=

HOST_PKGS := cmake g++ make pkg-config libeigen3-dev nlohmann-json3-dev libcli11-dev \
             libgtest-dev libgmock-dev libbenchmark-dev

SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: all deps build build-asan demo test test-host test-asan cross-test bench clean

all: build

# Installs only what is missing, so a prepared machine does not touch the network.
deps:
	@missing=$$(for p in $(HOST_PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -q && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q --no-install-recommends $$missing; \
	fi

build: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)
	cmake --build $(BUILD_DIR) -j$(JOBS)

build-asan: deps
	cmake -S . -B $(ASAN_DIR) -DCMAKE_BUILD_TYPE=Debug -DFM_SANITIZE=ON -DFM_BUILD_BENCHMARKS=OFF $(CMAKE_ARGS)
	cmake --build $(ASAN_DIR) -j$(JOBS)

demo: build
	$(BUILD_DIR)/tools/facemorph demo

test-host: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j$(JOBS)

test-asan: build-asan
	cd $(ASAN_DIR) && ctest --output-on-failure -j$(JOBS)

test: test-host test-asan

bench: build
	$(BUILD_DIR)/tests/bench/fm_bench_features

clean:
	rm -rf build
