/*
 * ARM semihosting (the debugger's or QEMU's host services, "bkpt 0xAB"):
 * console and file I/O for the QEMU board. Never on the robot's board: there,
 * without a debugger, the breakpoint is a fault.
 */
#ifndef OMNICASTER_DRIVERS_SEMIHOST_H
#define OMNICASTER_DRIVERS_SEMIHOST_H

#include <stddef.h>
#include <stdint.h>

#define SEMIHOST_MODE_READ  0u /**< "r" */
#define SEMIHOST_MODE_WRITE 4u /**< "w" */

/** Open @p path (":tt" is the console); returns a handle, or -1. */
int semihost_open(const char *path, uint32_t mode);

/**
 * Read up to @p len bytes; blocks until at least one is there.
 * @return bytes read; 0 at the end of input.
 */
size_t semihost_read(int fd, void *buf, size_t len);

/** Write @p len bytes; @return true when all were written. */
int semihost_write(int fd, const void *buf, size_t len);

/** End the emulation with exit status @p code. */
__attribute__((noreturn)) void semihost_exit(uint32_t code);

#endif /* OMNICASTER_DRIVERS_SEMIHOST_H */
