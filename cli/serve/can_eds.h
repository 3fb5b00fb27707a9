/* SPDX-License-Identifier: MIT */
/* The EDS file (CiA 306) of the CiA 402 drives, generated from lib/canopen.c's object table. */
#ifndef OMNISIM_CLI_SERVE_CAN_EDS_H
#define OMNISIM_CLI_SERVE_CAN_EDS_H

#include <stdio.h>

/* Writes the EDS file of one drive. Its COB-IDs are $NODEID-relative, so one
 * file describes every node (the shipped omnisim.eds, node 0); a node of 1..127
 * adds a [DeviceComissioning] section with that node id. */
void can_eds_write(FILE *out, unsigned node);

#endif
