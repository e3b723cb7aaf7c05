# algsurf — build, test, demo and benchmarks.
#
#   make demo            install missing packages, build, render the default surface
#   make test            install missing packages, build, run every test
#   make test SANITIZE=1 the same under AddressSanitizer + UndefinedBehaviorSanitizer
#   make bench           frame-time table, degree and pixel sweeps, plots (bench/out/)
#   make bench-peers     equal-work whole-process times against surf and jsurf
#   make accuracy        the full accuracy test against the certified renderer
#   make accuracy-sweep  quick: the default path never behind --precision double
#   make deps            install missing Debian packages only
#   make fuzz            run each libFuzzer target for FUZZ_SECONDS (60) s
#   make gallery         contact sheet of surfaces/ in build/gallery.png
#   make install         install into PREFIX (/usr/local) under DESTDIR
#   make uninstall       remove what make install put there
#   make                 build the library and programs (no cmocka needed)
#   make tests           build the test programs (cmocka)
#   make clean           remove the build directory (BUILD)
#
# CFLAGS, CPPFLAGS, LDFLAGS and LDLIBS add to the project's own flags
# (e.g. make CFLAGS='-O3 -march=native'); BUILD=DIR moves the objects.
#
# Objects go to build/ (build/asan/ with SANITIZE=1, build/fuzz/ for fuzz).

CC      ?= cc
SANITIZE ?= 0

ifeq ($(SANITIZE),1)
BUILD   ?= build/asan
SANFLAGS = -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
OPT      = -O1
else
BUILD   ?= build
SANFLAGS =
OPT      = -O2
endif

PKGS      = osmesa egl libpng zlib glfw3
PKG_CFLAGS = $(shell pkg-config --cflags $(PKGS) 2>/dev/null)
PKG_LIBS   = $(shell pkg-config --libs egl libpng zlib 2>/dev/null)
GLFW_LIBS  = $(shell pkg-config --libs glfw3 2>/dev/null)
# The viewer's on-screen text: FreeType glyphs of a font found by fontconfig.
FONT_CFLAGS = $(shell pkg-config --cflags freetype2 fontconfig 2>/dev/null)
FONT_LIBS   = $(shell pkg-config --libs freetype2 fontconfig 2>/dev/null)
CMOCKA_LIBS = $(shell pkg-config --libs cmocka 2>/dev/null)

# The project's own flags live in AS_*; a user's CFLAGS, CPPFLAGS,
# LDFLAGS and LDLIBS add to them (and come later, so CFLAGS=-O3 wins over
# the default optimisation while the warnings stay).
CFLAGS   ?= $(OPT) -g
AS_CFLAGS  = -std=c11 -Wall -Wextra -Werror -MMD -MP -D_DEFAULT_SOURCE \
             -Isrc -I$(BUILD)/gen $(PKG_CFLAGS) $(SANFLAGS)
AS_LDFLAGS = $(SANFLAGS)
# FLINT/Arb for the certified module (src/exact*.c); Debian's names.
FLINT_LIBS = -lflint-arb -lflint -lgmp
AS_LDLIBS  = $(PKG_LIBS) -lm -lpthread
COMPILE    = $(CC) $(AS_CFLAGS) $(CPPFLAGS) $(CFLAGS)
LINK       = $(CC) $(AS_LDFLAGS) $(LDFLAGS)

