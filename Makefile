# omnicaster: one GNU Makefile, out-of-tree build/ (see README.md).
#
#   make test     build and run every host test (installs what is missing)
#   make run      the demonstration run: the F407 image on the emulated board (README.md)
#   make host     build/host/omnicaster, the host command line
#   make bench    closed form against the oracle, ns per evaluation
#   make firmware build/target/omnicaster-f407.elf (.bin .hex .map .lst .su)
#   make size     flash and RAM use of the firmware
#   make flash    program a board over ST-Link with openocd (docs/board.md)
#   make golden   regenerate tests-host/logs/ from QEMU runs, saying what changed
#   make fuzz     run every fuzz target for FUZZ_SECONDS (default 60) each
#   make fuzz-cov line coverage of hal/app.c and control/ by fuzz_session's corpus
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
TARGET_CC      := arm-none-eabi-gcc
TARGET_NM      := arm-none-eabi-nm
TARGET_OBJCOPY := arm-none-eabi-objcopy
TARGET_OBJDUMP := arm-none-eabi-objdump
TARGET_SIZE    := arm-none-eabi-size

# Control rate of the firmware image, Hz (1000..10000, a divisor of 1 MHz).
CONTROL_RATE_HZ ?= 1000

WARNINGS := -std=c11 -Wall -Wextra -Werror -Wshadow -Wundef -Wdouble-promotion -Wconversion \
            -Wcast-align -Wstrict-prototypes -Wmissing-prototypes -Wvla -fno-common
# Bit-exact host/target floats: no contraction into FMA, no errno side paths
# (sqrt becomes one instruction), never fast-math.
FPFLAGS  := -ffp-contract=off -fno-math-errno
DEPFLAGS := -MMD -MP

