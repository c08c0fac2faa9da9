# lodglobe — the two commands of the README, plus the pieces they are made of.
#   make demo   install dependencies, build, build the default ETOPO5 hierarchy, serve it (prints the URL)
#   make test   install dependencies (apt, and npm for the glTF validator), build, run every test
#               (then the unit tests again under ASan + UBSan: make test-asan, and those that run
#               threads under ThreadSanitizer: make test-tsan)
BUILD    ?= build
ASAN_BUILD ?= $(BUILD)-asan
TSAN_BUILD ?= $(BUILD)-tsan
JOBS     ?= $(shell nproc)
CMAKE_FLAGS ?=
ETOPO    ?= /usr/share/ferret-vis/data/etopo5.cdf
DEMO_LEVEL ?= 8
DEMO_LOD ?= $(BUILD)/data/etopo5-l$(DEMO_LEVEL).lod
COADS    ?= /usr/share/ferret-vis/data/coads_climatology.cdf
DEMO_SST_LOD ?= $(BUILD)/data/sst-coads-jul-l6.lod
EGM96    ?= /usr/share/proj/egm96_15.gtx
DEMO_GEOID_LOD ?= $(BUILD)/data/geoid-egm96-l7.lod
WERROR   := $(if $(CI),ON,OFF)

.PHONY: all deps npm-deps configure build test configure-asan test-asan configure-tsan test-tsan demo bench clean

all: build

deps:
	@bash deploy/install-deps.sh all
	@bash deploy/install-npm.sh

# The npm packages (web/: three, draco3d, playwright-core; tests/tools/: the glTF validator) come
# with deps, before configure: CMake builds the browser client only when web/node_modules exists.
npm-deps: deps

$(BUILD)/build.ninja:
	cmake -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DLODGLOBE_WERROR=$(WERROR) $(CMAKE_FLAGS)

configure: deps $(BUILD)/build.ninja

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build npm-deps
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 1500
	@$(MAKE) --no-print-directory test-asan
	@$(MAKE) --no-print-directory test-tsan

