# facemorph: the two set-up commands of the README are `make demo` and `make test`.
# Both install the Debian packages they need (apt-get, as root or through sudo).

JOBS       ?= 2
BUILD_DIR  ?= build/host
ASAN_DIR   ?= build/asan
CMAKE_ARGS ?=

HOST_PKGS := cmake ninja-build g++ make pkg-config libeigen3-dev nlohmann-json3-dev libcli11-dev \
             libgtest-dev libgmock-dev libbenchmark-dev libpng-dev libfreenect-dev libfreenect-bin \
             libopenni2-dev libusb-1.0-0-dev libsqlite3-dev libgpiod-dev systemd

# Ninja, not make, builds every tree (CMake reads CMAKE_GENERATOR for a new tree; an existing one
# keeps the generator it was made with): it compiles a target's units while the libraries it
# links are still building, where make's per-target order leaves a core idle behind the long
# units (the CLI's, the shape model's), and it spends less time in the build tool itself.
export CMAKE_GENERATOR ?= Ninja

SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# Cross build for the board (aarch64), tests run under qemu-aarch64 (toolchain/README.md).
CROSS_DIR        ?= build/board
CROSS_CMAKE_ARGS ?=
CROSS_TOOLCHAIN  := $(CURDIR)/toolchain/aarch64-linux-gnu.cmake
# arm64 (multiarch) -dev packages the board build links; header-only ones (Eigen3, nlohmann-json,
# CLI11) are arch "all" and come with HOST_PKGS.
CROSS_ARCH_PKGS  := libgtest-dev libgmock-dev libpng-dev libfreenect-dev libopenni2-dev libusb-1.0-0-dev libsqlite3-dev libgpiod-dev
CROSS_PKGS       := g++-aarch64-linux-gnu qemu-user $(addsuffix :arm64,$(CROSS_ARCH_PKGS))

.PHONY: all deps build build-asan demo test test-host test-asan cross-deps cross-build cross-test bench clean \
        kill-campaign kill-campaign-asan load-campaign load-campaign-asan \
        package-deps package package-test fuzz-deps fuzz-build fuzz bench-instructions

# Debian packages (issue 18, packaging/): dpkg-dev's tools, lintian; the clean-root test
# (packaging/clean-root-test.sh) also debootstrap, python3 (its sd_notify listener) and
# systemd-container (systemd-nspawn boots the root, so the units run under systemd); the
# arm64 check qemu-user (from cross-deps).
PKG_OUT       ?= build/deb
PKG_PKGS      := dpkg-dev lintian
PKG_TEST_PKGS := debootstrap python3 systemd-container
PKG_VERSION    = $(shell dpkg-parsechangelog -l packaging/debian/changelog -SVersion)

