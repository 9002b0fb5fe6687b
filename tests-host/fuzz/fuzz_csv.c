/*
 * libFuzzer target: the CSV reader of the command line (textio: lines,
 * fields, numbers), as omnicaster dynamics uses it.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "textio.h"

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
    char buf[TEXTIO_LINE_MAX];
    long line_no = 0;
    for (int lines = 0; lines < 10000; lines++) {
        const enum textio_status st = textio_read_line(f, buf, &line_no);
        if (st == TEXTIO_EOF || st == TEXTIO_ERROR) {
            break;
        }
        if (st != TEXTIO_LINE) {
            continue; /* an overlong line or a NUL: reported and skipped */
        }
        char *fields[16];
        const size_t n = textio_split(buf, ',', fields, 16);
        for (size_t k = 0; k < n && k < 16; k++) {
            float v;
            double d;
            (void)textio_parse_float(fields[k], &v);
            (void)textio_parse_double(textio_trim(fields[k]), &d);
        }
    }
    fclose(f);
    return 0;
}
