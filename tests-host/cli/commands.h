/*
 * The subcommands of omnicaster (commands.c): the dispatch table and each
 * command's usage text, written once.
 */
#ifndef OMNICASTER_COMMANDS_H
#define OMNICASTER_COMMANDS_H

#include <stddef.h>

struct command {
    const char *name;
    int (*run)(int argc, char **argv); /**< argv after the name; returns a cli_exit code */
    const char *summary;               /**< one line for `omnicaster help` */
    const char *usage;                 /**< the whole usage, for `omnicaster NAME --help` */
};

/** Every subcommand, in the order `omnicaster help` lists them. */
extern const struct command commands[];
extern const size_t commands_n;

/** The command called @p name, or NULL. */
const struct command *commands_find(const char *name);

#endif /* OMNICASTER_COMMANDS_H */
