/*
 * Deliberately wrong firmware code: linked into a copy of the image only to
 * show that fwcheck catches soft double and heap calls (check_firmware.sh).
 */
void *malloc(unsigned int size);
double fw_bad_value(double x);
void *fw_bad_alloc(void);

double fw_bad_value(double x)
{
    return x / 3.0 + 1.0;
}

void *fw_bad_alloc(void)
{
    return malloc(8u);
}
