# flapdyn -- flight dynamics of hovering flapping-wing insects.
# Plain Makefile after fzy's and Lua's: PREFIX/DESTDIR, pkg-config, -MMD.
#
#   make            build ./flapdyn (and the Lua C module build/lib/flapdyn/core.so)
#   make deps       install missing Debian packages (as root), else say how
#   make demo       deps + build + reproduce the paper's tables
#   make check      deps + build + static analysis + every test (unit, Lua,
#                   CLI, REPL, scripts, man lint, sanitizers, fuzzer, valgrind,
#                   a one-node SLURM, cross-validation against scipy/Octave)
#   make analyze    GCC's -fanalyzer and cppcheck; any finding fails
#   make check-cluster  a real SLURM job array (tests/cluster; needs root)
#   make check-xval numerical routines vs scipy and Octave on generated systems
#   make install    PREFIX=/usr/local DESTDIR=
#   make bench      benchmarks against numpy/scipy and Octave (bench/)

PROG     = flapdyn
VERSION  = 0.1.0
PREFIX  ?= /usr/local
BINDIR  ?= $(PREFIX)/bin
MANDIR  ?= $(PREFIX)/share/man
# Where Debian's stock lua5.4 looks for modules (lua5.4 -e "print(package.path, package.cpath)").
LUA_LMOD ?= $(PREFIX)/share/lua/5.4
LUA_CMOD ?= $(PREFIX)/lib/lua/5.4

BUILD   ?= build
OUT     ?= $(PROG)
CC      ?= cc
CFLAGS  ?= -O2 -g
LDFLAGS ?=
PKG_CONFIG ?= pkg-config
LUA_PC  ?= lua5.4
LUA     ?= lua5.4

WARN     = -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes -Wmissing-prototypes \
           -Wno-unused-parameter
CPPFLAGS_ALL = -D_POSIX_C_SOURCE=200809L $(CPPFLAGS)
ALL_CFLAGS = -std=c11 $(WARN) -fPIC $(CFLAGS) -MMD -MP

# Recursive (=) on purpose: evaluated after `make deps` has installed them.
LAPACK_CFLAGS = $(shell $(PKG_CONFIG) --cflags lapacke gsl)
LAPACK_LIBS   = $(shell $(PKG_CONFIG) --libs lapacke gsl) -llapack -lpthread -lm $(REFLAPACK_RUNPATH)
# Prefer Debian's reference BLAS/LAPACK (packages libblas3, liblapack3) over
# whatever the liblapack.so.3 alternative points to: flapdyn's matrices are
# small (6x6 to 12x12, 2048 at most), where the reference code is as fast and
# OpenBLAS costs ~12 ms of start-up for its thread pool, whose spinning threads
# then steal a core from flapdyn's own sweep threads.  A RUNPATH, so
# LD_LIBRARY_PATH still overrides it.  Empty where the directories are absent.
MULTIARCH_LIB = /usr/lib/$(shell $(CC) -print-multiarch 2>/dev/null)
REFLAPACK_FLAGS = -Wl,--no-as-needed -llapack -lblas -Wl,--as-needed -Wl,--enable-new-dtags \
  -Wl,-rpath,$(MULTIARCH_LIB)/lapack:$(MULTIARCH_LIB)/blas
REFLAPACK_RUNPATH = $(if $(wildcard $(MULTIARCH_LIB)/lapack/liblapack.so.3),$(REFLAPACK_FLAGS))
LUA_CFLAGS    = $(shell $(PKG_CONFIG) --cflags $(LUA_PC))
LUA_LIBS      = $(shell $(PKG_CONFIG) --libs $(LUA_PC))
RL_LIBS       = $(shell $(PKG_CONFIG) --libs readline)
CMOCKA_LIBS   = $(shell $(PKG_CONFIG) --libs cmocka)
# GNU Nettle: SHA-256 of the manifests (src/bind/lflapdyn_batch.c)
NETTLE_LIBS   = $(shell $(PKG_CONFIG) --libs nettle)

