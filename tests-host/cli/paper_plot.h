/*
 * Figure files for `omnicaster paper`: CSV data, a gnuplot script per figure
 * and the PNG that gnuplot (an external process) renders from them.
 */
#ifndef OMNICASTER_PAPER_PLOT_H
#define OMNICASTER_PAPER_PLOT_H

#include <stddef.h>
#include <stdio.h>

/** A text buffer that grows by appending; it truncates (and says so) instead of overflowing. */
struct paper_text {
    char s[32768];
    size_t n;
    int truncated;
};

/** Append formatted text to @p text. */
void paper_text_add(struct paper_text *text, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/**
 * Open DIR/NAME for writing. @return the stream, or NULL after printing a
 * one-line error naming the file.
 */
FILE *paper_plot_open(const char *dir, const char *name);

/** Close a stream from paper_plot_open(); @return 0, or -1 after a one-line error. */
int paper_plot_close(FILE *f, const char *dir, const char *name);

/**
 * Write DIR/NAME.gp: a pngcairo preamble for NAME.png of @p width x
 * @p height pixels, CSV input with a header line, then @p body; run gnuplot
 * on it in DIR (its messages go to DIR/NAME.gp.log).
 * @return 0, or -1 after a one-line error.
 */
int paper_plot_render(const char *dir, const char *name, int width, int height,
                      const struct paper_text *body);

#endif /* OMNICASTER_PAPER_PLOT_H */
