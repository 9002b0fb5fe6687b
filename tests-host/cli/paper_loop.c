/*
 * The closed-loop comparison: sim_run for each wheel mass with the full and
 * the platform-only controller, several runs at once in child processes
 * (sim_run keeps its large state in statics, one run per process).
 */
#include <errno.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "paper.h"
#include "sim.h"

static void run_one(const struct params_set *base, enum trajectory_kind kind,
                    double wheels_total_kg, bool full, struct paper_loop_result *result)
{
    struct sim_options opt;
    sim_options_default(&opt);
    opt.trajectory = kind;
    opt.plant = *base;
    paper_sweep_robot(&base->robot, (double)base->robot.m_platform_kg, wheels_total_kg,
                      &opt.plant.robot);
    opt.controller = opt.plant;
    opt.controller_wheel_dynamics = full;
    struct sim_result res;
    memset(result, 0, sizeof(*result));
    if (sim_run(&opt, &res) != 0) {
        return;
    }
    result->rms_pos_mm = res.rms_pos_mm;
    result->max_pos_mm = res.max_pos_mm;
    result->ok = !res.plant_failed && !res.homing_failed;
}

/* Read exactly @p size bytes from @p fd. */
static bool read_all(int fd, void *buf, size_t size)
{
    unsigned char *p = buf;
    while (size > 0) {
        const ssize_t got = read(fd, p, size);
        if (got < 0 && errno == EINTR) {
            continue;
        }
        if (got <= 0) {
            return false;
        }
        p += got;
        size -= (size_t)got;
    }
    return true;
}

int paper_closed_loop(const struct params_set *base, enum trajectory_kind kind,
                      const double *wheels_total_kg, size_t n, int jobs,
                      struct paper_loop_result *result)
{
    const size_t runs = 2 * n;
    if (jobs <= 1) {
        for (size_t r = 0; r < runs; r++) {
            run_one(base, kind, wheels_total_kg[r / 2], r % 2 == 0, &result[r]);
        }
        return 0;
    }
    if (jobs > 64) {
        jobs = 64;
    }
    fflush(NULL); /* nothing buffered may be written twice */
    for (size_t first = 0; first < runs; first += (size_t)jobs) {
        pid_t pid[64];
        int fd[64];
        size_t batch = 0;
        for (size_t r = first; r < runs && batch < (size_t)jobs; r++, batch++) {
            int pipe_fd[2];
            if (pipe(pipe_fd) != 0) {
                return -1;
            }
            pid[batch] = fork();
            if (pid[batch] < 0) {
                return -1;
            }
            if (pid[batch] == 0) {
                close(pipe_fd[0]);
                struct paper_loop_result res;
                run_one(base, kind, wheels_total_kg[r / 2], r % 2 == 0, &res);
                const ssize_t put = write(pipe_fd[1], &res, sizeof(res));
                _exit(put == (ssize_t)sizeof(res) ? 0 : 1);
            }
            close(pipe_fd[1]);
            fd[batch] = pipe_fd[0];
        }
        int rc = 0;
        for (size_t b = 0; b < batch; b++) {
            if (!read_all(fd[b], &result[first + b], sizeof(result[0]))) {
                memset(&result[first + b], 0, sizeof(result[0]));
                rc = -1;
            }
            close(fd[b]);
            int status;
            while (waitpid(pid[b], &status, 0) < 0 && errno == EINTR) {
            }
        }
        if (rc != 0) {
            return rc;
        }
    }
    return 0;
}
