/* SPDX-License-Identifier: MIT */
/* The DBC file of the omnisim CAN profile, generated from lib/can.c's message table. */
#ifndef OMNISIM_CLI_SERVE_CAN_DBC_H
#define OMNISIM_CLI_SERVE_CAN_DBC_H

#include <stdio.h>

/* Writes the DBC file of the profile for node (the shipped omnisim.dbc is node 1). */
void can_dbc_write(FILE *out, unsigned node);

#endif