# The certified renderer and the ball fall-back (the code that needs
# FLINT) are a module of their own, libalgsurf-exact.so, that the library
# opens on first use (src/exact_module.c); exact_host.c is its way back
# into the library. The tests link its objects directly instead.
EXACT_SRCS := $(filter-out src/exact_module.c src/exact_host.c,$(wildcard src/exact*.c))
EXACT_OBJS := $(EXACT_SRCS:src/%.c=$(BUILD)/src/%.o)
MODULE     := $(BUILD)/libalgsurf-exact.so
LIB_SRCS   := $(filter-out $(EXACT_SRCS) src/exact_host.c,$(wildcard src/*.c))
LIB_OBJS   := $(LIB_SRCS:src/%.c=$(BUILD)/src/%.o) $(BUILD)/gen/shaders.o
GLSL       := $(sort $(wildcard glsl/*.glsl))
LIB        := $(BUILD)/libalgsurf.a

PROGS      := $(BUILD)/algsurf-render $(BUILD)/algsurf-bench $(BUILD)/algsurf-view \
              $(BUILD)/algsurf-accuracy $(BUILD)/algsurf-convert
TEST_SRCS  := $(wildcard tests/test_*.c)
TESTS      := $(TEST_SRCS:tests/%.c=$(BUILD)/tests/%)
TEST_UTIL  := $(BUILD)/tests/util.o

.PHONY: all tests deps demo test check bench bench-peers accuracy accuracy-sweep golden clean \
        fuzz fuzz-run gallery
# The library and programs; the tests (which need cmocka) build under
# `make test` / `make check`.
all: $(LIB) $(MODULE) $(PROGS)
tests: $(TESTS) $(BUILD)/tests/imgcmp $(BUILD)/bench-sweep

deps:
	@sh tools/deps.sh

# The two Quick-start commands: packages first, then a fresh make that sees them.
demo: deps
	@$(MAKE) --no-print-directory all
	@$(BUILD)/algsurf-render surfaces/barth6.surf -o $(BUILD)/demo.png --size 800x800
	@echo "demo image: $(abspath $(BUILD)/demo.png)"

test: deps
	@$(MAKE) --no-print-directory check

check: all tests
	@SANITIZE=$(SANITIZE) sh tests/run.sh $(BUILD)

bench: deps
	@$(MAKE) --no-print-directory all $(BUILD)/bench-sweep
	@sh tools/bench.sh $(BUILD)
	@sh tools/bench_view.sh $(BUILD)

# Whole-process times against surf and jsurf, where they are installed.
bench-peers: deps
	@$(MAKE) --no-print-directory all $(BUILD)/mask-iou
	@sh tools/bench_peers.sh $(BUILD)

# Packages first (clang and its fuzzer runtime), then a fresh make.
fuzz: deps
	@$(MAKE) --no-print-directory fuzz-run

# Every surface of surfaces/ rendered small, in one labelled grid.
GALLERY_SIDE ?= 160
gallery: deps
	@$(MAKE) --no-print-directory -s $(BUILD)/algsurf-render
	@sh tools/gallery.sh $(BUILD) $(BUILD)/gallery.png $(GALLERY_SIDE)

# The accuracy test of docs/DESIGN.md: every surface of surfaces/ and
# tests/accuracy/ with its own clip, the default sphere and a sphere of
# radius 3, at 256x256, default options, through EGL and OSMesa, against
# the certified renderer (its frames kept in ACCURACY_CACHE, so a rerun
# only draws). Fails if any row falls short. ACCURACY_SURFACES,
# ACCURACY_BACKENDS and ACCURACY_FLAGS override (e.g. ACCURACY_FLAGS=
# '--paths gpu,double,cpu' for the other paths too).
ACCURACY_SURFACES ?= $(sort $(wildcard surfaces/*.surf)) \
    tests/accuracy/chmutov_pn16.surf
ACCURACY_BACKENDS ?= egl-surfaceless osmesa
ACCURACY_CACHE ?= $(BUILD)/accuracy-cache
ACCURACY_FLAGS ?= --paths gpu
accuracy: deps
	@$(MAKE) --no-print-directory all
	@mkdir -p $(ACCURACY_CACHE)
	@rc=0; for b in $(ACCURACY_BACKENDS); do \
	    echo "== $$b"; \
	    $(BUILD)/algsurf-accuracy --strict --backend $$b \
	        --cache $(ACCURACY_CACHE) $(ACCURACY_FLAGS) \
	        $(ACCURACY_SURFACES) || rc=1; \
	done; exit $$rc

# The quick sweep for hits behind the first sheet: the default path against
# --precision double at 96x96 (tools/accuracy_sweep.sh).
accuracy-sweep: deps
	@$(MAKE) --no-print-directory all
	@sh tools/accuracy_sweep.sh $(BUILD)

# Rewrite the golden images in tests/golden/ from this machine's renders.
golden: all $(BUILD)/tests/test_gl
	ALGSURF_GOLDEN_UPDATE=1 $(BUILD)/tests/test_gl

# Removes $(BUILD) (build/, which holds build/asan and build/fuzz, unless
# BUILD or SANITIZE=1 names another).
clean:
	rm -rf $(BUILD)

Q = @
# The CPU ray caster's vector-lane helpers take vectors by value, always
# inlined (no call's ABI involved): GCC's note on that ABI is noise there.
$(BUILD)/src/cpu_trace.o: AS_CFLAGS += -Wno-psabi

$(BUILD)/src/%.o: src/%.c
	@mkdir -p $(dir $@)
	@echo "  CC      $<"
	$(Q)$(COMPILE) -c $< -o $@

# Shaders are embedded at build time: glsl/*.glsl -> one generated C file.
$(BUILD)/embed_glsl: tools/embed_glsl.c
	@mkdir -p $(dir $@)
	$(CC) -std=c11 -O1 -Wall -Wextra -Werror $< -o $@

$(BUILD)/gen/shaders.c: $(BUILD)/embed_glsl $(GLSL)
	@mkdir -p $(dir $@)
	@echo "  EMBED   glsl/*.glsl"
	$(Q)$(BUILD)/embed_glsl $@ $(GLSL)

$(BUILD)/gen/shaders.o: $(BUILD)/gen/shaders.c
	$(Q)$(COMPILE) -c $< -o $@

$(LIB): $(LIB_OBJS)
	@rm -f $@
	@echo "  AR      $@"
	$(Q)ar rcs $@ $^

# The module: -Bsymbolic binds its calls of the library's functions to its
# own forwarders (exact_host.c); -z defs proves it needs nothing else
# (not under the sanitizers, whose runtime the program holds).
MODULE_DEFS = $(if $(filter 1,$(SANITIZE)),,-Wl,-z,defs)
$(MODULE): $(EXACT_OBJS) $(BUILD)/src/exact_host.o
	@echo "  LD      $@"
	$(Q)$(LINK) -shared -Wl,-Bsymbolic $(MODULE_DEFS) $^ $(FLINT_LIBS) -lm \
	    -lpthread $(LDLIBS) -o $@

# Where an installed library looks for the module last: LIBDIR/algsurf,
# in a generated header that changes (and so rebuilds the library) only
# when LIBDIR does, also when it is first given to make install.
$(BUILD)/gen/module_dir.h: FORCE
	@mkdir -p $(dir $@)
	@echo '#define AS_EXACT_MODULE_DIR "$(LIBDIR)/algsurf"' > $@.tmp
	@if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
$(BUILD)/src/exact_module.o: $(BUILD)/gen/module_dir.h
.PHONY: FORCE
FORCE:
# A program is built with the module beside it, which it finds there.
$(PROGS): | $(MODULE)

$(BUILD)/tools/%.o: tools/%.c
	@mkdir -p $(dir $@)
	@echo "  CC      $<"
	$(Q)$(COMPILE) -c $< -o $@

$(BUILD)/algsurf-render: $(BUILD)/tools/render.o $(BUILD)/tools/cli.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

$(BUILD)/algsurf-bench: $(BUILD)/tools/bench.o $(BUILD)/tools/cli.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

# Benchmark helpers: mask agreement of two pictures (make bench-peers),
# one row of the sweeps (make bench).
$(BUILD)/mask-iou: $(BUILD)/tools/mask_iou.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

$(BUILD)/bench-sweep: $(BUILD)/tools/bench_sweep.o $(BUILD)/tools/cli.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

$(BUILD)/algsurf-accuracy: $(BUILD)/tools/accuracy.o $(BUILD)/tools/cli.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

$(BUILD)/algsurf-convert: $(BUILD)/tools/convert.o $(BUILD)/tools/cli.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

# The viewer: its parts, and its own shaders (tools/glsl/) embedded the same
# way as the library's.
VIEW_OBJS := $(addprefix $(BUILD)/tools/,view.o view_input.o view_overlay.o \
               view_script.o orbit.o ui.o text.o cli.o) $(BUILD)/gen/ui_glsl.o
UI_GLSL   := $(sort $(wildcard tools/glsl/*.glsl))

$(BUILD)/tools/text.o: AS_CFLAGS += $(FONT_CFLAGS)

$(BUILD)/gen/ui_glsl.c: $(BUILD)/embed_glsl $(UI_GLSL)
	@mkdir -p $(dir $@)
	@echo "  EMBED   tools/glsl/*.glsl"
	$(Q)$(BUILD)/embed_glsl -p ui_glsl ui_glsl.h $@ $(UI_GLSL)

$(BUILD)/gen/ui_glsl.o: $(BUILD)/gen/ui_glsl.c
	$(Q)$(COMPILE) -Itools -c $< -o $@

$(BUILD)/algsurf-view: $(VIEW_OBJS) $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) $(GLFW_LIBS) $(FONT_LIBS) -o $@

$(BUILD)/tests/%.o: tests/%.c
	@mkdir -p $(dir $@)
	@echo "  CC      $<"
	$(Q)$(COMPILE) -c $< -o $@

$(BUILD)/tests/test_%: $(BUILD)/tests/test_%.o $(TEST_UTIL) $(EXACT_OBJS) $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(FLINT_LIBS) $(LDLIBS) $(CMOCKA_LIBS) -o $@

# The viewer's camera is tested on its own.
$(BUILD)/tests/test_orbit: $(BUILD)/tools/orbit.o

# Image checks for the viewer's test (not a test program itself).
$(BUILD)/tests/imgcmp: $(BUILD)/tests/imgcmp.o $(LIB)
	@echo "  LD      $@"
	$(Q)$(LINK) $^ $(AS_LDLIBS) $(LDLIBS) -o $@

# Keep the test objects that pattern rules make on the way (and their
# dependency files' use) instead of deleting them after each build.
.SECONDARY:

# ---- fuzzing: clang + libFuzzer, ASan and UBSan, no GL context ----
# The library sources that need no GL (all but the GL layer, whose files
# include gl_internal.h) are compiled into each fuzzer in build/fuzz/.
# Each target runs on a copy of its seed corpus there, and
# an input that crashes, leaks, hangs (> 2 s) or hits UB is saved beside
# it as fuzz_NAME-crash-..., -leak-..., -timeout-... and fails the run.
FUZZ_SECONDS ?= 60
FUZZ_CC      ?= clang
FUZZ_BUILD   := build/fuzz
FUZZERS      := fuzz_parse fuzz_scene fuzz_import
FUZZ_BINS    := $(FUZZERS:%=$(FUZZ_BUILD)/%)
FUZZ_SAN     := -fsanitize=address,undefined -fno-sanitize-recover=all \
                -fno-omit-frame-pointer
# A smaller expansion budget (src/parse.c) keeps every run well under the
# 2 s timeout, and so does a smaller octree budget (src/octree.c); the
# refusal and budget paths are fuzzed all the same. The CPU ray caster's
# vector lanes are built for degree 6 only (src/cpu_trace.c,
# LANES_DEGREES: all eight took clang five minutes with the sanitizers, one
# takes 70 s); other degrees take its one-ray code, fuzzed all the same.
FUZZ_CFLAGS  := -std=c11 -g -O1 -Wall -Wextra -D_DEFAULT_SOURCE -Isrc \
                -I$(BUILD)/gen $(shell pkg-config --cflags libpng 2>/dev/null) \
                $(PKG_CFLAGS) -DAS_EXPANSION_BUDGET=30000000 -DAS_OCTREE_WORK_BUDGET=3e6 \
                '-DAS_LANES_DEGREES(X)=X(6)'
FUZZ_LIBS    := $(shell pkg-config --libs libpng zlib 2>/dev/null) -lm -lpthread
FUZZ_GL_SRCS := renderer.c gl.c gl_shader.c gl_kernels.c gl_cache.c gl_build.c ctx_egl.c ctx_osmesa.c \
                ctx_lent.c
# (the certified module is not in LIB_SRCS: the fuzzers have no ball
# fall-back, whose rays keep their double answers)
FUZZ_NO_SRCS := $(FUZZ_GL_SRCS)
FUZZ_SRCS    := $(filter-out $(FUZZ_NO_SRCS:%=src/%),$(LIB_SRCS))
FUZZ_OBJS    := $(FUZZ_SRCS:src/%.c=$(FUZZ_BUILD)/src/%.o)

fuzz-run: $(FUZZ_BINS)
	@failed=0; for f in $(FUZZERS); do \
	    sh tests/fuzz/run.sh $(FUZZ_BUILD)/$$f tests/fuzz/corpus_$${f#fuzz_} \
	        $(FUZZ_BUILD) $(FUZZ_SECONDS) tests/fuzz/$${f#fuzz_}.dict || \
	        failed=1; \
	done; exit $$failed

$(FUZZ_BUILD)/src/exact_module.o: $(BUILD)/gen/module_dir.h
$(FUZZ_BUILD)/src/%.o: src/%.c
	@mkdir -p $(dir $@)
	@echo "  CC      $< (fuzz)"
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -MMD -MP -fsanitize=fuzzer-no-link \
	    $(FUZZ_SAN) -c $< -o $@

$(FUZZ_BINS): $(FUZZ_BUILD)/%: tests/fuzz/%.c $(FUZZ_OBJS)
	@echo "  LD      $@"
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -fsanitize=fuzzer $(FUZZ_SAN) $^ \
	    $(FUZZ_LIBS) -o $@

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
-include $(wildcard $(FUZZ_BUILD)/src/*.d)

# ---- packaging: shared library, make install / uninstall, pkg-config ----
# The library's objects are position-independent, so that the same objects
# make libalgsurf.a and libalgsurf.so (soname libalgsurf.so.0).
VERSION    := $(shell sed -n 's/^\#define AS_VERSION "\(.*\)"/\1/p' src/algsurf.h)
SOMAJOR    := $(firstword $(subst ., ,$(VERSION)))
SONAME     := libalgsurf.so.$(SOMAJOR)
SHLIB      := $(BUILD)/libalgsurf.so.$(VERSION)
PUBLIC_HEADERS := $(wildcard src/algsurf*.h)
INSTALL_PROGS  := $(filter-out $(BUILD)/algsurf-bench,$(PROGS))
MANPAGES   := $(INSTALL_PROGS:$(BUILD)/%=man/%.1)

PREFIX     ?= /usr/local
BINDIR     ?= $(PREFIX)/bin
LIBDIR     ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
DATADIR    ?= $(PREFIX)/share
MANDIR     ?= $(DATADIR)/man
INSTALL    ?= install

.PHONY: shared install uninstall
all: shared
shared: $(SHLIB)

$(BUILD)/src/%.o $(BUILD)/gen/shaders.o: AS_CFLAGS += -fPIC
# Objects built before they were position-independent are rebuilt once:
# until a shared library has been linked in BUILD (pic.stamp), each object
# depends on a phony target.
ifeq ($(wildcard $(BUILD)/pic.stamp),)
$(LIB_OBJS) $(EXACT_OBJS) $(BUILD)/src/exact_host.o: pic-rebuild
endif
.PHONY: pic-rebuild
pic-rebuild:
	@:

$(SHLIB): $(LIB_OBJS)
	@echo "  LD      $@"
	$(Q)$(LINK) -shared -Wl,-soname,$(SONAME) $^ $(AS_LDLIBS) $(LDLIBS) -o $@
	@ln -sf $(notdir $@) $(BUILD)/$(SONAME)
	@ln -sf $(SONAME) $(BUILD)/libalgsurf.so
	@touch $(BUILD)/pic.stamp

# algsurf.pc, written at install time for the PREFIX given then.
# Requires.private and Libs.private are what a static link needs
# (pkg-config --static; FLINT is not among them: only the certified
# module, installed in LIBDIR/algsurf, links it); the shared library
# records them itself.
PC_DIRS = -e 's|@PREFIX@|$(PREFIX)|' -e 's|@VERSION@|$(VERSION)|' \
    -e 's|@LIBS_PRIVATE@|-lm -lpthread|' \
    -e 's|@LIBDIR@|$(patsubst $(PREFIX)/%,$${prefix}/%,$(LIBDIR))|' \
    -e 's|@INCLUDEDIR@|$(patsubst $(PREFIX)/%,$${prefix}/%,$(INCLUDEDIR))|'

install: $(LIB) $(SHLIB) $(MODULE) $(INSTALL_PROGS)
	$(INSTALL) -d $(DESTDIR)$(BINDIR) $(DESTDIR)$(LIBDIR)/pkgconfig \
	    $(DESTDIR)$(LIBDIR)/algsurf \
	    $(DESTDIR)$(INCLUDEDIR) $(DESTDIR)$(MANDIR)/man1 \
	    $(DESTDIR)$(DATADIR)/algsurf/surfaces
	$(INSTALL) -m 755 $(INSTALL_PROGS) $(DESTDIR)$(BINDIR)
	$(INSTALL) -m 644 $(LIB) $(DESTDIR)$(LIBDIR)
	$(INSTALL) -m 755 $(SHLIB) $(DESTDIR)$(LIBDIR)
	$(INSTALL) -m 755 $(MODULE) $(DESTDIR)$(LIBDIR)/algsurf
	ln -sf $(notdir $(SHLIB)) $(DESTDIR)$(LIBDIR)/$(SONAME)
	ln -sf $(SONAME) $(DESTDIR)$(LIBDIR)/libalgsurf.so
	sed $(PC_DIRS) tools/algsurf.pc.in >$(DESTDIR)$(LIBDIR)/pkgconfig/algsurf.pc
	$(INSTALL) -m 644 $(PUBLIC_HEADERS) $(DESTDIR)$(INCLUDEDIR)
	$(INSTALL) -m 644 $(MANPAGES) $(DESTDIR)$(MANDIR)/man1
	$(INSTALL) -m 644 surfaces/*.surf $(DESTDIR)$(DATADIR)/algsurf/surfaces

# Removes the files install writes (by name) and the gallery's directories
# if nothing else is left in them.
uninstall:
	rm -f $(INSTALL_PROGS:$(BUILD)/%=$(DESTDIR)$(BINDIR)/%) \
	    $(DESTDIR)$(LIBDIR)/libalgsurf.a $(DESTDIR)$(LIBDIR)/$(notdir $(SHLIB)) \
	    $(DESTDIR)$(LIBDIR)/$(SONAME) $(DESTDIR)$(LIBDIR)/libalgsurf.so \
	    $(DESTDIR)$(LIBDIR)/pkgconfig/algsurf.pc \
	    $(DESTDIR)$(LIBDIR)/algsurf/$(notdir $(MODULE)) \
	    $(PUBLIC_HEADERS:src/%=$(DESTDIR)$(INCLUDEDIR)/%) \
	    $(MANPAGES:man/%=$(DESTDIR)$(MANDIR)/man1/%) \
	    $(patsubst %,$(DESTDIR)$(DATADIR)/algsurf/%,$(wildcard surfaces/*.surf))
	rmdir $(DESTDIR)$(DATADIR)/algsurf/surfaces $(DESTDIR)$(DATADIR)/algsurf \
	    $(DESTDIR)$(LIBDIR)/algsurf \
	    2>/dev/null || true
