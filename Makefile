# SPDX-License-Identifier: MIT
# omnisim build. `make` builds the library and the CLI into build/,
# `make test` runs the whole test suite (plain, then under ASan/UBSan),
# `make bench` the benchmarks, `make install` installs (PREFIX, DESTDIR).

# One version, in include/omnisim/omnisim.h; the ABI version (part of every
# exported name: omni_step_d7) in include/omnisim/scalar.h.
VERSION := $(shell sed -n 's/^\#define OMNISIM_VERSION "\(.*\)"/\1/p' include/omnisim/omnisim.h)
ABI_VERSION := $(shell sed -n 's/^\#define OMNI_ABI_VERSION \([0-9]*\)/\1/p' include/omnisim/scalar.h)
PREFIX ?= /usr/local
LIBDIR ?= $(PREFIX)/lib
DESTDIR ?=
# The model's number type (docs/numeric.md): double (the host default),
# float (-DOMNI_NUM_FLOAT, for an MCU with a single-precision FPU) or fixed
# (-DOMNI_NUM_FIXED, Q31.32 integers, for an MCU without an FPU). Each type
# builds in its own folder: build/ for double, build-float/, build-fixed/.
NUM ?= double
NUM_CPPFLAGS_double :=
NUM_CPPFLAGS_float := -DOMNI_NUM_FLOAT
NUM_CPPFLAGS_fixed := -DOMNI_NUM_FIXED
ifeq ($(filter $(NUM),double float fixed),)
$(error NUM=$(NUM): the number types are double, float and fixed)
endif
NUM_CPPFLAGS := $(NUM_CPPFLAGS_$(NUM))
BUILD ?= $(if $(filter double,$(NUM)),build,build-$(NUM))

CC ?= cc
OPT ?= -O3
WARN := -std=c99 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wsign-conversion \
        -Wdouble-promotion -Wfloat-equal -Wundef -Wcast-align -Wstrict-prototypes \
        -Wmissing-prototypes -Wpointer-arith -Wwrite-strings -Wvla
CPPFLAGS_ALL := -D_POSIX_C_SOURCE=200809L $(NUM_CPPFLAGS)
# Include paths per folder: lib/ sees only the public headers (and its own),
# so that the library cannot include a CLI header.
INCLUDES := -Iinclude
# Debian's hardening, as dpkg-buildflags gives it on Debian 12 (checked by
# hardening-check, tests/test_cli.c): fortified libc calls, stack protector,
# position-independent executable, full RELRO. Not in the sanitizer builds:
# _FORTIFY_SOURCE's checks hide accesses from ASan.
HARDEN ?= $(if $(SANITIZE),no,yes)
HARDEN_CPPFLAGS_yes := -D_FORTIFY_SOURCE=2
HARDEN_CFLAGS_yes := -fstack-protector-strong -fPIE
HARDEN_LDFLAGS_yes := -pie -Wl,-z,relro,-z,now
CPPFLAGS_ALL += $(HARDEN_CPPFLAGS_$(HARDEN))
# -ffp-contract=off: no fused multiply-adds, so that every build and every
# instantiation of a kernel rounds the same way (bit-identical runs).
CFLAGS_ALL := $(WARN) $(OPT) -fno-math-errno -ffp-contract=off -fopenmp-simd -g $(HARDEN_CFLAGS_$(HARDEN)) $(SANITIZE) $(CFLAGS)
LDFLAGS_ALL := $(HARDEN_LDFLAGS_$(HARDEN)) $(SANITIZE) $(LDFLAGS)

PKGS_CLI := inih libpng cminpack freetype2
PKGS_TEST := check