# $(call install_missing,PKGS): apt-get installs those of PKGS that are not installed.
define install_missing
@missing=$$(for p in $(1); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
if [ -n "$$missing" ]; then \
  echo "installing:$$missing"; \
  $(SUDO) apt-get update -q && $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; \
fi
endef

all: build

# Installs only what is missing, so a prepared machine does not touch the network.
deps:
	@missing=$$(for p in $(HOST_PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -q && $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; \
	fi

build: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)
	cmake --build $(BUILD_DIR) -j$(JOBS)

# Sanitizers on optimised code (-O2 -g1): the suites build 1 mm meshes and whole heads, which an
# -O0 build runs 5-10x slower; ASan and UBSan find the same faults at -O2. -g1 (line tables
# only) keeps file:line in the sanitizers' stack traces and compiles about 1.7x faster than -g
# (measured on algo/pose/head_pose.cpp: 51 s against 89 s, machine loaded).
ASAN_OPT := -O2 -g1 -DNDEBUG
build-asan: deps
	cmake -S . -B $(ASAN_DIR) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFM_SANITIZE=ON -DFM_BUILD_BENCHMARKS=OFF \
	  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$(ASAN_OPT)" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=$(ASAN_OPT)" $(CMAKE_ARGS)
	cmake --build $(ASAN_DIR) -j$(JOBS)

# The appliance end to end (tools/demo.sh): only the three programs it needs are built.
demo: deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)
	cmake --build $(BUILD_DIR) -j$(JOBS) --target facemorph facemorphd facemorphctl
	bash tools/demo.sh $(BUILD_DIR) demo-out

test-host: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j$(JOBS)

test-asan: build-asan
	cd $(ASAN_DIR) && ctest --output-on-failure -j$(JOBS)

# Like deps: adds the arm64 dpkg architecture and installs only what is missing.
cross-deps: deps
	@dpkg --print-foreign-architectures | grep -qx arm64 || { echo "adding dpkg architecture arm64"; $(SUDO) dpkg --add-architecture arm64; }
	@missing=$$(for p in $(CROSS_PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -q && $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends $$missing; \
	fi

cross-build: cross-deps
	cmake -S . -B $(CROSS_DIR) -DCMAKE_TOOLCHAIN_FILE=$(CROSS_TOOLCHAIN) -DCMAKE_BUILD_TYPE=Release \
	  -DFM_BUILD_BENCHMARKS=OFF $(CROSS_CMAKE_ARGS)
	cmake --build $(CROSS_DIR) -j$(JOBS)

# Runs the aarch64 tests under qemu-aarch64, except those labelled no-qemu (NO_QEMU "<reason>").
cross-test: cross-build
	@cd $(CROSS_DIR) && excluded=$$(ctest -N -L no-qemu | sed -n 's/^ *Test *#[0-9]*: /  /p'); \
	if [ -n "$$excluded" ]; then \
	  echo "cross-test: not run under qemu (label no-qemu):"; echo "$$excluded"; \
	  echo "cross-test: reasons (NO_QEMU in tests/):"; \
	  cd $(CURDIR) && grep -rnE --include=CMakeLists.txt '^[^#]*NO_QEMU "' tests | sed 's/^/  /'; \
	else echo "cross-test: no test is labelled no-qemu; running all under qemu"; fi; \
	echo "cross-test: tests left out of the qemu run inside a suite (QEMU_SKIP in tests/):"; \
	cd $(CURDIR) && grep -rnE --include=CMakeLists.txt '^[^#]*QEMU_SKIP(_WHY)? "' tests | sed 's/^/  /'
	cd $(CROSS_DIR) && ctest --output-on-failure --no-tests=error -j$(JOBS) -LE no-qemu

test: test-host test-asan cross-test

# The reliability campaigns (issue 20, docs/PROMISES.md): their long forms; make test runs short ones.
CYCLES    ?= 200
KILL_SEED ?= 1
kill-campaign: build
	$(BUILD_DIR)/tests/fm_kill_campaign --cycles $(CYCLES) --seed $(KILL_SEED)
kill-campaign-asan: build-asan
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp $(ASAN_DIR)/tests/fm_kill_campaign --cycles $(CYCLES) --seed $(KILL_SEED)
CLIENTS  ?= 50
SCANS    ?= 5
CONNECTS ?= 10000
load-campaign: build
	$(BUILD_DIR)/tests/fm_load_campaign --clients $(CLIENTS) --scans $(SCANS) --connects $(CONNECTS) --latency-goal-ms 50
load-campaign-asan: build-asan
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/sanitizers/lsan.supp $(ASAN_DIR)/tests/fm_load_campaign --clients $(CLIENTS) --scans $(SCANS) --connects $(CONNECTS)

# Fuzzing (issue 20 section 3, README "Fuzzing"): the libFuzzer targets of tests/fuzz, built by
# Debian's clang (with its libFuzzer and sanitizer runtimes, libclang-rt-dev; it compiles
# against g++ 12's libstdc++ and links the same Debian libraries) with
# -fsanitize=fuzzer,address,undefined in $(FUZZ_DIR), then each run FUZZ_SECONDS on a copy of
# its seed corpus by tests/fuzz/run.sh, which prints executions, coverage and findings per
# target and fails on any crash, leak or timeout. FUZZ_TARGETS= selects some (default: all).
FUZZ_DIR     ?= build/fuzz
FUZZ_SECONDS ?= 30
FUZZ_TARGETS ?=
FUZZ_PKGS    := clang libclang-rt-dev
fuzz-deps: deps
	$(call install_missing,$(FUZZ_PKGS))

fuzz-build: fuzz-deps
	CC=clang CXX=clang++ cmake -S . -B $(FUZZ_DIR) -DFM_FUZZ=ON \
	  -DFM_BUILD_TESTS=OFF -DFM_BUILD_TOOLS=OFF -DFM_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=$(ASAN_OPT)" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=$(ASAN_OPT)" $(CMAKE_ARGS)
	cmake --build $(FUZZ_DIR) -j$(JOBS) --target fm_fuzz

fuzz: fuzz-build
	FUZZ_SECONDS=$(FUZZ_SECONDS) bash tests/fuzz/run.sh $(FUZZ_DIR) $(FUZZ_TARGETS)

# Instructions per stage under callgrind (issue 19; docs/speed.md): valgrind installed, the
# build reconfigured so that it finds callgrind.h, the table printed and written to build/instructions.
bench-instructions: build
	$(call install_missing,valgrind)
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)
	cmake --build $(BUILD_DIR) -j$(JOBS) --target fm_bench_instructions
	bash tools/bench/instructions.sh $(BUILD_DIR) build/instructions

bench: build
	$(BUILD_DIR)/tests/bench/fm_bench_features
	$(BUILD_DIR)/tests/bench/fm_bench_recon
	$(BUILD_DIR)/tests/bench/fm_bench_landmarks
	$(BUILD_DIR)/tests/bench/fm_bench_pose

# The .debs for amd64 and arm64 (the arm64 ones cross-built, as cross-build does), then lintian
# on all of them (warnings and errors fail; the remaining tags are overridden with a reason in
# packaging/debian/*.lintian-overrides). Only the three programs are built (build/pkg-ARCH).
package-deps: cross-deps
	$(call install_missing,$(PKG_PKGS))

package: package-deps
	JOBS=$(JOBS) packaging/build-deb.sh amd64 $(PKG_OUT)
	JOBS=$(JOBS) packaging/build-deb.sh arm64 $(PKG_OUT)
	lintian --fail-on error,warning --display-info --show-overrides \
	  $(PKG_OUT)/facemorph*_$(PKG_VERSION)_amd64.deb $(PKG_OUT)/facemorph*_$(PKG_VERSION)_arm64.deb \
	  $(PKG_OUT)/facemorph-models_$(PKG_VERSION)_all.deb
	@ls -l $(PKG_OUT)/*_$(PKG_VERSION)_*.deb

# Slow (minutes; outside make test): a clean Debian 12 root by debootstrap, the amd64 packages
# installed with apt, the daemon run as its unit runs it, a scan, apt purge; then the arm64
# packages' dependencies resolved by apt as an arm64 system and the programs run under qemu
# (README "Packages and installation").
package-test: package
	$(call install_missing,$(PKG_TEST_PKGS))
	$(SUDO) packaging/clean-root-test.sh $(PKG_OUT)
	$(SUDO) packaging/arm64-root-test.sh $(PKG_OUT)

# --one-file-system: a clean-root test killed hard may leave the host's /dev bind-mounted in
# build/clean-root-*; rm must not descend into it.
clean:
	rm -rf --one-file-system build