# test-asan: the unit tests (only them) again, built with ASan + UBSan in $(ASAN_BUILD).
#   LODGLOBE_SANITIZE; build type None with -O1 and no debug info (compile time: reports still name
#   the functions, UBSan's the file and line); LODGLOBE_UNIT_TESTS_ONLY (no web/deploy/fuzz/bench/
#   integration targets or tests, so this ctest runs exactly the unit tests); only the
#   lodglobe_unit_tests target (not the server's Beast translation unit, which no unit test links).
#   Every sanitizer report (ASan, UBSan, a leak at exit) aborts that test with a non-zero status.
#   LODGLOBE_TEST_SMALL=1: the one unit test that takes minutes under the sanitizers runs at a
#   smaller size (tests/support/test_size.hpp).
# A separate step after the main ctest, not a ctest test of the main build: it is a second configure
# and compile, which inside `ctest -j` would compete for the cores with the other tests and count
# its compile time against a test timeout. Cold (empty ccache) it adds ~9 min; warm ~1 min.
# Configured every time (a few seconds when nothing changed): a $(ASAN_BUILD) left by an older
# setup must not keep other options (it would run every test, not the unit tests).
configure-asan: deps
	cmake -S . -B $(ASAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -DNDEBUG" \
	  -DLODGLOBE_SANITIZE=ON -DLODGLOBE_UNIT_TESTS_ONLY=ON -DLODGLOBE_WERROR=$(WERROR) $(CMAKE_FLAGS) >/dev/null

test-asan: configure-asan
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target lodglobe_unit_tests
	cd $(ASAN_BUILD) && ASAN_OPTIONS=halt_on_error=1:detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
	  LODGLOBE_TEST_SMALL=1 ctest --output-on-failure --no-tests=error -j $(JOBS) --timeout 1500

# test-tsan: the unit tests that run threads (tagged [threads]: the decoder on two threads, the
#   server's keyframe cache under concurrent requests) built with ThreadSanitizer in $(TSAN_BUILD),
#   -O1 with -g1 (line tables: a race report names both accesses' lines). A report is an error
#   (halt_on_error), so a data race fails the run. -w NoTests: no test matching the tag fails too.
#   Built like the ASan tree (only lodglobe_unit_tests); cold it adds ~8 min, warm well under one.
configure-tsan: deps
	cmake -S . -B $(TSAN_BUILD) -G Ninja -DCMAKE_BUILD_TYPE=None -DCMAKE_CXX_FLAGS="-O1 -g1 -DNDEBUG" \
	  -DLODGLOBE_TSAN=ON -DLODGLOBE_UNIT_TESTS_ONLY=ON -DLODGLOBE_WERROR=$(WERROR) $(CMAKE_FLAGS) >/dev/null

test-tsan: configure-tsan
	cmake --build $(TSAN_BUILD) -j $(JOBS) --target lodglobe_unit_tests
	TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 LODGLOBE_TEST_SMALL=1 \
	  $(TSAN_BUILD)/tests/lodglobe_unit_tests -w NoTests "[threads]"

# The paper's sphere data set, coastlines kept (tiered) down to a base a streaming client can take
# at once. The exact-L2 cost with lazy refresh, for half the error of the paper's cost at every
# count above the coastline's 29k vertices and a 14 % smaller stream (codec/README.md, "Which cost to
# use"); K = 1, whose errors measured those of K = 2 within -0.8 / +3.5 %, for a build a third as long as
# K = 2's (about a minute) and a stream the browser decodes 1.7 times as fast (codec/README.md, "Choosing K").
# Rebuilt when missing, unreadable (e.g. an older format) or made with other options than these:
# the options of the build that made it are kept beside it in $(DEMO_LOD).args (the server loads
# only .lod files), so a file from an older demo is replaced instead of being served for ever.
# Batch jobs ask glibc's malloc for transparent huge pages (where the kernel gives them on request,
# /sys/kernel/mm/transparent_hugepage/enabled = madvise): a 4 KiB page fault costs ~9 us on this
# VM, and a level-8 build or extract faults in hundreds of MB (server/README.md, "Huge pages").
HUGE_PAGES ?= glibc.malloc.hugetlb=1
DEMO_ARGS = --grid $(ETOPO):ROSE --icosphere $(DEMO_LEVEL) --keep-isovalue 0 --locks tiered --unlock-below 2x --base-vertices 4000 \
  --max-error 0.5 --cost l2 --cost-refresh lazy --k 1
# The second data set: COADS sea-surface temperature in July, a 2-degree grid with no data over land
# (the browser greys it out: codec/README.md, "Missing-value policy"), on the level-6 icosphere
# (110 km between vertices, finer than the grid's 220 km cells): a few seconds to build. Named so
# that it sorts after etopo5-*: the page opens the first data set of the list (sorted by id).
DEMO_SST_ARGS = --grid $(COADS):SST:6 --icosphere 6 --base-vertices 500 --max-error 0.01 --cost l2 --cost-refresh lazy --k 1
# The third: the EGM96 geoid (proj-data's GTX grid, 15' nodes), heights of the geoid above the
# ellipsoid from -107 to +85 m, on the level-7 icosphere (55 km between vertices: EGM96 is a model
# of spherical-harmonic degree 360, whose shortest half-wavelength is 0.5 degree, about as fine);
# the viewer opens it on the diverging map (FORMAT.md, display). About 8 s to build.
DEMO_GEOID_ARGS = --grid $(EGM96) --icosphere 7 --base-vertices 500 --max-error 0.01 --cost l2 --cost-refresh lazy --k 1
# $(call demo_lod,FILE,ARGS): builds FILE unless it is readable and was made with ARGS.
define demo_lod
if $(BUILD)/server/lodglobe info $(1) >/dev/null 2>&1 && [ "$$(cat $(1).args 2>/dev/null)" = "$(strip $(2))" ]; then \
	  echo "demo-data: $(1) is up to date (made with: $(strip $(2)))"; \
	else \
	  rm -f $(1).args && \
	  GLIBC_TUNABLES=$(HUGE_PAGES) $(BUILD)/server/lodglobe build $(2) --out $(1) && \
	  echo "$(strip $(2))" > $(1).args; \
	fi
endef
.PHONY: demo-data
demo-data: build
	@mkdir -p $(dir $(DEMO_LOD))
	@$(call demo_lod,$(DEMO_LOD),$(DEMO_ARGS))
	@$(call demo_lod,$(DEMO_SST_LOD),$(DEMO_SST_ARGS))
	@$(call demo_lod,$(DEMO_GEOID_LOD),$(DEMO_GEOID_ARGS))

DEMO_LISTEN ?= 127.0.0.1:8080
# The browser globe, when it has been built (web/); the API is served either way. Looked up when the
# recipe runs, after `build` has made it (a $(wildcard) would be evaluated before).
demo: build demo-data
	$(BUILD)/server/lodglobe info $(DEMO_LOD)
	@echo "demo: serving $(DEMO_LOD), $(DEMO_SST_LOD) and $(DEMO_GEOID_LOD) (pick them in the page) at http://$(DEMO_LISTEN)/ (API: http://$(DEMO_LISTEN)/api/v1/datasets; Ctrl-C stops)"
	@web=""; for d in $(BUILD)/web/dist $(BUILD)/web/site; do if [ -f "$$d/index.html" ]; then web="--web $$d"; break; fi; done; \
	  exec $(BUILD)/server/lodglobe serve --data $(dir $(DEMO_LOD)) --listen $(DEMO_LISTEN) $$web

bench: build
	@bash deploy/install-deps.sh bench
	bash tests/bench/run-all.sh $(BUILD)

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(TSAN_BUILD)
