/*
 * libFuzzer target: the parameter-file reader on arbitrary text.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "params_file.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0) {
        return 0;
    }
    FILE *f = fmemopen((void *)(uintptr_t)data, size, "r");
    if (f == NULL) {
        return 0;
    }
    struct params_set set;
    params_file_defaults(&set);
    char err[256];
    (void)params_file_read(f, "fuzz.params", &set, err, sizeof(err));
    fclose(f);
    return 0;
}