LIB_DIRS := dynamics control
LIB_SRC  := $(foreach d,$(LIB_DIRS),$(wildcard $(d)/*.c))
INCLUDES := $(addprefix -I,$(LIB_DIRS)) -Ihal -Itests-host -Itests-host/oracle -Itests-host/plant \
            -Itests-host/cli -Itests-host/mujoco -Itests-host/f407emu -I$(BUILD)/gen
# Host programs use POSIX (clock_gettime, fmemopen) and M_PI.
HOST_DEFS := -D_DEFAULT_SOURCE

HOST_CFLAGS := $(WARNINGS) $(FPFLAGS) $(DEPFLAGS) -O2 -g $(INCLUDES) $(HOST_DEFS)
TEST_CFLAGS := $(WARNINGS) $(FPFLAGS) $(DEPFLAGS) -O1 -g -fno-omit-frame-pointer \
               -fsanitize=address,undefined -fno-sanitize-recover=undefined $(INCLUDES) $(HOST_DEFS)
TEST_LDLIBS := -lcmocka -lm

TARGET_ARCH   := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
FW_INCLUDES   := -Ihal -Idrivers -Istartup
TARGET_CFLAGS := $(TARGET_ARCH) $(WARNINGS) $(FPFLAGS) $(DEPFLAGS) -O2 -g -ffreestanding \
                 -ffunction-sections -fdata-sections -fstack-usage -Wstack-usage=512 \
                 -fcallgraph-info=su $(addprefix -I,$(LIB_DIRS)) $(FW_INCLUDES)
# The control step's libraries at -O3 (docs/step-cost.md): unrolled loops cut its
# instruction count by a third; IEEE operations are not reassociated at any -O.
# No loop becomes a call to memcpy/memset: the firmware's copy byte by byte.
TARGET_LIB_OPT := -O3 -fno-tree-loop-distribute-patterns
# In the firmware the libraries are one translation unit (LIB_UNITY), so that
# the step's small functions inline across files, and GCC may inline a little
# more (docs/step-cost.md: 2747 -> 2494 instructions a step, 13 KiB more flash).
# Unlike -flto this keeps -fstack-usage and -fcallgraph-info true of the code
# that runs (check_firmware.sh). The per-file objects serve check_target_objects.
TARGET_UNITY_OPT := --param max-inline-insns-auto=800

# Host programs (tests-host/): the command line, the oracle and the plant built on it.
ORACLE_SRC := tests-host/oracle/oracle.c tests-host/plant/plant.c
# The link protocol and the firmware's controller tables are shared with the host tools.
PROTO_SRC  := hal/protocol.c hal/app_config.c
CLI_SRC    := $(wildcard tests-host/cli/*.c)
CLI_MAIN   := tests-host/cli/main.c
CLI_LIB    := $(filter-out $(CLI_MAIN),$(CLI_SRC))
TESTUTIL   := tests-host/testutil.c
# The second plant on MuJoCo (docs/mujoco.md); host programs link libmujoco.
MUJOCO_SRC := $(wildcard tests-host/mujoco/*.c)
# The register-level STM32F407 emulator on Unicorn (docs/f407emu.md); host programs link
# libunicorn. target_layout.c is compiled for the target only: the firmware's struct
# layout as absolute symbols, turned into $(EMU_LAYOUT) for the probe (cli/hil_emu.c).
F407EMU_SRC := $(filter-out %/target_layout.c %/chip_stub.c,$(wildcard tests-host/f407emu/*.c))
EMU_LAYOUT  := $(BUILD)/gen/target_layout.h
VERSION_H   := $(BUILD)/gen/version.h

# One host test executable per module: tests-host/test_<module>.c.
TEST_SRC  := $(wildcard tests-host/test_*.c)
TEST_BINS := $(patsubst tests-host/%.c,$(TESTDIR)/%,$(TEST_SRC))

host_obj = $(patsubst %.c,$(HOSTDIR)/obj/%.o,$(1))
test_obj = $(patsubst %.c,$(TESTDIR)/obj/%.o,$(1))
tgt_obj  = $(patsubst %.c,$(TGTDIR)/obj/%.o,$(1))

# The firmware: startup, drivers, the application and one board under hal/
# (with the boards' shared Cortex-M part).
APP_SRC      := hal/app.c hal/app_config.c hal/protocol.c
FW_COMMON    := $(wildcard startup/*.c) $(wildcard drivers/*.c) $(APP_SRC) hal/cortex_m.c
LIB_UNITY    := $(TGTDIR)/unity/lib.c
LIB_UNITY_OBJ := $(TGTDIR)/obj/unity/lib.o
FW_F407      := $(TGTDIR)/omnicaster-f407
FW_F407_OBJ  := $(call tgt_obj,$(FW_COMMON) hal/f407/board.c) $(LIB_UNITY_OBJ)
FW_QEMU      := $(TGTDIR)/omnicaster-qemu
FW_QEMU_OBJ  := $(call tgt_obj,$(FW_COMMON) hal/qemu/board.c) $(LIB_UNITY_OBJ)
FW_LDFLAGS   := $(TARGET_ARCH) -nostdlib -nostartfiles -Wl,--gc-sections -Wl,--fatal-warnings
FW_CONFIG    := $(TGTDIR)/config.stamp

OMNICASTER      := $(HOSTDIR)/omnicaster
OMNICASTER_TEST := $(TESTDIR)/omnicaster
TARGET_LIB_OBJ  := $(call tgt_obj,$(LIB_SRC))

.PHONY: all host test run bench deps deps-check format format-check clean target-lib \
        firmware size flash golden fuzz fuzz-cov FORCE
.DEFAULT_GOAL := all

all: host

host: $(OMNICASTER)

$(OMNICASTER): $(call host_obj,$(LIB_SRC) $(PROTO_SRC) $(ORACLE_SRC) $(MUJOCO_SRC) $(CLI_SRC) \
		$(F407EMU_SRC))
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -o $@ $^ -lmujoco -lunicorn -lm

$(OMNICASTER_TEST): $(call test_obj,$(LIB_SRC) $(PROTO_SRC) $(ORACLE_SRC) $(MUJOCO_SRC) $(CLI_SRC) \
		$(F407EMU_SRC))
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -o $@ $^ -lmujoco -lunicorn -lm

# The firmware's struct layout for the emulator's probe, from the cross compiler.
$(EMU_LAYOUT): $(TGTDIR)/obj/tests-host/f407emu/target_layout.o
	@mkdir -p $(dir $@)
	@echo "  GEN     $@"
	$(Q){ echo '/* Generated by the Makefile from $<: struct app as the target lays it out. */'; \
	  $(TARGET_NM) $< | awk '$$2 == "A" && $$3 ~ /^layout_/ { \
	    printf "#define %s 0x%su\n", toupper($$3), $$1 }'; } > $@.tmp
	$(Q)mv $@.tmp $@
$(call host_obj,tests-host/cli/hil_emu.c) $(call test_obj,tests-host/cli/hil_emu.c): $(EMU_LAYOUT)

# The commit the host tool is built from, for omnicaster --version; rewritten
# only when it changes, so main.c rebuilds then and only then.
$(VERSION_H): FORCE
	@mkdir -p $(dir $@)
	$(Q)v=$$(git describe --always --dirty 2>/dev/null || echo unknown); \
	  printf '#define OMNICASTER_GIT "%s"\n' "$$v" > $@.tmp; \
	  if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi
$(call host_obj,tests-host/cli/main.c) $(call test_obj,tests-host/cli/main.c): $(VERSION_H)

# Each test links its module, what that module needs under it and the fakes it
# uses, nothing more (a missing piece is a link error naming it). What each
# piece needs, by its calls (make links an object once however often it is named):
UT_FMATH    := dynamics/fmath.c
UT_KIN      := dynamics/kinematics.c dynamics/robot.c $(UT_FMATH)
UT_DYN      := dynamics/dynamics.c $(UT_KIN)
UT_DIST     := dynamics/distribution.c dynamics/mat3.c $(UT_KIN)
UT_IMPULSE  := dynamics/impulse.c dynamics/mat3.c $(UT_DYN)
UT_ACTUATOR := control/actuator.c dynamics/robot.c $(UT_FMATH)
UT_CTL      := $(wildcard control/*.c) $(UT_DYN) $(UT_DIST)
UT_APP      := hal/app.c tests-host/fake_hal.c $(PROTO_SRC) $(UT_CTL)
UT_ORACLE   := tests-host/oracle/oracle.c
UT_PLANT    := tests-host/plant/plant.c $(UT_ORACLE)
UT_BRIDGE   := tests-host/cli/oracle_bridge.c $(UT_PLANT)
UT_RNG      := tests-host/cli/rng.c
UT_UTIL     := $(TESTUTIL) dynamics/robot.c $(UT_RNG)
UT_PARAMS   := tests-host/cli/params_file.c tests-host/cli/textio.c $(UT_ACTUATOR)
UT_PAPER    := $(addprefix tests-host/cli/,paper_maps.c paper_model.c paper_size.c) \
               control/trajectory.c $(UT_ACTUATOR) $(UT_IMPULSE) $(UT_DIST)
UT_MUJOCO   := $(MUJOCO_SRC) $(UT_PLANT)

# atan2 and hypot, which only the host uses, beside their test.
$(TESTDIR)/test_fmath:        $(call test_obj,$(UT_FMATH) tests-host/fmath_ref.c)
$(TESTDIR)/test_kinematics:   $(call test_obj,$(UT_KIN) $(UT_BRIDGE) $(UT_UTIL))
$(TESTDIR)/test_dynamics:     $(call test_obj,$(UT_DYN) $(UT_BRIDGE) $(UT_UTIL))
$(TESTDIR)/test_distribution: $(call test_obj,$(UT_DIST) $(UT_UTIL))
$(TESTDIR)/test_impulse:      $(call test_obj,$(UT_IMPULSE) $(UT_BRIDGE) $(UT_UTIL))
$(TESTDIR)/test_precision:    $(call test_obj,$(UT_IMPULSE) $(UT_DIST) $(UT_BRIDGE) $(UT_UTIL))
$(TESTDIR)/test_control:      $(call test_obj,$(UT_CTL) $(UT_RNG))
$(TESTDIR)/test_monitor:      $(call test_obj,$(UT_CTL))
$(TESTDIR)/test_ctl_check:    $(call test_obj,$(UT_CTL))
$(TESTDIR)/test_app:          $(call test_obj,$(UT_APP) tests-host/app_plant.c $(UT_BRIDGE))
$(TESTDIR)/test_protocol:     $(call test_obj,hal/protocol.c $(UT_RNG))
$(TESTDIR)/test_usart:        $(call test_obj,drivers/usart.c)
$(TESTDIR)/obj/tests-host/test_usart.o $(TESTDIR)/obj/drivers/usart.o: TEST_CFLAGS += -Idrivers
$(TESTDIR)/test_oracle:       $(call test_obj,$(UT_ORACLE))
$(TESTDIR)/test_plant:        $(call test_obj,$(UT_PLANT))
$(TESTDIR)/test_params_file:  $(call test_obj,$(UT_PARAMS))
$(TESTDIR)/test_paper:        $(call test_obj,$(UT_PAPER) $(UT_UTIL))
$(TESTDIR)/test_mujoco:       $(call test_obj,$(UT_MUJOCO) $(UT_DYN) $(UT_BRIDGE) $(UT_UTIL))
$(TESTDIR)/test_mujoco: TEST_LDLIBS += -lmujoco

$(TESTDIR)/test_%: $(TESTDIR)/obj/tests-host/test_%.o
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -o $@ $^ $(TEST_LDLIBS)

# ---- f407emu: the STM32F407 emulator on Unicorn (tests-host/f407emu/) ------
# Programs that run the firmware link F407EMU_SRC (the core and the real chip)
# and -lunicorn. The core's own test links the core with a TEST STUB of the
# chip (chip_stub.c) instead, which nothing else links.
F407EMU_DIR      := tests-host/f407emu
F407EMU_CORE_SRC := $(addprefix $(F407EMU_DIR)/,core.c exc.c mpu.c scs.c f407emu.c)
F407EMU_LDLIBS   := -lunicorn
$(TESTDIR)/obj/tests-host/test_f407emu_core.o: TEST_CFLAGS += -I$(F407EMU_DIR)
$(TESTDIR)/test_f407emu_core: $(TESTDIR)/obj/tests-host/test_f407emu_core.o \
		$(call test_obj,$(F407EMU_CORE_SRC) $(F407EMU_DIR)/chip_stub.c)
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -o $@ $^ -lcmocka $(F407EMU_LDLIBS)
# ---- end f407emu ----------------------------------------------------------

# Host tools for the firmware checks.
FWCHECK := $(HOSTDIR)/fwcheck
$(FWCHECK): $(call host_obj,tests-host/tools/fwcheck.c)
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -o $@ $^

# ---- f407emu: the emulator's peripheral models (tests-host/f407emu/) ----
# Plain C without Unicorn: their test links the models alone, not the libraries.
F407EMU_PERIPH_SRC := $(addprefix tests-host/f407emu/,chip.c rcc.c gpio.c exti.c tim.c usart_dma.c \
                      iwdg.c dbgmcu.c svd.c)
$(TESTDIR)/test_f407emu_periph: $(TESTDIR)/obj/tests-host/test_f407emu_periph.o \
		$(call test_obj,$(F407EMU_PERIPH_SRC))
	@echo "  LD      $@"
	$(Q)$(HOST_CC) $(TEST_CFLAGS) -o $@ $^ -lcmocka
# ---- end f407emu peripheral models ----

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
$(addprefix $(TGTDIR)/obj/,$(addsuffix /%.o,$(LIB_DIRS))): TARGET_CFLAGS += $(TARGET_LIB_OPT)

target-lib: $(TARGET_LIB_OBJ) $(LIB_UNITY_OBJ)

# The libraries' sources, included into one file in a fixed order.
# Rewritten only when the list changes, so that the unit rebuilds only then.
$(LIB_UNITY): FORCE
	@mkdir -p $(dir $@)
	$(Q)printf '/* Generated by the Makefile (LIB_UNITY): the firmware'"'"'s libraries in one unit. */\n' > $@.tmp
	$(Q)for f in $(sort $(LIB_SRC)); do printf '#include "%s"\n' "$$f" >> $@.tmp; done
	$(Q)if cmp -s $@.tmp $@; then rm -f $@.tmp; else mv $@.tmp $@; fi

$(LIB_UNITY_OBJ): $(LIB_UNITY) Makefile
	@mkdir -p $(dir $@)
	@echo "  CC      $(LIB_UNITY) (cortex-m4f, the libraries in one unit)"
	$(Q)$(TARGET_CC) $(TARGET_CFLAGS) $(TARGET_LIB_OPT) $(TARGET_UNITY_OPT) -I. -c -o $@ $<

# Rebuild what depends on the build-time configuration when it changes.
$(FW_CONFIG): FORCE
	@mkdir -p $(dir $@)
	@echo "CONTROL_RATE_HZ=$(CONTROL_RATE_HZ)" | cmp -s - $@ || \
		echo "CONTROL_RATE_HZ=$(CONTROL_RATE_HZ)" > $@
$(TGTDIR)/obj/hal/app.o: $(FW_CONFIG)
$(TGTDIR)/obj/hal/app.o: TARGET_CFLAGS += -DAPP_CONTROL_RATE_HZ=$(CONTROL_RATE_HZ)

firmware: $(FW_F407).elf $(FW_QEMU).elf

# The processor-in-the-loop board for QEMU's netduinoplus2 (docs/pil.md).
$(FW_QEMU).elf: $(FW_QEMU_OBJ) linker/stm32f407vg.ld
	@echo "  LD      $@"
	$(Q)$(TARGET_CC) $(FW_LDFLAGS) -T linker/stm32f407vg.ld -Wl,-Map=$(FW_QEMU).map \
		-o $@ $(FW_QEMU_OBJ) -lgcc

$(FW_F407).elf: $(FW_F407_OBJ) linker/stm32f407vg.ld
	@echo "  LD      $@"
	$(Q)$(TARGET_CC) $(FW_LDFLAGS) -T linker/stm32f407vg.ld -Wl,-Map=$(FW_F407).map \
		-o $@ $(FW_F407_OBJ) -lgcc
	$(Q)$(TARGET_OBJCOPY) -O binary $@ $(FW_F407).bin
	$(Q)$(TARGET_OBJCOPY) -O ihex $@ $(FW_F407).hex
	$(Q)$(TARGET_OBJDUMP) -d -S $@ > $(FW_F407).lst
	$(Q)cat $(FW_F407_OBJ:.o=.su) > $(FW_F407).su

# The QEMU image with a stack overflow at its first boot (tests-host/tools/fw_crash.c).
FW_CRASH := $(TGTDIR)/omnicaster-qemu-crashtest.elf
$(FW_CRASH): $(FW_QEMU_OBJ) $(call tgt_obj,tests-host/tools/fw_crash.c) linker/stm32f407vg.ld
	@echo "  LD      $@"
	$(Q)$(TARGET_CC) $(FW_LDFLAGS) -T linker/stm32f407vg.ld -o $@ $(filter %.o,$^) -lgcc

# The F407 image with the same stack overflow, for the emulated F407 (check_emu.sh),
# and with one write to a register the chip does not have: the emulator must refuse it.
FW_F407_CRASH  := $(TGTDIR)/omnicaster-f407-crashtest.elf
FW_F407_BADREG := $(TGTDIR)/omnicaster-f407-badreg.elf
$(FW_F407_CRASH): $(FW_F407_OBJ) $(call tgt_obj,tests-host/tools/fw_crash.c) linker/stm32f407vg.ld
	@echo "  LD      $@"
	$(Q)$(TARGET_CC) $(FW_LDFLAGS) -T linker/stm32f407vg.ld -o $@ $(filter %.o,$^) -lgcc
$(FW_F407_BADREG): $(FW_F407_OBJ) $(call tgt_obj,tests-host/tools/fw_badreg.c) linker/stm32f407vg.ld
	@echo "  LD      $@"
	$(Q)$(TARGET_CC) $(FW_LDFLAGS) -T linker/stm32f407vg.ld -o $@ $(filter %.o,$^) -lgcc

# The same image with deliberately wrong code added: fwcheck must reject it.
FW_BAD := $(TGTDIR)/fwcheck-bad.elf
$(FW_BAD): $(FW_F407_OBJ) $(call tgt_obj,tests-host/tools/fw_bad.c) linker/stm32f407vg.ld
	@echo "  LD      $@"
	$(Q)$(TARGET_CC) $(TARGET_ARCH) -nostdlib -nostartfiles -Wl,--gc-sections \
		-T linker/stm32f407vg.ld -Wl,-u,fw_bad_value -Wl,-u,fw_bad_alloc \
		-Wl,--unresolved-symbols=ignore-all -o $@ $(filter %.o,$^) -lgcc

size: $(FW_F407).elf
	$(Q)sh tests-host/scripts/fw_size.sh $(TARGET_SIZE) $<

# openocd with the ST-Link of the board (docs/board.md gives the st-flash line too).
flash: $(FW_F407).elf
	openocd -f interface/stlink.cfg -f target/stm32f4x.cfg \
		-c "program $< verify reset exit"

# Fuzz targets (libFuzzer, clang): make fuzz runs each FUZZ_SECONDS; make test
# runs each briefly from its committed seed corpus (tests-host/fuzz/corpus/).
FUZZ_CC      := clang
FUZZDIR      := $(BUILD)/fuzz
FUZZ_CFLAGS  := $(WARNINGS) $(FPFLAGS) -g -O1 -fsanitize=fuzzer,address,undefined \
                -fno-sanitize-recover=undefined $(INCLUDES) $(HOST_DEFS)
FUZZ_TARGETS := frame app session log params csv
FUZZ_BINS    := $(addprefix $(FUZZDIR)/fuzz_,$(FUZZ_TARGETS))
FUZZ_SECONDS ?= 60
$(FUZZDIR)/fuzz_frame: tests-host/fuzz/fuzz_frame.c hal/protocol.c
$(FUZZDIR)/fuzz_app: tests-host/fuzz/fuzz_app.c hal/app.c tests-host/fake_hal.c $(LIB_SRC) \
	$(PROTO_SRC)
# The plant is the harness's physics, not code under test: optimised and not
# instrumented, so that an input of 3 s in closed loop runs in well under one.
FUZZ_PLANT_OBJ := $(patsubst %.c,$(FUZZDIR)/obj/%.o,$(ORACLE_SRC) tests-host/cli/oracle_bridge.c)
$(FUZZ_PLANT_OBJ): $(FUZZDIR)/obj/%.o: %.c
	@mkdir -p $(dir $@)
	$(Q)$(FUZZ_CC) $(WARNINGS) $(FPFLAGS) -O2 -g $(INCLUDES) $(HOST_DEFS) -MMD -MP -c -o $@ $<
$(FUZZDIR)/fuzz_session: tests-host/fuzz/fuzz_session.c tests-host/app_plant.c hal/app.c \
	tests-host/fake_hal.c $(LIB_SRC) $(PROTO_SRC) $(FUZZ_PLANT_OBJ)
$(FUZZDIR)/fuzz_log: tests-host/fuzz/fuzz_log.c tests-host/cli/replay.c tests-host/cli/oclog.c \
	tests-host/cli/hil.c tests-host/cli/cli.c tests-host/cli/params_file.c tests-host/cli/textio.c \
	$(LIB_SRC) $(PROTO_SRC)
$(FUZZDIR)/fuzz_params: tests-host/fuzz/fuzz_params.c tests-host/cli/params_file.c \
	tests-host/cli/textio.c $(LIB_SRC)
$(FUZZDIR)/fuzz_csv: tests-host/fuzz/fuzz_csv.c tests-host/cli/textio.c
$(FUZZ_BINS):
	@mkdir -p $(dir $@)
	@echo "  FUZZ    $@"
	$(Q)$(FUZZ_CC) $(FUZZ_CFLAGS) -MMD -MP -MF $@.d -o $@ $(filter %.c %.o,$^) -lm

fuzz: $(FUZZ_BINS)
	$(Q)sh tests-host/scripts/check_fuzz.sh $(FUZZ_SECONDS) $(FUZZDIR)

# Line coverage of hal/app.c and control/ by fuzz_session's corpus, replayed
# once (not fuzzed) by a build with clang's source coverage: make fuzz-cov
# [FUZZ_COV_CORPUS=dirs], by default the committed seeds.
FUZZ_COV_CORPUS ?= tests-host/fuzz/corpus/session
FUZZ_COV_BIN    := $(FUZZDIR)/cov/session
$(FUZZ_COV_BIN): tests-host/fuzz/fuzz_session.c tests-host/app_plant.c hal/app.c \
	tests-host/fake_hal.c $(LIB_SRC) $(PROTO_SRC) $(FUZZ_PLANT_OBJ)
	@mkdir -p $(dir $@)
	$(Q)$(FUZZ_CC) $(WARNINGS) $(FPFLAGS) -g -O1 -fsanitize=fuzzer -fprofile-instr-generate \
		-fcoverage-mapping $(INCLUDES) $(HOST_DEFS) -o $@ $(filter %.c %.o,$^) -lm
fuzz-cov: $(FUZZ_COV_BIN)
	$(Q)rm -f $(FUZZDIR)/cov/session.profraw
	$(Q)LLVM_PROFILE_FILE=$(FUZZDIR)/cov/session.profraw $< -runs=0 $(FUZZ_COV_CORPUS) \
		2>$(FUZZDIR)/cov/session.log || { tail -n 20 $(FUZZDIR)/cov/session.log; exit 1; }
	$(Q)grep '^fuzz_session:' $(FUZZDIR)/cov/session.log
	$(Q)llvm-profdata merge -o $(FUZZDIR)/cov/session.profdata $(FUZZDIR)/cov/session.profraw
	$(Q)llvm-cov report $< -instr-profile=$(FUZZDIR)/cov/session.profdata hal/app.c \
		$(wildcard control/*.c)

FORCE:

deps:
	$(Q)sh tests-host/scripts/deps.sh install

deps-check:
	$(Q)sh tests-host/scripts/deps.sh check || $(MAKE) --no-print-directory deps

# The test run: every test binary, the CLI checks, the cross-compiled
# library's symbol check and the format check, then one closing line.
test: deps-check
	$(Q)$(MAKE) --no-print-directory $(TEST_BINS) $(OMNICASTER_TEST) $(OMNICASTER) target-lib \
		firmware $(FW_BAD) $(FWCHECK) $(FW_CRASH) $(FW_F407_CRASH) $(FW_F407_BADREG) $(FUZZ_BINS)
	$(Q)sh tests-host/scripts/run_tests.sh $(TEST_BINS) \
		"script:sh tests-host/scripts/check_target_objects.sh $(TARGET_NM) $(TARGET_LIB_OBJ) $(LIB_UNITY_OBJ)" \
		"script:sh tests-host/scripts/check_cli.sh $(OMNICASTER_TEST)" \
		"script:sh tests-host/scripts/check_sim.sh $(OMNICASTER)" \
		"script:sh tests-host/scripts/check_paper.sh $(OMNICASTER) $(OMNICASTER_TEST)" \
		"script:sh tests-host/scripts/check_mujoco.sh $(OMNICASTER)" \
		"script:sh tests-host/scripts/check_firmware.sh $(FWCHECK) $(FW_F407).elf $(FW_BAD) $(TGTDIR)/obj" \
		"script:sh tests-host/scripts/check_pil.sh $(OMNICASTER) $(FW_QEMU).elf" \
		"script:sh tests-host/scripts/check_faults.sh $(OMNICASTER) $(FW_QEMU).elf" \
		"script:sh tests-host/scripts/check_emu.sh $(OMNICASTER) $(FW_F407).elf $(FW_F407_CRASH) $(FW_F407_BADREG)" \
		"script:sh tests-host/scripts/check_fuzz.sh 4 $(FUZZDIR)" \
		"script:sh tests-host/scripts/check_static.sh" \
		"script:sh tests-host/scripts/check_svd_table.sh" \
		"script:sh tests-host/scripts/check_format.sh"

bench: $(OMNICASTER)
	$(Q)$(OMNICASTER) bench

golden: $(OMNICASTER) $(FW_QEMU).elf
	$(Q)sh tests-host/scripts/golden.sh $(OMNICASTER) $(FW_QEMU).elf tests-host/logs

run: deps-check
	$(Q)$(MAKE) --no-print-directory $(OMNICASTER) $(FW_F407).elf
	$(Q)sh tests-host/scripts/demo.sh $(OMNICASTER) $(FW_F407).elf

FORMAT_SRC = $(shell git ls-files '*.c' '*.h' 2>/dev/null)
format:
	$(Q)clang-format -i $(FORMAT_SRC)

clean:
	rm -rf $(BUILD)

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