LIB_SRC := $(wildcard lib/*.c)
CLI_SRC := $(sort $(shell find cli -name '*.c'))
CLI_MAIN := cli/main.c
CLI_CORE := $(filter-out $(CLI_MAIN),$(CLI_SRC))
TEST_SRC := $(wildcard tests/*.c) $(wildcard tests/harness/*.c)
BENCH_SRC := bench/bench_model.c

LIB_OBJ := $(LIB_SRC:%.c=$(BUILD)/%.o)
# The live view's page is compiled in (cli/view/page.html as view_page[], scripts/embed.py).
CLI_CORE_OBJ := $(CLI_CORE:%.c=$(BUILD)/%.o) $(BUILD)/gen/view_page.o
TEST_OBJ := $(TEST_SRC:%.c=$(BUILD)/%.o)
BENCH_OBJ := $(BENCH_SRC:%.c=$(BUILD)/%.o)

LIBA := $(BUILD)/libomnisim.a
CLI := $(BUILD)/omnisim
# OSMesa and libmicrohttpd: opened at run time (cli/plot/gl_loader.c, cli/view/mhd_loader.c)
CLI_LIBS = $(shell pkg-config --libs $(PKGS_CLI)) -pthread -ldl -lm
TEST_RUNNER := $(BUILD)/tests/run-tests
BENCH := $(BUILD)/bench/omnisim-bench
# The sweep's yardstick: a bare fixed-step RK4 loop over the same equations (bench/rk4_yardstick.c).
YARDSTICK := $(BUILD)/bench/omnisim-rk4-yardstick

.PHONY: all test test-unit test-sanitize test-float float-build test-fixed fixed-build test-sanitize-fixed bench \
        install uninstall clean deps

all: $(LIBA) $(CLI) $(BUILD)/omnisim.pc $(BUILD)/omnisim.1

# Header dependencies from the compiler (-MMD -MP): a change to a header
# rebuilds what includes it, and nothing else.
$(BUILD)/%.o: %.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(INCLUDES) $(CPPFLAGS) $(CFLAGS_ALL) $(EXTRA_WARN) $(FILE_CFLAGS) -MMD -MP -c $< -o $@

# The batch's lanes compute both arms of their selects (the arctangent's
# reduction, series or arctangent) and keep one: GCC vectorises such code only
# when it may evaluate a floating-point operation whose flags nobody reads. The
# values are the same IEEE operations (tests/test_batch.c: bit for bit).
LANE_SRC := lib/integrate_lanes.c lib/metrics_lanes.c
$(LANE_SRC:%.c=$(BUILD)/%.o): FILE_CFLAGS := -fno-trapping-math

$(BUILD)/cli/%.o $(BUILD)/tests/%.o $(BUILD)/bench/%.o $(BUILD)/fmu/%.o: INCLUDES := -Iinclude -Icli
$(BUILD)/gen/view_page.c: cli/view/page.html scripts/embed.py
	@mkdir -p $(dir $@)
	python3 scripts/embed.py view_page $< > $@.tmp && mv $@.tmp $@
$(BUILD)/gen/view_page.o: $(BUILD)/gen/view_page.c
	$(CC) $(CPPFLAGS_ALL) $(CPPFLAGS) $(CFLAGS_ALL) -c $< -o $@

# MINPACK's header lives in its own folder (cminpack.pc says where); libmicrohttpd's too, on some systems
$(BUILD)/cli/fit/%.o: INCLUDES := -Iinclude -Icli $(shell pkg-config --cflags-only-I cminpack 2>/dev/null)
$(BUILD)/cli/view/%.o: INCLUDES := -Iinclude -Icli $(shell pkg-config --cflags-only-I libmicrohttpd 2>/dev/null)
# FreeType's headers live in their own folder (freetype2.pc says where)
$(BUILD)/cli/plot/text.o: INCLUDES := -Iinclude -Icli $(shell pkg-config --cflags-only-I freetype2)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)

# Check's assertion macros mix integer and floating types freely. In the
# fixed build -Wconversion stays on: an omni_real is an integer there, and a
# test that passed it to a double without omni_to_double() would be wrong.
TEST_CONVERSION_double := -Wno-conversion
TEST_CONVERSION_float := -Wno-conversion
TEST_CONVERSION_fixed :=
$(BUILD)/tests/%.o: EXTRA_WARN := $(TEST_CONVERSION_$(NUM)) -Wno-sign-conversion -Wno-double-promotion -Wno-float-equal
# The test firmware is written as firmware: the strict flags, like lib/.
$(BUILD)/tests/harness/%.o: EXTRA_WARN :=

$(LIBA): $(LIB_OBJ)
	@mkdir -p $(dir $@)
	rm -f $@
	ar rcs $@ $^

# The CLI minus main() is an archive too, so the tests link its modules.
$(BUILD)/libomnisim-cli.a: $(CLI_CORE_OBJ)
	rm -f $@
	ar rcs $@ $^

$(CLI): $(BUILD)/cli/main.o $(BUILD)/libomnisim-cli.a $(LIBA)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) -o $@

SUBSTITUTE = sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@LIBDIR@|$(LIBDIR)|g' -e 's|@VERSION@|$(VERSION)|g' \
                 -e 's|@NUM_CFLAGS@|$(NUM_CPPFLAGS)|g'
$(BUILD)/omnisim.pc: omnisim.pc.in Makefile include/omnisim/omnisim.h
	@mkdir -p $(dir $@)
	$(SUBSTITUTE) $< > $@

$(BUILD)/omnisim.1: man/omnisim.1 Makefile include/omnisim/omnisim.h
	@mkdir -p $(dir $@)
	$(SUBSTITUTE) $< > $@

$(TEST_RUNNER): $(TEST_OBJ) $(BUILD)/libomnisim-cli.a $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) $(shell pkg-config --libs $(PKGS_TEST)) -o $@

$(BENCH): $(BENCH_OBJ) $(BUILD)/bench/bench_scenario.o $(BUILD)/libomnisim-cli.a $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) -o $@

$(YARDSTICK): $(BUILD)/bench/rk4_yardstick.o $(BUILD)/bench/bench_scenario.o $(BUILD)/libomnisim-cli.a $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) -o $@

# The suite, then the same suite built with ASan and UBSan in its own folder,
# then with clang's sanitizers, the fuzzing corpus replayed, the suite against
# the float and the fixed-point builds (per-build tolerances: tests/test_util.h),
# the fixed-point one under the sanitizers too, then the Cortex-M images under
# qemu against the host builds of their number types (test-mcu), the batch's
# lane kernel as each of its x86-64 builds (test-lanes), then the Debian
# packages (test-deb).
#
# Which run covers what. Every run has every suite, with two exceptions. The
# test case tagged vm (serve/socketcan: the SocketCAN backend on vcan0 in a qemu
# VM, 4 to 5 minutes under TCG, most of a run) is in test-unit (double) and
# test-sanitize (double, gcc's ASan and UBSan) only. The others leave it out with
# CK_EXCLUDE_TAGS=vm (TEST_EXCLUDE_TAGS): Check then neither runs nor counts it, so
# it is no skip, and CI=true, where a skip fails, stays as strict (the second, tag http, is
# below). What the VM adds
# is transport_socketcan.c and the kernel's vcan, the same code whatever the number
# type; each number type's frames are checked in every run by the C socketcand
# clients (serve/tcp), python-can over TCP (serve/python_can) and the codec and DBC
# suites (can), and clang's extra checks and the fixed build's UBSan see the
# server's code through those. So:
#   test-unit, test-sanitize                          everything, the VM included
#   test-sanitize-clang                               everything but the VM
#   test-float, test-fixed, test-sanitize-fixed       everything but the VM and the live view's
#                                                     HTTP cases (tag http: python-can, Chromium and
#                                                     hostile clients against the HTTP server, whose
#                                                     code is the same whatever the number type; the
#                                                     samples it serves are the CSV's, which those runs
#                                                     check)
#
# The parts run TEST_JOBS at a time (default 2, the cores CI has): each builds in
# a folder of its own, the servers under test take free ports (port 0), the
# python venv (tests/python/venv.sh) and the VM's kernel cache (tests/vcan/vm-run)
# are prepared under a lock, and the two VM runs boot one single-CPU VM each. They
# are listed longest first, so that the short ones fill in behind; -Otarget
# prints each part's output whole when it ends.
TEST_JOBS ?= 2
TEST_PARTS := test-sanitize test-unit test-sanitize-clang test-sanitize-fixed test-deb test-float test-fixed \
              test-fuzz test-mcu test-realtime test-lanes
test:
	$(MAKE) --no-print-directory -j$(TEST_JOBS) -Otarget $(TEST_PARTS)

# Test cases left out of a run, by their Check tags (tests/suites.h).
TEST_EXCLUDE_TAGS ?=

# Under the sanitizers OSMesa renders on one thread (LP_NUM_THREADS=0):
# LeakSanitizer stops every thread at exit to scan, and with llvmpipe's
# rasterizer threads its tracer has crashed (signal 11) in a loaded run.
#
# The FMU (tag fmu) is built and tested in the double builds only (FMI's Real is
# a double); FMPy (tag fmpy) loads it into python, which the sanitizer builds'
# .so cannot go into without their runtime, so it runs in the plain build: the
# C host (tests/test_fmu.c) is what runs the FMU under ASan and UBSan.
FMU_TEST_EXCLUDE := $(if $(filter double,$(NUM)),$(if $(SANITIZE),fmpy),fmu fmpy)
# The fit's 20-draw statistics of its intervals (tag fit_coverage) test the model and the
# errors, not memory: the sanitizer builds, where it would take minutes, run the fit suite's
# other cases (a whole fit each) and leave it out.
FMU_TEST_EXCLUDE += $(if $(SANITIZE),fit_coverage)
test-unit: $(TEST_RUNNER) $(CLI) $(if $(filter double,$(NUM)),$(FMU))
	$(if $(SANITIZE),LP_NUM_THREADS=0) OMNISIM_CLI=$(abspath $(CLI)) OMNISIM_ROOT=$(CURDIR) \
	    OMNISIM_FMU=$(abspath $(FMU_DIR)) OMNISIM_SANITIZE="$(SANITIZE)" \
	    CK_EXCLUDE_TAGS="$(strip $(TEST_EXCLUDE_TAGS) $(FMU_TEST_EXCLUDE))" $(TEST_RUNNER)

test-sanitize:
	$(MAKE) --no-print-directory BUILD=build-sanitize$(if $(filter double,$(NUM)),,-$(NUM)) OPT=-O1 \
	    SANITIZE="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
	    test-unit

# The suite built with clang's sanitizers in its own folder: gcc's UBSan has
# no float-cast-overflow (a real too large for its integer type) and no
# pointer-overflow (an offset that wraps) check.
.PHONY: test-sanitize-clang
test-sanitize-clang:
	$(MAKE) --no-print-directory CC=clang BUILD=build-sanitize-clang$(if $(filter double,$(NUM)),,-$(NUM)) \
	    OPT=-O1 SANITIZE="-fsanitize=address,undefined,float-cast-overflow,pointer-overflow \
	    -fno-sanitize-recover=all -fno-omit-frame-pointer" TEST_EXCLUDE_TAGS=vm test-unit

# One build of build-float/ for both test-float and test-mcu (safe under -j).
float-build:
	$(MAKE) --no-print-directory NUM=float BUILD=build-float build-float/omnisim build-float/tests/run-tests

test-float: float-build
	$(MAKE) --no-print-directory NUM=float BUILD=build-float TEST_EXCLUDE_TAGS="vm http" test-unit

# The fixed-point build under UBSan too: its integer arithmetic must never
# overflow (q32.h keeps 3 bits of headroom; a wrap would be undefined).
test-sanitize-fixed:
	$(MAKE) --no-print-directory NUM=fixed TEST_EXCLUDE_TAGS="vm http" test-sanitize

fixed-build:
	$(MAKE) --no-print-directory NUM=fixed BUILD=build-fixed build-fixed/omnisim build-fixed/tests/run-tests

test-fixed: fixed-build
	$(MAKE) --no-print-directory NUM=fixed BUILD=build-fixed TEST_EXCLUDE_TAGS="vm http" test-unit

# The batch's lane kernel as each of its x86-64 builds (lib/kernel.h: the
# baseline, AVX2, x86-64-v4) against the scalar step, bit for bit (the batch
# suite) and in the team (the team suite): the suite's other runs test only the
# build this processor chooses. Each is its own runner, the double build with
# the kernel pinned (OMNI_LANE_ISA); a build this processor cannot run is left
# out with the reason printed (no skip: no package installs an instruction set).
LANE_ISAS := 0 1 2
LANE_ISA_NAME_0 := the baseline (SSE2)
LANE_ISA_NAME_1 := AVX2
LANE_ISA_NAME_2 := x86-64-v4 (AVX-512)
LANE_ISA_FLAGS_0 :=
LANE_ISA_FLAGS_1 := avx2
LANE_ISA_FLAGS_2 := avx2 fma avx512f avx512bw avx512cd avx512dq avx512vl
LANE_LIB_OBJ := $(filter-out $(LANE_SRC:%.c=$(BUILD)/%.o),$(LIB_OBJ))
LANE_PINNED = $(LANE_SRC:lib/%.c=$(BUILD)/lanes/isa$(1)/%.o)
# (kept: make would delete them as a pattern chain's intermediates)
.SECONDARY: $(foreach i,$(LANE_ISAS),$(call LANE_PINNED,$(i)))
$(BUILD)/lanes/isa%/integrate_lanes.o: lib/integrate_lanes.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) -DOMNI_LANE_ISA=$* -Iinclude $(CPPFLAGS) $(CFLAGS_ALL) \
	    -fno-trapping-math -MMD -MP -c $< -o $@
$(BUILD)/lanes/isa%/metrics_lanes.o: lib/metrics_lanes.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) -DOMNI_LANE_ISA=$* -Iinclude $(CPPFLAGS) $(CFLAGS_ALL) \
	    -fno-trapping-math -MMD -MP -c $< -o $@
$(BUILD)/lanes/isa%/run-tests: $(TEST_OBJ) $(BUILD)/libomnisim-cli.a $(LANE_LIB_OBJ) $(BUILD)/lanes/isa%/integrate_lanes.o \
	    $(BUILD)/lanes/isa%/metrics_lanes.o
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) $(shell pkg-config --libs $(PKGS_TEST)) -o $@
define lane_isa_run
@if [ -z "$(LANE_ISA_FLAGS_$(1))" ] || \
	    [ $$(grep -m1 '^flags' /proc/cpuinfo | tr ' ' '\n' | grep -cxE '$(subst $() ,|,$(LANE_ISA_FLAGS_$(1)))') \
	      -eq $(words $(LANE_ISA_FLAGS_$(1))) ]; then \
	    echo "test-lanes: the lane kernel built for $(LANE_ISA_NAME_$(1))"; \
	    OMNISIM_CLI=$(abspath $(CLI)) OMNISIM_ROOT=$(CURDIR) $(BUILD)/lanes/isa$(1)/run-tests batch team metrics; \
	else \
	    echo "test-lanes: not run for $(LANE_ISA_NAME_$(1)): this processor lacks it (needs $(LANE_ISA_FLAGS_$(1)))"; \
	fi
endef
.PHONY: test-lanes
LANE_GCC := $(shell $(CC) -v 2>&1 | grep -q '^gcc version' && echo yes)
ifeq ($(shell uname -m)-$(NUM)-$(LANE_GCC),x86_64-double-yes)
test-lanes: $(foreach i,$(LANE_ISAS),$(BUILD)/lanes/isa$(i)/run-tests) $(CLI)
	$(call lane_isa_run,0)
	$(call lane_isa_run,1)
	$(call lane_isa_run,2)
else
test-lanes:
	@echo "test-lanes: the lane kernel has one build here (only GCC on x86-64 builds several)"
endif

bench: $(BENCH) $(CLI)
	OMNISIM_CLI=$(abspath $(CLI)) $(BENCH) scenarios/paper_fig5.ini
	$(BENCH) scenarios/hard_stop.ini --accuracy
	$(BENCH) scenarios/hard_stop.ini --accuracy 0.00025

deps:
	scripts/install-deps.sh

install: all fmu
	install -d $(DESTDIR)$(LIBDIR)/pkgconfig $(DESTDIR)$(PREFIX)/include/omnisim \
	    $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/share/omnisim/scenarios \
	    $(DESTDIR)$(PREFIX)/share/man/man1 $(DESTDIR)$(PREFIX)/share/bash-completion/completions
	install -m 644 $(LIBA) $(DESTDIR)$(LIBDIR)/
	install -m 644 include/omnisim/*.h $(DESTDIR)$(PREFIX)/include/omnisim/
	$(SUBSTITUTE) omnisim.pc.in > $(DESTDIR)$(LIBDIR)/pkgconfig/omnisim.pc
	install -m 755 $(CLI) $(DESTDIR)$(PREFIX)/bin/
	install -m 644 scenarios/*.ini scenarios/*.csv $(DESTDIR)$(PREFIX)/share/omnisim/scenarios/
	install -m 644 omnisim.dbc omnisim.eds $(FMU) $(DESTDIR)$(PREFIX)/share/omnisim/
	$(SUBSTITUTE) man/omnisim.1 > $(DESTDIR)$(PREFIX)/share/man/man1/omnisim.1
	install -m 644 completion/omnisim $(DESTDIR)$(PREFIX)/share/bash-completion/completions/

uninstall:
	rm -rf $(DESTDIR)$(PREFIX)/include/omnisim $(DESTDIR)$(PREFIX)/share/omnisim
	rm -f $(DESTDIR)$(LIBDIR)/libomnisim.a $(DESTDIR)$(LIBDIR)/pkgconfig/omnisim.pc \
	    $(DESTDIR)$(PREFIX)/bin/omnisim $(DESTDIR)$(PREFIX)/share/man/man1/omnisim.1 \
	    $(DESTDIR)$(PREFIX)/share/bash-completion/completions/omnisim

clean:
	rm -rf build build-*

# ---- The FMU (fmu/, docs/fmu.md) ---------------------------------------------
# `make fmu` builds $(BUILD)/omnisim.fmu, FMI 2.0 co-simulation: the library and
# fmu/ compiled position-independent, with hidden symbols but the fmi2 functions,
# into binaries/linux64/omnisim.so; modelDescription.xml written by fmu/describe
# from the variable list (the library's parameter table, the CSV's columns);
# sources/ with every file to build the binary elsewhere (docs/fmu.md says how);
# the licences in documentation/licenses/. The unpacked FMU is $(FMU_DIR).
FMU := $(BUILD)/omnisim.fmu
FMU_DIR := $(BUILD)/omnisim-fmu
FMU_SO := $(FMU_DIR)/binaries/linux64/omnisim.so
FMU_SRC := fmu/omnisim_fmu.c fmu/variables.c
FMU_PIC_OBJ := $(LIB_SRC:%.c=$(BUILD)/pic/%.o) $(FMU_SRC:%.c=$(BUILD)/pic/%.o)
FMU_LDFLAGS := -shared -Wl,-z,relro,-z,now $(if $(SANITIZE),,-Wl,--no-undefined -s)
.PHONY: fmu

$(BUILD)/pic/%.o: %.c Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(INCLUDES) $(CPPFLAGS) $(CFLAGS_ALL) -fPIC -fvisibility=hidden -MMD -MP -c $< -o $@
$(BUILD)/pic/fmu/%.o: INCLUDES := -Iinclude -Icli

$(FMU_SO): $(FMU_PIC_OBJ)
	@mkdir -p $(dir $@)
	$(CC) $(FMU_LDFLAGS) $(SANITIZE) $(LDFLAGS) $^ -lm -o $@

$(BUILD)/fmu/describe: $(BUILD)/fmu/describe.o $(BUILD)/fmu/variables.o $(LIBA)
	$(CC) $(LDFLAGS_ALL) $^ -lm -o $@

$(FMU_DIR)/modelDescription.xml: $(BUILD)/fmu/describe
	@mkdir -p $(dir $@)
	$< $(notdir $(filter %.c,$(LIB_SRC) $(FMU_SRC))) > $@.tmp && mv $@.tmp $@

$(FMU_DIR)/sources.stamp: $(LIB_SRC) $(wildcard lib/*.h) $(FMU_SRC) fmu/variables.h $(wildcard include/omnisim/*.h) \
                          $(wildcard fmu/fmi2/*) cli/csv/columns.h LICENSE Makefile
	rm -rf $(FMU_DIR)/sources $(FMU_DIR)/documentation
	mkdir -p $(FMU_DIR)/sources/omnisim $(FMU_DIR)/sources/fmi2 $(FMU_DIR)/sources/csv \
	    $(FMU_DIR)/documentation/licenses
	cp $(LIB_SRC) $(wildcard lib/*.h) $(FMU_SRC) fmu/variables.h $(FMU_DIR)/sources/
	cp include/omnisim/*.h $(FMU_DIR)/sources/omnisim/
	cp fmu/fmi2/*.h $(FMU_DIR)/sources/fmi2/
	cp cli/csv/columns.h $(FMU_DIR)/sources/csv/
	cp LICENSE $(FMU_DIR)/documentation/licenses/omnisim.txt
	cp fmu/fmi2/LICENSE.txt $(FMU_DIR)/documentation/licenses/fmi2-headers.txt
	touch $@

$(FMU): $(FMU_SO) $(FMU_DIR)/modelDescription.xml $(FMU_DIR)/sources.stamp scripts/fmu-pack.py
	python3 scripts/fmu-pack.py $(FMU_DIR) $@

fmu: $(FMU)

# ---- Debian package (debian/) ----------------------------------------------
# `make deb` builds omnisim and libomnisim-dev with Debian's own tools, without
# root, from a copy of the tree in build-deb/ (the changelog is written there
# from the version), and runs lintian on them; `make test-deb` installs them
# into a scratch root and uses them (tests/package/deb-test.sh).
DEB_DIR := build-deb/omnisim-$(VERSION)
.PHONY: deb test-deb
deb:
	rm -rf build-deb
	mkdir -p $(DEB_DIR)
	tar -cf - --exclude='./build' --exclude='./build-*' --exclude='./out' --exclude='./.git' . | \
	    tar -C $(DEB_DIR) -xf -
	scripts/deb-changelog.sh $(VERSION) CHANGELOG.md > $(DEB_DIR)/debian/changelog
	cd $(DEB_DIR) && dpkg-buildpackage -us -uc -b --no-sign > ../dpkg-buildpackage.log 2>&1 || \
	    { tail -40 ../dpkg-buildpackage.log; exit 1; }
	lintian --fail-on error build-deb/*.changes
	@ls build-deb/*.deb

test-deb: deb
	tests/package/deb-test.sh build-deb $(VERSION)

# ---- Cortex-M images (docs/mcu.md) ------------------------------------------
# `make mcu` cross-compiles the library for each target with its number type and
# reports sizes, worst-case stack of a step and instructions per step;
# `make test-mcu` runs the test firmware (mcu/fig5.c: paper_fig5's parameters)
# under qemu-system-arm and compares its trajectory with the host build's.
MCU_CC := arm-none-eabi-gcc
MCU_TARGETS := m4f m0plus m0plus-rt
MCU_ARCH_m4f := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
MCU_ARCH_m0plus := -mcpu=cortex-m0plus -mthumb
MCU_ARCH_m0plus-rt := $(MCU_ARCH_m0plus)
MCU_NUM_m4f := float
MCU_NUM_m0plus := fixed
MCU_NUM_m0plus-rt := fixed
# The M0+ images keep one copy of q32.h's routines (lib/q32.c); m0plus-rt is
# the real-time profile (docs/mcu.md): three wheels, the 32-bit kernel only.
MCU_DEFS_m0plus := -DOMNI_Q32_EXTERN
MCU_DEFS_m0plus-rt := -DOMNI_Q32_EXTERN -DOMNI_RT32
MCU_LABEL_m4f := Cortex-M4F, float on the FPU (qemu mps2-an386)
MCU_LABEL_m0plus := Cortex-M0+, fixed point Q31.32, integer only (qemu microbit)
MCU_LABEL_m0plus-rt := Cortex-M0+, the real-time profile OMNI_RT32, integer only (qemu microbit)
# The step each report is rooted at: its ABI name (the type letter: f float,
# x fixed, r the real-time profile).
MCU_STEP_m4f := omni_step_f$(ABI_VERSION)
MCU_STEP_m0plus := omni_step_x$(ABI_VERSION)
MCU_STEP_m0plus-rt := omni_step_r$(ABI_VERSION)
# -Os on the M0+: one copy of the step's kernels (lib/kernel.h), 52 KB of
# library instead of 80, and no slower (159 000 instructions a step against
# 164 000 at -O2).
MCU_OPT_m4f := -O2
MCU_OPT_m0plus := -Os
MCU_OPT_m0plus-rt := -Os
MCU_QEMU_m4f := -M mps2-an386 -cpu cortex-m4
MCU_QEMU_m0plus := -M microbit
MCU_QEMU_m0plus-rt := -M microbit
# The real-time profile's budgets (issue targets, docs/mcu.md): `make mcu` fails above them.
MCU_BUDGET_m0plus-rt := TEXT_BUDGET=32768 STACK_BUDGET=2048 STACK_ROOTS="$(foreach f,advance advance_observed \
                         run_period observe control,omni_$(f)_r$(ABI_VERSION))"
# -DOMNI_NO_LANES: the batch's lane kernel is for hosts (include/omnisim/batch.h);
# on a motor controller every lane steps alone, and its 18.5 kB leave the M4F library.
MCU_CFLAGS := $(WARN) -DOMNI_NO_LANES -fno-math-errno -ffp-contract=off -fopenmp-simd -ffunction-sections -fdata-sections -fstack-usage -fcallgraph-info=su
MCU_FW_SRC := mcu/startup.c mcu/semihost.c mcu/fig5.c
# The plant a motor controller's firmware simulates: not the team of robots on a field.
MCU_LIB_SRC_m4f := $(filter-out lib/team%.c lib/metrics_lanes.c,$(LIB_SRC))
MCU_LIB_SRC_m0plus := $(MCU_LIB_SRC_m4f)
# The real-time profile's plant: the model, its step and the controller; not
# the Q31.32 kernels, CAN, CANopen, the metrics or parameters by name.
MCU_LIB_SRC_m0plus-rt := lib/model.c lib/params.c lib/step.c lib/integrate.c lib/integrate_q.c lib/q32.c

define MCU_RULES
build-mcu/$(1)/%.o: %.c Makefile
	@mkdir -p $$(dir $$@)
	$(MCU_CC) $(MCU_ARCH_$(1)) $(NUM_CPPFLAGS_$(MCU_NUM_$(1))) $(MCU_DEFS_$(1)) -Iinclude $(MCU_CFLAGS) \
	    $(MCU_OPT_$(1)) -MMD -MP -c $$< -o $$@
build-mcu/$(1)/libomnisim.a: $(MCU_LIB_SRC_$(1):%.c=build-mcu/$(1)/%.o)
	rm -f $$@
	arm-none-eabi-ar rcs $$@ $$^
build-mcu/$(1)/fig5.elf: $(MCU_FW_SRC:%.c=build-mcu/$(1)/%.o) build-mcu/$(1)/libomnisim.a mcu/$(1).ld mcu/sections.ld
	$(MCU_CC) $(MCU_ARCH_$(1)) -nostartfiles -nostdlib --specs=nano.specs -Wl,--gc-sections -Lmcu -T $(1).ld \
	    $$(filter %.o %.a,$$^) -lm -lc -lgcc -o $$@
endef
$(foreach t,$(MCU_TARGETS),$(eval $(call MCU_RULES,$(t))))
-include $(shell find build-mcu -name '*.d' 2>/dev/null)

.PHONY: mcu test-mcu
mcu: $(foreach t,$(MCU_TARGETS),build-mcu/$(t)/fig5.elf)
	@$(foreach t,$(MCU_TARGETS),$(MCU_BUDGET_$(t)) scripts/mcu-report.sh build-mcu/$(t) "$(t): $(MCU_LABEL_$(t))" \
	    $(MCU_STEP_$(t)) $(MCU_NUM_$(t)) $(MCU_QEMU_$(t)) &&) true

# Each image against the host build of its number type.
test-mcu: mcu float-build fixed-build
	build-float/omnisim run scenarios/paper_fig5.ini -o build-mcu/host-float --no-plots > /dev/null
	build-fixed/omnisim run scenarios/paper_fig5.ini -o build-mcu/host-fixed --no-plots > /dev/null
	python3 scripts/mcu-compare.py m4f float build-mcu/m4f/fig5.out build-mcu/host-float/paper_fig5.csv
	python3 scripts/mcu-compare.py m0plus fixed build-mcu/m0plus/fig5.out build-mcu/host-fixed/paper_fig5.csv
	python3 scripts/mcu-compare.py m0plus-rt fixed build-mcu/m0plus-rt/fig5.out build-mcu/host-fixed/paper_fig5.csv

# The real-time profile on the host, under ASan and UBSan: its own library and
# test program (tests/realtime/: its structs and names are its own), against
# the full fixed build's run of paper_fig5 and the double build's golden CSV.
RT_BUILD := build-realtime
RT_CFLAGS := -DOMNI_NUM_FIXED -DOMNI_RT32 $(WARN) -O1 -g -fno-math-errno -ffp-contract=off \
             -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
RT_OBJ := $(MCU_LIB_SRC_m0plus-rt:%.c=$(RT_BUILD)/%.o) $(RT_BUILD)/tests/realtime/test_realtime.o \
          $(RT_BUILD)/tests/test_util.o
$(RT_BUILD)/tests/%.o: RT_TEST_WARN := -Itests -Wno-sign-conversion -Wno-double-promotion -Wno-float-equal
$(RT_BUILD)/%.o: %.c Makefile
	@mkdir -p $(dir $@)
	$(CC) -D_POSIX_C_SOURCE=200809L -Iinclude $(RT_CFLAGS) $(RT_TEST_WARN) -MMD -MP -c $< -o $@
$(RT_BUILD)/test-realtime: $(RT_OBJ)
	$(CC) $(RT_CFLAGS) $^ $(shell pkg-config --libs check) -lm -o $@
-include $(shell find $(RT_BUILD) -name '*.d' 2>/dev/null)

.PHONY: test-realtime
test-realtime: $(RT_BUILD)/test-realtime fixed-build
	build-fixed/omnisim run scenarios/paper_fig5.ini -o $(RT_BUILD)/host-fixed --no-plots > /dev/null
	OMNISIM_ROOT=$(CURDIR) OMNISIM_FIXED_CSV=$(RT_BUILD)/host-fixed/paper_fig5.csv $(RT_BUILD)/test-realtime

# `omnisim serve` benchmarks (latency, realtime jitter, TCP throughput): their own program.
BENCH_SERVE := $(BUILD)/bench/omnisim-bench-serve
.PHONY: bench-serve
$(BENCH_SERVE): bench/serve/bench_serve.c bench/serve/bench_client.c bench/serve/bench_client.h
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(INCLUDES) $(CPPFLAGS) $(CFLAGS_ALL) $(filter %.c,$^) $(LDFLAGS_ALL) -lm -o $@
bench-serve: $(BENCH_SERVE) $(CLI)
	$(BENCH_SERVE) $(abspath $(CLI)) scenarios/paper_fig5.ini
bench: bench-serve

# `omnisim serve --profile cia402`: SDO round trip and SYNC-to-TPDO latency in
# each clock, lockstep SYNC periods per second with three drives (their own program).
BENCH_CIA402 := $(BUILD)/bench/omnisim-bench-cia402
.PHONY: bench-cia402
$(BENCH_CIA402): bench/serve/bench_cia402.c bench/serve/bench_client.c bench/serve/bench_client.h
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(INCLUDES) $(CPPFLAGS) $(CFLAGS_ALL) $(filter %.c,$^) $(LDFLAGS_ALL) -lm -o $@
bench-cia402: $(BENCH_CIA402) $(CLI)
	$(BENCH_CIA402) $(abspath $(CLI)) scenarios/paper_fig5.ini
bench: bench-cia402

# Six robots and a ball on one field, the model alone, against one robot (its own program).
BENCH_TEAM := $(BUILD)/bench/omnisim-bench-team
.PHONY: bench-team
$(BENCH_TEAM): bench/bench_team.c $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) -Iinclude $(CPPFLAGS) $(CFLAGS_ALL) $< $(LIBA) $(LDFLAGS_ALL) -lm -o $@
bench-team: $(BENCH_TEAM)
	$(BENCH_TEAM)
bench: bench-team

# The FMU against the library it wraps: steps per second from a C host (its own program).
BENCH_FMU := $(BUILD)/bench/omnisim-bench-fmu
.PHONY: bench-fmu
$(BENCH_FMU): bench/fmu/bench_fmu.c $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) -Iinclude $(CPPFLAGS) $(CFLAGS_ALL) $< $(LIBA) $(LDFLAGS_ALL) -ldl -lm -o $@
bench-fmu: $(BENCH_FMU) $(FMU)
	$(BENCH_FMU) $(abspath $(FMU_DIR))
bench: bench-fmu

# The default integrator's local error step by step over the hard stop's grip passage
# (docs/model.md, "Integrators"); not part of `make bench`.
LOCAL_ERROR := $(BUILD)/bench/omnisim-local-error
.PHONY: bench-local-error
$(LOCAL_ERROR): $(BUILD)/bench/local_error.o $(BUILD)/bench/bench_scenario.o $(BUILD)/libomnisim-cli.a $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) -o $@
bench-local-error: $(LOCAL_ERROR)
	$(LOCAL_ERROR) scenarios/hard_stop.ini 4.515 4.56

# `omnisim sweep` throughput: runs per second on one job and on two (bench/sweep.sh).
.PHONY: bench-sweep
bench-sweep: $(CLI) $(YARDSTICK)
	YARDSTICK=$(abspath $(YARDSTICK)) bench/sweep.sh $(abspath $(CLI)) scenarios/paper_fig5.ini
bench: bench-sweep

.PHONY: bench-fit
bench-fit: $(CLI)
	bench/fit.sh $(abspath $(CLI))
bench: bench-fit

.PHONY: bench-view
bench-view: $(CLI)
	bench/view.sh $(abspath $(CLI))
bench: bench-view

# `omnisim serve --tcp` under 32 hostile clients (connect, flood, stall, half-close,
# trickle, vanish) for SOAK_SECONDS per clock, with a well-behaved client alongside:
# RSS, descriptors, counters, overruns; lockstep bytes as an undisturbed run's.
# Not part of `make test` (30 minutes by default).
SOAK_SECONDS ?= 600
.PHONY: soak
soak: $(CLI)
	SOAK_SECONDS=$(SOAK_SECONDS) python3 tests/soak/soak.py $(abspath $(CLI)) scenarios/paper_fig5.ini

# ---- Fuzzing (tests/fuzz/README.md) -----------------------------------------
# libFuzzer harnesses, one per input the CLI reads and one for the FMU, built with clang and
# -fsanitize=fuzzer,address,undefined against the library and the CLI archive
# built the same way in build-fuzz/. `make fuzz FUZZ_SECONDS=N` runs each for N
# seconds on its corpus (tests/fuzz/corpus/NAME/, new inputs kept in
# build-fuzz/corpus/NAME/); `make test-fuzz` (part of `make test`) replays the
# corpus and every past crash (tests/fuzz/crashes/NAME/), then fuzzes each for
# FUZZ_SHORT seconds. Each run prints its executions and executions per second.
FUZZ_CC ?= clang
FUZZ_SECONDS ?= 60
FUZZ_SHORT ?= 8
FUZZ_HARNESSES := scenario_load csv_read socketcand tcp_server can_node canopen sweep_vary fmu_api fit_log http_view
FUZZ_SANITIZE := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
# clang counts C99's NAN and INFINITY (floats) in a double as a promotion; the
# gcc builds keep -Wdouble-promotion.
FUZZ_CFLAGS := -Wno-double-promotion
FUZZ_BIN := $(FUZZ_HARNESSES:%=build-fuzz/fuzz/%)
.PHONY: fuzz fuzz-build test-fuzz fuzz-merge

fuzz-build:
	$(MAKE) --no-print-directory CC=$(FUZZ_CC) BUILD=build-fuzz OPT=-O1 CFLAGS="$(FUZZ_CFLAGS)" \
	    SANITIZE="-fsanitize=fuzzer-no-link -fsanitize-coverage-ignorelist=tests/fuzz/coverage-ignore.txt $(FUZZ_SANITIZE)" \
	    build-fuzz/libomnisim-cli.a build-fuzz/libomnisim.a
	$(MAKE) --no-print-directory $(FUZZ_BIN)

# A harness's own sources beyond the archives: the FMU's for fmu_api.
FUZZ_SRC_fmu_api := $(FMU_SRC)
build-fuzz/fuzz/%: tests/fuzz/%.c tests/fuzz/fuzz_util.h $(FMU_SRC) fmu/variables.h build-fuzz/libomnisim-cli.a \
                   build-fuzz/libomnisim.a
	@mkdir -p $(dir $@)
	$(FUZZ_CC) -D_POSIX_C_SOURCE=200809L -Iinclude -Icli $(WARN) $(FUZZ_CFLAGS) -O1 -g -fsanitize=fuzzer $(FUZZ_SANITIZE) \
	    $< $(FUZZ_SRC_$*) build-fuzz/libomnisim-cli.a build-fuzz/libomnisim.a $(CLI_LIBS) -o $@

# tests/fuzz/run.sh MODE SECONDS NAME...: replay (the files alone, each once),
# fuzz (SECONDS each) or merge.
fuzz: fuzz-build
	tests/fuzz/run.sh fuzz $(FUZZ_SECONDS) $(FUZZ_HARNESSES)

test-fuzz: fuzz-build
	tests/fuzz/run.sh replay 0 $(FUZZ_HARNESSES)
	tests/fuzz/run.sh fuzz $(FUZZ_SHORT) $(FUZZ_HARNESSES)

# Adds to the corpus in the tree what build-fuzz/corpus/ found that reaches new
# code (-merge=1: the fewest inputs that do).
fuzz-merge: fuzz-build
	tests/fuzz/run.sh merge 0 $(FUZZ_HARNESSES)
