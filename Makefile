# terrain-atlas front door. Every target installs what it needs first.
#   make run            build and start atlasd on ./atlas.db
#   make test           build and run every test through ctest
#   make bench          build and run the benchmarks
#   make format         clang-format-14 -i over the tracked C++, prettier --write over web/
#   make format-check   clang-format-14 --dry-run --Werror over the tracked C++,
#                       prettier --check and eslint over web/ (what CI runs)
#   make fuzz           build the libFuzzer targets (fuzz/, clang-16, ASan+UBSan) in
#                       build-fuzz and run each for FUZZ_SECONDS (default 60)
#   make fuzz-ci        the same, each from its committed corpus with -seed=1 and a
#                       fixed -runs (fuzz/targets.txt): what CI runs; fails on a finding
#   SANITIZE=1          ASan+UBSan build in its own folder (build-asan), not in
#                       unity batches: each file proves it includes what it uses

SHELL := /bin/bash
SANITIZE ?= 0
BUILD_TYPE ?= RelWithDebInfo
ifeq ($(SANITIZE),1)
  BUILD_DIR ?= build-asan
  # No benches: they are not run under the sanitizers, and the plain build
  # already compiles each bench file on its own. -O1, as the sanitizers'
  # own documentation advises: a third less compile time than -O2 under
  # ASan (CI's longest step), with stacks as complete.
  CMAKE_FLAGS += -DTA_SANITIZE=ON -DTA_UNITY_BUILD=OFF -DTA_BUILD_BENCH=OFF \
                 "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
else
  BUILD_DIR ?= build
endif
JOBS ?= $(shell nproc)
DB ?= atlas.db
LISTEN ?= 127.0.0.1:8080

# Debian 12 packages, one per line of purpose (see README "Dependencies").
DEB_PACKAGES := \
  build-essential cmake ninja-build ccache pkg-config \
  libeigen3-dev libcgal-dev libgmp-dev libmpfr-dev \
  libdraco-dev libsqlite3-dev libzstd-dev liblz4-dev zlib1g-dev libssl-dev libcurl4-openssl-dev \
  libboost-dev libboost-system-dev nlohmann-json3-dev \
  libcli11-dev libspdlog-dev libfmt-dev \
  catch2 curl python3-jsonschema gdal-bin \
  chromium libgdal-dev libproj-dev clang-format-14 \
  postgresql-15 postgresql-15-postgis-3 libpq-dev
# Only `make bench` needs these: the source work's VTK pipeline, run beside ours, and wrk
# for the server's HTTP load.
BENCH_PACKAGES := python3-vtk9 python3-numpy wrk nginx-light
# Only `make fuzz` and `make fuzz-ci` need these: one pinned clang with libFuzzer and
# its sanitizer runtimes, and llvm-16's llvm-symbolizer for file:line in their reports.
FUZZ_PACKAGES := clang-16 libclang-rt-16-dev libfuzzer-16-dev llvm-16
# Node.js and npm bundle the web viewer (web/) and run the GLB checks (tests/js);
# Debian's, unless the machine has a node already.
NODE_PACKAGES := nodejs npm
# npm folders whose packages `make deps` installs exactly as their lockfiles pin them.
NPM_DIRS := web tests/js

.PHONY: deps deps-node deps-bench deps-fuzz configure build test run bench clean format format-check \
        fuzz-build fuzz fuzz-ci

# Installs the packages of $(1) that are missing; apt-get update only if any are.
define install_missing
	@missing=$$(for p in $(1); do \
	    dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q '^install ok installed' || echo $$p; \
	  done); \
	if [ -n "$$missing" ]; then \
	  echo "installing:" $$missing; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi
endef

