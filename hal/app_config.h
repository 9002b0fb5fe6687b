/*
 * The controller configuration the firmware runs with, and its hash: one
 * place, so that the host's log replay uses exactly the firmware's tables.
 */
#ifndef OMNICASTER_APP_CONFIG_H
#define OMNICASTER_APP_CONFIG_H

#include <stdbool.h>
#include <stdint.h>

#include "ctl.h"

/**
 * Fill @p config for the default robot and actuators (docs/params.md) with
 * the default gains; @p param_hash gets the FNV-1a hash of the robot and
 * actuator tables. @return false if they do not check. Context: init.
 */
bool app_config_default(struct ctl_config *config, uint32_t *param_hash);

#endif /* OMNICASTER_APP_CONFIG_H */
