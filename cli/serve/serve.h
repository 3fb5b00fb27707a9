/* SPDX-License-Identifier: MIT */
/* `omnisim serve`: the simulator as a live CAN node over TCP (socketcand) or SocketCAN. */
#ifndef OMNISIM_CLI_SERVE_H
#define OMNISIM_CLI_SERVE_H

/* argv[0] is "serve". Returns the process exit status (0 ok, 1 the simulation
 * failed, 2 bad usage or input). */
int cmd_serve(int argc, char **argv);

#endif
