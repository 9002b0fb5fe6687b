/*
 * libFuzzer target: the firmware's command handler (hal/app.c on the fake
 * board). The input is the byte stream the board receives, cut into chunks
 * by a control tick after every 0x00 delimiter, so frames, commands,
 * hardware-in-the-loop samples and garbage all reach the real code paths.
 */
#include <stddef.h>
#include <stdint.h>

#include "app.h"
#include "fake_hal.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fake_hal_reset();
    struct app *app = app_instance();
    if (!app_init(app, 1000, 0, 0, 0, NULL)) {
        __builtin_trap();
    }
    size_t start = 0;
    for (size_t i = 0; i < size; i++) {
        if (data[i] == 0u || i + 1 == size) {
            fake_hal_receive(&data[start], i + 1 - start);
            start = i + 1;
            app_poll(app);
            app_control_tick(app);
        }
    }
    app_poll(app);
    /* Invariants: every lock released; the motors only run without a motor-off fault. */
    if (fake_hal.lock_depth != 0 ||
        (fake_hal.drivers_enabled && (app->faults & APP_FAULTS_MOTOR_OFF) != 0u)) {
        __builtin_trap();
    }
    return 0;
}