deps:
	$(call install_missing,$(DEB_PACKAGES))
	@command -v node >/dev/null || $(MAKE) --no-print-directory deps-node
	@command -v npm >/dev/null || { echo "make deps: node is here but npm is not; install npm" >&2; exit 1; }
	@# npm ci where the packages are missing or the lockfile changed since they were installed;
	@# never into a link to another checkout's packages: npm ci empties the folder the link
	@# points to (every checkout sharing it loses its packages) before it replaces the link.
	@for d in $(NPM_DIRS); do \
	  if [ -L $$d/node_modules ]; then \
	    echo "$$d/node_modules is a link to $$(readlink $$d/node_modules): its checkout installs it"; \
	  elif [ ! -d $$d/node_modules ] || [ $$d/package-lock.json -nt $$d/node_modules ]; then \
	    echo "installing $$d/node_modules (npm ci)"; \
	    (cd $$d && npm ci --no-audit --no-fund) && touch $$d/node_modules || exit 1; \
	  fi; \
	done

deps-node:
	$(call install_missing,$(NODE_PACKAGES))

deps-bench:
	$(call install_missing,$(BENCH_PACKAGES))

deps-fuzz:
	$(call install_missing,$(FUZZ_PACKAGES))

$(BUILD_DIR)/build.ninja: | deps
	cmake -S . -B $(BUILD_DIR) -G Ninja -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) $(CMAKE_FLAGS)

configure: deps $(BUILD_DIR)/build.ninja

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS) --timeout 900

run: build
	@BUILD_DIR=$(BUILD_DIR) DB=$(DB) LISTEN=$(LISTEN) tools/run.sh

bench: build deps-bench
	@BUILD_DIR=$(BUILD_DIR) bench/run.sh

# The fuzzers' own build tree: clang-16 only, the libraries with
# -fsanitize=fuzzer-no-link,address,undefined and the targets with
# -fsanitize=fuzzer (TA_FUZZ=ON builds nothing else). -O1 with asserts on
# (no NDEBUG): a broken invariant is a finding too.
FUZZ_DIR ?= build-fuzz
FUZZ_SECONDS ?= 60

$(FUZZ_DIR)/build.ninja: | deps deps-fuzz
	cmake -S . -B $(FUZZ_DIR) -G Ninja -DCMAKE_CXX_COMPILER=clang++-16 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DTA_FUZZ=ON

fuzz-build: deps deps-fuzz $(FUZZ_DIR)/build.ninja
	cmake --build $(FUZZ_DIR) -j $(JOBS)

fuzz: fuzz-build
	fuzz/run.sh $(FUZZ_DIR) time $(FUZZ_SECONDS)

fuzz-ci: fuzz-build
	fuzz/run.sh $(FUZZ_DIR) ci

CLANG_FORMAT ?= clang-format-14
# The web viewer's sources, laid out by prettier 3 and linted by eslint 9
# (web/.prettierrc.json, web/eslint.config.js), both pinned in web/package.json
# and installed by `make deps` (npm ci in web/).
WEB_FORMATTED := src build.mjs eslint.config.js index.html package.json .prettierrc.json
WEB_BIN := node_modules/.bin

define need_web_tools
	@[ -x web/$(WEB_BIN)/prettier ] && [ -x web/$(WEB_BIN)/eslint ] || \
	  { echo "web/node_modules has no prettier or eslint: run make deps (npm ci in web/)" >&2; exit 1; }
endef

format:
	git ls-files '*.cpp' '*.hpp' | xargs $(CLANG_FORMAT) -i
	$(need_web_tools)
	cd web && $(WEB_BIN)/prettier --write --log-level warn $(WEB_FORMATTED)

# Changes nothing; fails listing every file (and line) .clang-format would
# change, every web file prettier would change, and every eslint finding.
format-check:
	git ls-files '*.cpp' '*.hpp' | xargs $(CLANG_FORMAT) --dry-run --Werror
	$(need_web_tools)
	cd web && $(WEB_BIN)/prettier --check --log-level warn $(WEB_FORMATTED)
	cd web && $(WEB_BIN)/eslint --max-warnings 0 .

clean:
	rm -rf build build-asan build-fuzz
