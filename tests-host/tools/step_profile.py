#!/usr/bin/env python3
"""Where the control step's instructions go, per function and per source line.

Reads the execution trace of QEMU run with -singlestep -d exec,nochain (one
line per guest instruction, written by tests-host/scripts/profile_step.sh),
cuts it into control steps (from the entry of app_control_tick to the first
instruction back in the code the interrupt preempted) and counts every
instruction of every step by its function (the ELF's symbol table) and its
source line (arm-none-eabi-addr2line). The first two steps are left out.

Usage: step_profile.py ELF TRACE [--lines N]
A developer's tool (docs/step-cost.md), not part of make test.
"""
import bisect
import collections
import re
import subprocess
import sys

ISR_WRAPPERS = {"tim7_isr", "app_instance", "default_handler"}


def symbols(elf):
    out = subprocess.run(["arm-none-eabi-nm", "-n", "-S", elf], capture_output=True, text=True,
                         check=True).stdout
    syms = []
    for line in out.splitlines():
        p = line.split()
        if len(p) == 4 and p[2] in "tTwW":
            syms.append((int(p[0], 16) & ~1, p[3]))
    return syms


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: step_profile.py ELF TRACE [--lines N]")
    elf, trace = sys.argv[1], sys.argv[2]
    nlines = int(sys.argv[sys.argv.index("--lines") + 1]) if "--lines" in sys.argv else 40
    syms = symbols(elf)
    starts = [s[0] for s in syms]

    def fn(pc):
        k = bisect.bisect_right(starts, pc) - 1
        return syms[k][1] if k >= 0 else "?"

    entry = [s[0] for s in syms if s[1] == "app_control_tick"]
    if not entry:
        sys.exit(f"{elf}: no app_control_tick")
    pat = re.compile(r"\[[0-9a-f]+/([0-9a-f]+)/")
    pcs = []
    with open(trace, encoding="ascii", errors="replace") as f:
        for line in f:
            m = pat.search(line)
            if m:
                pcs.append(int(m.group(1), 16))
    windows = []
    i = 0
    while i < len(pcs):
        if pcs[i] == entry[0]:
            k = i - 1
            while k > 0 and fn(pcs[k]) in ISR_WRAPPERS:
                k -= 1
            outer = fn(pcs[k])
            j = i
            while j < len(pcs) and fn(pcs[j]) != outer:
                j += 1
            windows.append((i, j))
            i = j
        i += 1
    windows = windows[2:]
    if not windows:
        sys.exit(f"{trace}: fewer than three control steps")
    n = len(windows)
    count = collections.Counter()
    per_step = []
    for a, b in windows:
        count.update(pcs[a:b])
        per_step.append(b - a)
    print(f"steps={n} insns_per_step mean={sum(per_step) / n:.1f} max={max(per_step)} "
          "(from the tick's entry to the return into the preempted code)")
    byfn = collections.Counter()
    for pc, c in count.items():
        byfn[fn(pc)] += c
    print("--- by function")
    for name, c in byfn.most_common():
        print(f"{c / n:8.1f} {name}")
    addrs = sorted(count)
    # Instruction classes, from the disassembly of the executed addresses.
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf],
                         capture_output=True, text=True, check=True).stdout
    mnemonic = {}
    for line in dis.splitlines():
        m = re.match(r"\s+([0-9a-f]+):\s+(\S+)", line)
        if m:
            mnemonic[int(m.group(1), 16)] = m.group(2)
    classes = collections.Counter()
    for pc, c in count.items():
        op = mnemonic.get(pc, "?")
        if re.match(r"v(add|sub|mul|nmul|div|neg|sqrt|abs)", op):
            classes["float arithmetic"] += c
        elif re.match(r"vcmpe?", op):
            classes["float compares"] += c
        elif re.match(r"v(ldr|str|ldm|stm|push|pop)", op):
            classes["float loads and stores"] += c
        else:
            classes["other (integer, branches, vmov, vmrs)"] += c
    print("--- by instruction class")
    for name, c in classes.most_common():
        print(f"{c / n:8.1f} {name}")
    out = subprocess.run(["arm-none-eabi-addr2line", "-e", elf] + [hex(a) for a in addrs],
                         capture_output=True, text=True, check=True).stdout.splitlines()
    byfile = collections.Counter()
    byline = collections.Counter()
    for a, loc in zip(addrs, out):
        loc = loc.split(" ")[0]
        byline[loc.split("/")[-1]] += count[a]
        byfile[loc.split("/")[-1].split(":")[0]] += count[a]
    print("--- by source file (inlined code counts where it was written)")
    for name, c in byfile.most_common():
        print(f"{c / n:8.1f} {name}")
    print(f"--- by source line (top {nlines})")
    for name, c in byline.most_common(nlines):
        print(f"{c / n:8.1f} {name}")


if __name__ == "__main__":
    main()
