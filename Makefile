# omnicaster: one GNU Makefile, out-of-tree build/ (see README.md).
#
#   make test     build and run every host test (installs what is missing)
#   make run      the demonstration run (README.md)
#   make host     build/host/omnicaster, the host command line
#   make bench    closed form against the oracle, ns per evaluation
#   make deps     install the Debian packages the build and tests need
#   make format   reformat the sources with clang-format
#   V=1           show the commands

BUILD   := build
HOSTDIR := $(BUILD)/host
TESTDIR := $(BUILD)/test
TGTDIR  := $(BUILD)/target

Q := @
ifeq ($(V),1)
Q :=
endif

HOST_CC   ?= gcc
TARGET_CC := arm-none-eabi-gcc
TARGET_NM := arm-none-eabi-nm

WARNINGS := -std=c11 -Wall -Wextra -Werror -Wshadow -Wundef -Wdouble-promotion -Wconversion \
            -Wcast-align -Wstrict-prototypes -Wmissing-prototypes -Wvla -fno-common
# Bit-exact host/target floats: no contraction into FMA, no errno side paths
# (sqrt becomes one instruction), never fast-math.
FPFLAGS  := -ffp-contract=off -fno-math-errno
DEPFLAGS := -MMD -MP

LIB_DIRS := dynamics control
LIB_SRC  := $(foreach d,$(LIB_DIRS),$(wildcard $(d)/*.c))
INCLUDES := $(addprefix -I,$(LIB_DIRS)) -Itests-host -Itests-host/oracle -Itests-host/plant \
            -Itests-host/cli
# Host programs use POSIX (clock_gettime, fmemopen) and M_PI.
HOST_DEFS := -D_DEFAULT_SOURCE

HOST_CFLAGS := $(WARNINGS) $(FPFLAGS) $(DEPFLAGS) -O2 -g $(INCLUDES) $(HOST_DEFS)
TEST_CFLAGS := $(WARNINGS) $(FPFLAGS) $(DEPFLAGS) -O1 -g -fno-omit-frame-pointer \
               -fsanitize=address,undefined -fno-sanitize-recover=undefined $(INCLUDES) $(HOST_DEFS)
TEST_LDLIBS := -lcmocka -lm

TARGET_ARCH   := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
TARGET_CFLAGS := $(TARGET_ARCH) $(WARNINGS) $(FPFLAGS) $(DEPFLAGS) -O2 -g -ffreestanding \
                 -fstack-usage -Wstack-usage=512 $(addprefix -I,$(LIB_DIRS))

# Host programs (tests-host/): the command line, the oracle and the plant built on it.
ORACLE_SRC := tests-host/oracle/oracle.c tests-host/plant/plant.c
CLI_SRC    := $(wildcard tests-host/cli/*.c)
CLI_MAIN   := tests-host/cli/main.c
CLI_LIB    := $(filter-out $(CLI_MAIN),$(CLI_SRC))
TESTUTIL   := tests-host/testutil.c

# One host test executable per module: tests-host/test_<module>.c.
TEST_SRC  := $(wildcard tests-host/test_*.c)
TEST_BINS := $(patsubst tests-host/%.c,$(TESTDIR)/%,$(TEST_SRC))

host_obj = $(patsubst %.c,$(HOSTDIR)/obj/%.o,$(1))
test_obj = $(patsubst %.c,$(TESTDIR)/obj/%.o,$(1))
tgt_obj  = $(patsubst %.c,$(TGTDIR)/obj/%.o,$(1))

OMNICASTER      := $(HOSTDIR)/omnicaster
OMNICASTER_TEST := $(TESTDIR)/omnicaster
TARGET_LIB_OBJ  := $(call tgt_obj,$(LIB_SRC))

.PHONY: all host test run bench deps deps-check format format-check clean target-lib
.DEFAULT_GOAL := all

all: host

host: $(OMNICASTER)

$(OMNICASTER): $(call host_obj,$(LIB_SRC) $(ORACLE_SRC) $(CLI_SRC))
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -o $@ $^ -lm

$(OMNICASTER_TEST): $(call test_obj,$(LIB_SRC) $(ORACLE_SRC) $(CLI_SRC))
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -o $@ $^ -lm

# Every test links the real libraries; fakes live beside the test.
$(TESTDIR)/test_%: $(TESTDIR)/obj/tests-host/test_%.o \
		$(call test_obj,$(LIB_SRC) $(ORACLE_SRC) $(CLI_LIB) $(TESTUTIL))
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -o $@ $^ $(TEST_LDLIBS)

$(HOSTDIR)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	@echo "  CC      $<"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -c -o $@ $<

$(TESTDIR)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	@echo "  CC      $< (asan,ubsan)"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -c -o $@ $<

$(TGTDIR)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	@echo "  CC      $< (cortex-m4f)"
	$(Q)$(TARGET_CC) $(TARGET_CFLAGS) -c -o $@ $<

target-lib: $(TARGET_LIB_OBJ)

deps:
	$(Q)sh tests-host/scripts/deps.sh install

deps-check:
	$(Q)sh tests-host/scripts/deps.sh check || $(MAKE) --no-print-directory deps

# The test run: every test binary, the CLI checks, the cross-compiled
# library's symbol check and the format check, then one closing line.
test: deps-check
	$(Q)$(MAKE) --no-print-directory $(TEST_BINS) $(OMNICASTER_TEST) $(OMNICASTER) target-lib
	$(Q)sh tests-host/scripts/run_tests.sh $(TEST_BINS) \
		"script:sh tests-host/scripts/check_target_objects.sh $(TARGET_NM) $(TARGET_LIB_OBJ)" \
		"script:sh tests-host/scripts/check_cli.sh $(OMNICASTER_TEST)" \
		"script:sh tests-host/scripts/check_sim.sh $(OMNICASTER)" \
		"script:sh tests-host/scripts/check_format.sh"

bench: $(OMNICASTER)
	$(Q)$(OMNICASTER) bench

run: deps-check
	$(Q)$(MAKE) --no-print-directory $(OMNICASTER)
	$(Q)sh tests-host/scripts/demo.sh $(OMNICASTER)

FORMAT_SRC = $(shell git ls-files '*.c' '*.h' 2>/dev/null)
format:
	$(Q)clang-format -i $(FORMAT_SRC)

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
