# omnisim build. `make` builds the library and the CLI into build/,
# `make test` runs the whole test suite (plain, then under ASan/UBSan),
# `make bench` the benchmarks, `make install` installs (PREFIX, DESTDIR).

VERSION := 0.1.0
PREFIX ?= /usr/local
DESTDIR ?=
# The model's number type (docs/numeric.md): double (the host default) or
# float (-DOMNI_NUM_FLOAT, for an MCU with a single-precision FPU). Each type
# builds in its own folder: build/ for double, build-float/ for float.
NUM ?= double
NUM_CPPFLAGS_double :=
NUM_CPPFLAGS_float := -DOMNI_NUM_FLOAT
ifeq ($(filter $(NUM),double float),)
$(error NUM=$(NUM): the number types are double and float)
endif
NUM_CPPFLAGS := $(NUM_CPPFLAGS_$(NUM))
BUILD ?= $(if $(filter double,$(NUM)),build,build-$(NUM))

CC ?= cc
OPT ?= -O3
WARN := -std=c99 -Wall -Wextra -Werror -pedantic -Wshadow -Wconversion -Wsign-conversion \
        -Wdouble-promotion -Wfloat-equal -Wundef -Wcast-align -Wstrict-prototypes \
        -Wmissing-prototypes -Wpointer-arith -Wwrite-strings -Wvla
CPPFLAGS_ALL := -Iinclude -D_POSIX_C_SOURCE=200809L $(NUM_CPPFLAGS)
CFLAGS_ALL := $(WARN) $(OPT) -fno-math-errno -g $(SANITIZE) $(CFLAGS)
LDFLAGS_ALL := $(SANITIZE) $(LDFLAGS)

PKGS_CLI := inih libpng
PKGS_TEST := check

LIB_SRC := $(wildcard lib/*.c)
CLI_SRC := $(wildcard cli/*.c)
CLI_MAIN := cli/main.c
CLI_CORE := $(filter-out $(CLI_MAIN),$(CLI_SRC))
TEST_SRC := $(wildcard tests/*.c)
BENCH_SRC := $(wildcard bench/*.c)
HEADERS := $(wildcard include/omnisim/*.h) $(wildcard cli/*.h) $(wildcard lib/*.h) $(wildcard tests/*.h)

LIB_OBJ := $(LIB_SRC:%.c=$(BUILD)/%.o)
CLI_CORE_OBJ := $(CLI_CORE:%.c=$(BUILD)/%.o)
TEST_OBJ := $(TEST_SRC:%.c=$(BUILD)/%.o)
BENCH_OBJ := $(BENCH_SRC:%.c=$(BUILD)/%.o)

LIBA := $(BUILD)/libomnisim.a
CLI := $(BUILD)/omnisim
CLI_LIBS = $(shell pkg-config --libs $(PKGS_CLI)) -ldl -lm # OSMesa: dlopen'ed by cli/plot_field.c
TEST_RUNNER := $(BUILD)/tests/run-tests
BENCH := $(BUILD)/bench/omnisim-bench

.PHONY: all test test-unit test-sanitize test-float bench install uninstall clean deps

all: $(LIBA) $(CLI) $(BUILD)/omnisim.pc

$(BUILD)/%.o: %.c $(HEADERS) Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) -Icli $(CPPFLAGS) $(CFLAGS_ALL) $(EXTRA_WARN) -c $< -o $@

# Check's assertion macros mix integer and floating types freely.
$(BUILD)/tests/%.o: EXTRA_WARN := -Wno-conversion -Wno-sign-conversion -Wno-double-promotion -Wno-float-equal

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

$(BUILD)/omnisim.pc: omnisim.pc.in Makefile
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(VERSION)|g' -e 's|@NUM_CFLAGS@|$(NUM_CPPFLAGS)|g' $< > $@

$(TEST_RUNNER): $(TEST_OBJ) $(BUILD)/libomnisim-cli.a $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) $(shell pkg-config --libs $(PKGS_TEST)) -o $@

$(BENCH): $(BENCH_OBJ) $(BUILD)/libomnisim-cli.a $(LIBA)
	@mkdir -p $(dir $@)
	$(CC) $(LDFLAGS_ALL) $^ $(CLI_LIBS) -o $@

# The suite, then the same suite built with ASan and UBSan in its own folder,
# then the suite against the float build (per-build tolerances: tests/test_util.h).
test: test-unit test-sanitize test-float

test-unit: $(TEST_RUNNER) $(CLI)
	OMNISIM_CLI=$(abspath $(CLI)) OMNISIM_ROOT=$(CURDIR) OMNISIM_SANITIZE="$(SANITIZE)" $(TEST_RUNNER)

test-sanitize:
	$(MAKE) --no-print-directory BUILD=build-sanitize$(if $(filter double,$(NUM)),,-$(NUM)) OPT=-O1 \
	    SANITIZE="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer" \
	    test-unit

test-float:
	$(MAKE) --no-print-directory NUM=float BUILD=build-float test-unit

bench: $(BENCH) $(CLI)
	OMNISIM_CLI=$(abspath $(CLI)) $(BENCH) scenarios/paper_fig5.ini

deps:
	scripts/install-deps.sh

install: all
	install -d $(DESTDIR)$(PREFIX)/lib/pkgconfig $(DESTDIR)$(PREFIX)/include/omnisim \
	    $(DESTDIR)$(PREFIX)/bin $(DESTDIR)$(PREFIX)/share/omnisim/scenarios
	install -m 644 $(LIBA) $(DESTDIR)$(PREFIX)/lib/
	install -m 644 include/omnisim/*.h $(DESTDIR)$(PREFIX)/include/omnisim/
	sed -e 's|@PREFIX@|$(PREFIX)|g' -e 's|@VERSION@|$(VERSION)|g' -e 's|@NUM_CFLAGS@|$(NUM_CPPFLAGS)|g' \
	    omnisim.pc.in > $(DESTDIR)$(PREFIX)/lib/pkgconfig/omnisim.pc
	install -m 755 $(CLI) $(DESTDIR)$(PREFIX)/bin/
	install -m 644 scenarios/*.ini $(DESTDIR)$(PREFIX)/share/omnisim/scenarios/
	install -m 644 omnisim.dbc $(DESTDIR)$(PREFIX)/share/omnisim/

uninstall:
	rm -rf $(DESTDIR)$(PREFIX)/include/omnisim $(DESTDIR)$(PREFIX)/share/omnisim
	rm -f $(DESTDIR)$(PREFIX)/lib/libomnisim.a $(DESTDIR)$(PREFIX)/lib/pkgconfig/omnisim.pc \
	    $(DESTDIR)$(PREFIX)/bin/omnisim

clean:
	rm -rf build build-*

# `omnisim serve` benchmarks (latency, realtime jitter, TCP throughput): their own program.
BENCH_SERVE := $(BUILD)/bench/omnisim-bench-serve
.PHONY: bench-serve
$(BENCH_SERVE): bench/serve/bench_serve.c
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS_ALL) $(CPPFLAGS) $(CFLAGS_ALL) $< $(LDFLAGS_ALL) -lm -o $@
bench-serve: $(BENCH_SERVE) $(CLI)
	$(BENCH_SERVE) $(abspath $(CLI)) scenarios/paper_fig5.ini
bench: bench-serve