ENGINE_SRC := $(wildcard src/engine/*.c)
BIND_SRC   := $(wildcard src/bind/*.c)
LUA_SRC    := $(shell find lua -name '*.lua' | LC_ALL=C sort)
UNIT_SRC   := $(wildcard tests/unit/test_*.c)
MAN_FRAGS  := $(sort $(wildcard man/lua/*.man))

ENGINE_OBJ := $(patsubst src/%.c,$(BUILD)/%.o,$(ENGINE_SRC))
BIND_OBJ   := $(patsubst src/%.c,$(BUILD)/%.o,$(BIND_SRC))
UNIT_BIN   := $(patsubst tests/unit/%.c,$(BUILD)/tests/%,$(UNIT_SRC))
CMOD       := $(BUILD)/lib/flapdyn/core.so
MANPAGES   := man/flapdyn.1 $(BUILD)/man/flapdyn-lua.7 man/flapdyn-species.5

# Debian packages needed to build and test (bench peers: see bench-deps).
DEB_PKGS = gcc make pkg-config lua5.4 liblua5.4-dev libreadline-dev \
           libblas-dev liblapack-dev liblapacke-dev libgsl-dev gnuplot-nox libcmocka-dev \
           groff-base man-db expect valgrind parallel luarocks cppcheck nettle-dev
# The one-node SLURM cluster of make check-cluster (tests/cluster/test_slurm.sh).
CLUSTER_PKGS = slurm-wlm munge
# The cross-validation suite (make check-xval, part of make check) compares
# with scipy and GNU Octave's control package; tests/cli/test_loading.sh
# (make test-cli) loads every script's CSV with numpy and Octave.
XVAL_PKGS = python3 python3-numpy python3-scipy python3-mpmath octave octave-control
BENCH_PKGS = python3 python3-numpy python3-scipy python3-threadpoolctl octave octave-control hyperfine

.PHONY: all deps bench-deps demo check test test-unit test-lua test-cli test-repl \
        test-doc lint check-sanitize check-valgrind check-cluster cluster-deps check-xval fuzz bench \
        analyze analyze-gcc analyze-cppcheck \
        install install-module module uninstall clean echo man

all: $(OUT) $(CMOD) man

$(OUT): $(BUILD)/main.o $(BUILD)/embed.o $(BIND_OBJ) $(ENGINE_OBJ)
	$(CC) $(CFLAGS) $(LDFLAGS) -Wl,-E -o $@ $^ $(LUA_LIBS) $(RL_LIBS) $(NETTLE_LIBS) $(LAPACK_LIBS)

$(CMOD): $(BIND_OBJ) $(ENGINE_OBJ)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(LDFLAGS) -shared -o $@ $^ $(NETTLE_LIBS) $(LAPACK_LIBS)

# The engine is compiled without Lua or readline flags, on purpose.
# the blade-element strip loops (finite inputs) vectorise only with these;
# fused multiply-adds in the series (ISO C mode turns contraction off)
$(BUILD)/engine/flapdyn_bem_strips.o: ALL_CFLAGS += -fno-math-errno -fno-trapping-math \
  -ffinite-math-only -ffp-contract=fast
# the lockstep eigenvalue kernel: vector square roots need -fno-math-errno
$(BUILD)/engine/flapdyn_eig8.o: ALL_CFLAGS += -fno-math-errno
$(BUILD)/engine/%.o: src/engine/%.c
	@mkdir -p $(@D)
	$(CC) $(ALL_CFLAGS) $(CPPFLAGS_ALL) $(LAPACK_CFLAGS) -c -o $@ $<

$(BUILD)/bind/%.o: src/bind/%.c
	@mkdir -p $(@D)
	$(CC) $(ALL_CFLAGS) $(CPPFLAGS_ALL) -Isrc/engine $(LUA_CFLAGS) -c -o $@ $<

$(BUILD)/main.o: src/main.c
	@mkdir -p $(@D)
	$(CC) $(ALL_CFLAGS) $(CPPFLAGS_ALL) -Isrc/engine -Isrc/bind $(LUA_CFLAGS) \
	  -DFLAPDYN_VERSION='"$(VERSION)"' -c -o $@ $<

# The Lua library is compiled into the binary (mpv's builtin scripts), so
# ./flapdyn works from the checkout and after install whatever PREFIX was.
$(BUILD)/embed.c: tools/embed.lua $(LUA_SRC)
	@mkdir -p $(@D)
	$(LUA) tools/embed.lua $(LUA_SRC) > $@.tmp && mv $@.tmp $@

$(BUILD)/embed.o: $(BUILD)/embed.c
	$(CC) -std=c11 -O0 $(CFLAGS) -fPIC -c -o $@ $<

$(BUILD)/tests/%: tests/unit/%.c $(ENGINE_OBJ)
	@mkdir -p $(@D)
	$(CC) $(ALL_CFLAGS) $(CPPFLAGS_ALL) -Isrc/engine $(LAPACK_CFLAGS) -o $@ $(filter %.c %.o,$^) \
	  $(CMOCKA_LIBS) $(LAPACK_LIBS)

$(BUILD)/man/flapdyn-lua.7: $(MAN_FRAGS)
	@mkdir -p $(@D)
	cat $(MAN_FRAGS) > $@

man: $(BUILD)/man/flapdyn-lua.7

# ---------------------------------------------------------------- set-up
# $(call install_pkgs,LIST): install the missing Debian packages of LIST as
# root, else say how and fail.
define install_pkgs
	@missing=$$(for p in $(1); do \
	  dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || printf '%s ' $$p; \
	done); \
	if [ -z "$$missing" ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ]; then \
	  echo "flapdyn: installing $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	else \
	  echo "flapdyn: missing Debian packages; as root run:"; \
	  echo "  apt-get install $$missing"; exit 1; \
	fi
endef

deps:
	$(call install_pkgs,$(DEB_PKGS) $(CLUSTER_PKGS) $(XVAL_PKGS))

cluster-deps:
	$(call install_pkgs,$(CLUSTER_PKGS))

bench-deps: deps
	$(call install_pkgs,$(BENCH_PKGS))

demo: deps
	$(MAKE) all
	./$(OUT) scripts/paper/all.lua

# ---------------------------------------------------------------- tests
# `check` installs what is missing, then runs everything in a fresh make
# (so pkg-config sees the packages deps just installed).
check: deps
	$(MAKE) all
	$(MAKE) analyze
	$(MAKE) test
	$(MAKE) check-sanitize
	$(MAKE) check-valgrind
	$(MAKE) check-cluster
	$(MAKE) check-xval
	@echo "flapdyn: all checks passed"

test: test-unit test-lua test-cli test-repl test-doc lint fuzz

FLAPDYN_BIN ?= ./$(OUT)
export FLAPDYN_BIN

test-unit: $(UNIT_BIN)
	@sh tests/run_unit.sh $(UNIT_BIN)

test-lua: $(OUT)
	$(FLAPDYN_BIN) tests/lua/run.lua

test-cli: $(OUT)
	sh tests/cli/run.sh

test-repl: $(OUT)
	sh tests/cli/repl.sh

test-doc: $(OUT) man
	$(FLAPDYN_BIN) tests/lua/doc_examples.lua $(BUILD)/man/flapdyn-lua.7 man/flapdyn.1 man/flapdyn-species.5

FUZZ_ITER ?= 100000
FUZZ_SEED ?= 12345
# Run in a scratch directory (calls that write files get random names), stdin
# closed; FUZZ_LOG=1 prints every call (the last one before a crash is it).
# The run passes only with status 0 AND the fuzzer's own last line
# "fuzz: complete: ..." (something that ends the process with status 0, as
# reference LAPACK's XERBLA did, is a failure).
fuzz: $(OUT)
	@d=$$(mktemp -d "$${TMPDIR:-/tmp}/flapdyn-fuzz.XXXXXX"); bin='$(FLAPDYN_BIN)'; \
	case $$bin in /*) ;; *) bin="$(CURDIR)/$$bin" ;; esac; \
	mkdir "$$d/run"; \
	(cd "$$d/run" && "$$bin" "$(CURDIR)/tests/fuzz/fuzz.lua" $(FUZZ_ITER) $(FUZZ_SEED) \
	  "$(CURDIR)/tests/fuzz/corpus" </dev/null >"$$d/log" 2>&1); st=$$?; cat "$$d/log"; \
	if [ $$st -eq 0 ] && ! tail -n 1 "$$d/log" | grep -q '^fuzz: complete: '; then \
	  echo "fuzz: the fuzzer did not print its completion line"; st=1; fi; \
	rm -rf "$$d"; \
	if [ $$st -ne 0 ]; then echo "fuzz: FAILED (status $$st); rerun with FUZZ_LOG=1 to find the call"; fi; \
	exit $$st

lint: man
	@out=$$(for m in $(MANPAGES); do LC_ALL=C.UTF-8 groff -k -man -ww -z -t $$m 2>&1; done); \
	if [ -n "$$out" ]; then echo "$$out"; echo "man lint failed"; exit 1; fi
	@if grep -nE '#include *[<"](lua|lauxlib|lualib|readline)' src/engine/*.[ch]; then \
	  echo "lint: the engine must not include Lua or readline"; exit 1; fi
	@if grep -nE '\<(printf|fprintf|puts|putchar|exit|abort)\>[ ]*\(' src/engine/*.[ch]; then \
	  echo "lint: the engine must not print, exit or abort"; exit 1; fi
	@if grep -ln 'pthread_create' src/engine/*.c | grep -v '/flapdyn_par\.c$$'; then \
	  echo "lint: threads come only from flapdyn_par_for (flapdyn_par.c)"; exit 1; fi
	@if grep -ln 'gsl_set_error_handler' src/engine/*.c | grep -v '/flapdyn_err\.c$$'; then \
	  echo "lint: GSL's error handler is set only by flapdyn_gsl_init (flapdyn_err.c)"; exit 1; fi
	@if grep -nE '\(\*[A-Za-z0-9_]+\)\([^)]*void \*ctx,' src/engine/*.h; then \
	  echo "lint: a callback takes GSL's order, void *ctx last (HACKING.md)"; exit 1; fi
	@echo "lint: ok"

# ---------------------------------------------------------------- static analysis
# GCC's analyzer over the engine and the binding: each file compiled (object
# discarded) with the project's flags -- -Werror, so any finding fails -- at
# ANALYZE_OPT.  The analyzer follows different paths at different levels; the
# tree is kept clean at -O0, -O1 and -O2 (`make analyze ANALYZE_OPT=-O2`).
# A stamp per file and level (build/analyze-O1/...), so a rerun analyses only
# what changed (and -j2 works).  Without -g (no effect on the findings, a
# fifth of the time).
ANALYZE_CC  ?= gcc
ANALYZE_OPT ?= -O1
ANALYZE_CFLAGS = -std=c11 $(WARN) -fPIC $(filter-out -g%,$(CFLAGS)) $(ANALYZE_OPT) -fanalyzer
ANALYZE_DIR = $(BUILD)/analyze$(ANALYZE_OPT)
ANALYZE_ENGINE = $(patsubst src/%.c,$(ANALYZE_DIR)/%.ok,$(ENGINE_SRC))
ANALYZE_BIND   = $(patsubst src/%.c,$(ANALYZE_DIR)/%.ok,$(BIND_SRC))
# cppcheck over src/ (all #if configurations).  Only the project's include
# directories: given the system ones (pkg-config's), cppcheck parses glibc's and
# Lua's headers without the compiler's built-in macros and stops at luaconf.h's
# '#error "Compiler does not support long long"'.  A build dir, so a rerun only
# re-checks files whose preprocessed text changed (findings are replayed).
CPPCHECK ?= cppcheck
CPPCHECK_FLAGS = --std=c11 --enable=warning,portability --inline-suppr --error-exitcode=1 -q \
  --cppcheck-build-dir=$(BUILD)/cppcheck -Isrc/engine -Isrc/bind

analyze: analyze-gcc analyze-cppcheck
	@echo "analyze: no findings"

analyze-gcc: $(ANALYZE_ENGINE) $(ANALYZE_BIND)

$(ANALYZE_DIR)/engine/%.ok: src/engine/%.c
	@mkdir -p $(@D)
	$(ANALYZE_CC) $(ANALYZE_CFLAGS) $(CPPFLAGS_ALL) $(LAPACK_CFLAGS) -MMD -MP -MT $@ -MF $@.d \
	  -c -o /dev/null $< && touch $@

$(ANALYZE_DIR)/bind/%.ok: src/bind/%.c
	@mkdir -p $(@D)
	$(ANALYZE_CC) $(ANALYZE_CFLAGS) $(CPPFLAGS_ALL) -Isrc/engine $(LUA_CFLAGS) -MMD -MP -MT $@ \
	  -MF $@.d -c -o /dev/null $< && touch $@

analyze-cppcheck:
	@mkdir -p $(BUILD)/cppcheck
	$(CPPCHECK) $(CPPCHECK_FLAGS) src/

SAN_FLAGS = -O1 -g -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
# Any report fails the run (exitcode 23 is distinct from a test failure's 1).
SAN_ASAN_OPTIONS = detect_leaks=1:abort_on_error=0:halt_on_error=1:exitcode=23:detect_stack_use_after_return=1:strict_string_checks=1:check_initialization_order=1
check-sanitize: man
	$(MAKE) BUILD=build/asan OUT=build/asan/flapdyn CFLAGS="$(SAN_FLAGS)" LDFLAGS="$(SAN_FLAGS)" \
	  build/asan/flapdyn
	ASAN_OPTIONS=$(SAN_ASAN_OPTIONS) UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	LSAN_OPTIONS=suppressions=$(CURDIR)/tests/fuzz/lsan.supp:print_suppressions=0 \
	$(MAKE) BUILD=build/asan OUT=build/asan/flapdyn CFLAGS="$(SAN_FLAGS)" LDFLAGS="$(SAN_FLAGS)" \
	  FLAPDYN_BIN=build/asan/flapdyn FUZZ_ITER=20000 test-unit test-lua test-cli test-repl fuzz
	@echo "check-sanitize: ASan+UBSan+LSan clean"

check-valgrind: $(OUT)
	sh tests/cli/valgrind.sh

# A one-node SLURM cluster of its own (munged, slurmctld, slurmd; temp dir,
# free ports, stopped on exit) runs scripts/slurm_sweep.sh as a job array.
check-cluster: cluster-deps $(OUT)
	sh tests/cluster/test_slurm.sh

# Every numerical routine on >= 1000 generated systems against scipy and
# Octave (tests/xval/README).  FLAPDYN_XVAL_N, FLAPDYN_XVAL_SEED,
# FLAPDYN_XVAL_ONLY=id,... (replay) and FLAPDYN_XVAL_OCTAVE_EVERY pass through.
PYTHON ?= /usr/bin/python3
OCTAVE ?= octave-cli
check-xval: $(OUT)
	BUILD=$(BUILD) PYTHON=$(PYTHON) OCTAVE=$(OCTAVE) sh tests/xval/run.sh

# FLAPDYN_BIN (exported above) is the binary timed; BENCH_ARGS e.g. --quick,
# --only W1,W4, --md bench/RESULTS.md (see bench/README.md).
bench: all
	BUILD=$(BUILD) sh bench/run.sh $(BENCH_ARGS)

# ---------------------------------------------------------------- install
INSTALL      ?= install
INSTALL_EXEC  = $(INSTALL) -m 0755
INSTALL_DATA  = $(INSTALL) -m 0644

install: all install-module
	$(INSTALL) -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(MANDIR)/man1 $(DESTDIR)$(MANDIR)/man5 \
	  $(DESTDIR)$(MANDIR)/man7
	$(INSTALL_EXEC) $(OUT) $(DESTDIR)$(BINDIR)/$(PROG)
	$(INSTALL_DATA) man/flapdyn.1 $(DESTDIR)$(MANDIR)/man1/flapdyn.1
	$(INSTALL_DATA) man/flapdyn-species.5 $(DESTDIR)$(MANDIR)/man5/flapdyn-species.5
	$(INSTALL_DATA) $(BUILD)/man/flapdyn-lua.7 $(DESTDIR)$(MANDIR)/man7/flapdyn-lua.7

# The Lua module alone (the Lua library and core.so) for stock lua5.4: what
# `luarocks make` (flapdyn-0.1.0-1.rockspec) builds and installs.
module: $(CMOD)

install-module: $(CMOD)
	$(INSTALL) -d $(DESTDIR)$(LUA_LMOD)/flapdyn/species $(DESTDIR)$(LUA_CMOD)/flapdyn
	$(INSTALL_DATA) lua/flapdyn/*.lua $(DESTDIR)$(LUA_LMOD)/flapdyn/
	$(INSTALL_DATA) lua/flapdyn/species/*.lua $(DESTDIR)$(LUA_LMOD)/flapdyn/species/
	$(INSTALL_EXEC) $(CMOD) $(DESTDIR)$(LUA_CMOD)/flapdyn/core.so

uninstall:
	rm -f $(DESTDIR)$(BINDIR)/$(PROG) $(DESTDIR)$(MANDIR)/man1/flapdyn.1 \
	  $(DESTDIR)$(MANDIR)/man5/flapdyn-species.5 $(DESTDIR)$(MANDIR)/man7/flapdyn-lua.7 \
	  $(DESTDIR)$(LUA_CMOD)/flapdyn/core.so
	rm -rf $(DESTDIR)$(LUA_LMOD)/flapdyn
	-rmdir $(DESTDIR)$(LUA_CMOD)/flapdyn 2>/dev/null

clean:
	rm -rf build $(PROG)

echo:
	@echo "PROG=$(PROG) VERSION=$(VERSION) PREFIX=$(PREFIX) BUILD=$(BUILD)"
	@echo "BINDIR=$(BINDIR) MANDIR=$(MANDIR) LUA_LMOD=$(LUA_LMOD) LUA_CMOD=$(LUA_CMOD)"
	@echo "CC=$(CC) CFLAGS=$(CFLAGS) LDFLAGS=$(LDFLAGS)"

-include $(ENGINE_OBJ:.o=.d) $(BIND_OBJ:.o=.d) $(BUILD)/main.d $(UNIT_BIN:=.d) \
  $(ANALYZE_ENGINE:=.d) $(ANALYZE_BIND:=.d)

# clang-format (.clang-format) over src/: counts the lines it would change
# (about 7% of src/ today: long initialisers and argument lists);
# FMT_FIX=1 rewrites the files in place (review the diff before committing).
FMT_SRC = $(wildcard src/*.c src/engine/*.[ch] src/bind/*.[ch])
.PHONY: fmt
fmt:
	@if [ -n "$(FMT_FIX)" ]; then clang-format -i $(FMT_SRC); else \
	  n=0; for f in $(FMT_SRC); do c=$$(clang-format "$$f" | diff "$$f" - | grep -c '^>'); n=$$((n + c)); done; \
	  echo "fmt: clang-format would change $$n lines of $$(cat $(FMT_SRC) | wc -l) (FMT_FIX=1 applies it)"; fi
