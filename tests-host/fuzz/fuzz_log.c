/*
 * libFuzzer target: the .oclog reader and the replay on arbitrary files.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "replay.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0) {
        return 0;
    }
    FILE *f = fmemopen((void *)(uintptr_t)data, size, "rb");
    if (f == NULL) {
        return 0;
    }
    struct replay_result r;
    const int status = replay_stream(f, "fuzz.oclog", &r);
    fclose(f);
    if (status < -1 || status > 1 || r.mismatches > r.steps) {
        __builtin_trap();
    }
    return 0;
}
