#include "semihost.h"

#define SYS_OPEN  0x01u
#define SYS_WRITE 0x05u
#define SYS_READ  0x06u
#define SYS_EXIT  0x18u

static uint32_t call(uint32_t op, const void *args)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = args;
    __asm__ volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

int semihost_open(const char *path, uint32_t mode)
{
    size_t n = 0;
    while (path[n] != '\0') {
        n++;
    }
    const uint32_t args[3] = {(uint32_t)(uintptr_t)path, mode, (uint32_t)n};
    return (int)call(SYS_OPEN, args);
}

size_t semihost_read(int fd, void *buf, size_t len)
{
    const uint32_t args[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, (uint32_t)len};
    const uint32_t not_read = call(SYS_READ, args); /* the bytes it did not read */
    return not_read <= len ? len - not_read : 0u;
}

int semihost_write(int fd, const void *buf, size_t len)
{
    const uint32_t args[3] = {(uint32_t)fd, (uint32_t)(uintptr_t)buf, (uint32_t)len};
    return call(SYS_WRITE, args) == 0u;
}

void semihost_exit(uint32_t code)
{
    /* ADP_Stopped_ApplicationExit with a status (the 32-bit form takes a block). */
    const uint32_t args[2] = {0x20026u, code};
    (void)call(SYS_EXIT, args);
    for (;;) {
    }
}
