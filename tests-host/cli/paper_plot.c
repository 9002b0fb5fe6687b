#include "paper_plot.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include "cli.h"

void paper_text_add(struct paper_text *text, const char *fmt, ...)
{
    if (text->n >= sizeof(text->s) - 1) {
        text->truncated = 1;
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    const int len = vsnprintf(text->s + text->n, sizeof(text->s) - text->n, fmt, ap);
    va_end(ap);
    if (len < 0 || (size_t)len >= sizeof(text->s) - text->n) {
        text->truncated = 1;
        text->n = sizeof(text->s) - 1;
    } else {
        text->n += (size_t)len;
    }
}

static int path_of(char *buf, size_t size, const char *dir, const char *name)
{
    const int len = snprintf(buf, size, "%s/%s", dir, name);
    return len > 0 && (size_t)len < size ? 0 : -1;
}

FILE *paper_plot_open(const char *dir, const char *name)
{
    char path[4096];
    if (path_of(path, sizeof(path), dir, name) != 0) {
        cli_error("paper: path too long: '%.200s/%.64s'", dir, name);
        return NULL;
    }
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        cli_error("paper: cannot write '%.200s': %s", path, strerror(errno));
    }
    return f;
}

int paper_plot_close(FILE *f, const char *dir, const char *name)
{
    const int bad = ferror(f);
    if (fclose(f) != 0 || bad) {
        cli_error("paper: error writing '%.200s/%.64s'", dir, name);
        return -1;
    }
    return 0;
}

int paper_plot_render(const char *dir, const char *name, int width, int height,
                      const struct paper_text *body)
{
    if (body->truncated) {
        cli_error("paper: the gnuplot script for %.64s is too long", name);
        return -1;
    }
    char script[256], log[256];
    snprintf(script, sizeof(script), "%s.gp", name);
    snprintf(log, sizeof(log), "%s.gp.log", name);
    FILE *f = paper_plot_open(dir, script);
    if (f == NULL) {
        return -1;
    }
    fprintf(f,
            "# %s.png from %s.csv: run 'gnuplot %s.gp' in this folder.\n"
            "set terminal pngcairo size %d,%d noenhanced font \"sans,10\"\n"
            "set output \"%s.png\"\n"
            "set datafile separator comma\n"
            "set datafile columnheaders\n"
            "set grid\n"
            "set key box opaque\n",
            name, name, name, width, height, name);
    fputs(body->s, f);
    fputs("unset output\n", f);
    if (paper_plot_close(f, dir, script) != 0) {
        return -1;
    }
    fflush(NULL);
    const pid_t pid = fork();
    if (pid < 0) {
        cli_error("paper: cannot start gnuplot: %s", strerror(errno));
        return -1;
    }
    if (pid == 0) {
        if (chdir(dir) != 0) {
            _exit(126);
        }
        const int fd = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
            dup2(fd, STDERR_FILENO);
            dup2(fd, STDOUT_FILENO);
            close(fd);
        }
        execlp("gnuplot", "gnuplot", script, (char *)NULL);
        _exit(127);
    }
    int status = 0;
    while (waitpid(pid, &status, 0) < 0) {
        if (errno != EINTR) {
            cli_error("paper: lost gnuplot for %.64s: %s", name, strerror(errno));
            return -1;
        }
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        cli_error("paper: gnuplot failed on %.200s/%.64s (exit %d; see %.64s)", dir, script,
                  WIFEXITED(status) ? WEXITSTATUS(status) : -1, log);
        return -1;
    }
    /* Keep gnuplot's messages only when it had something to say. */
    char log_path[4096];
    struct stat st;
    if (path_of(log_path, sizeof(log_path), dir, log) == 0 && stat(log_path, &st) == 0 &&
        st.st_size == 0) {
        remove(log_path);
    }
    return 0;
}
