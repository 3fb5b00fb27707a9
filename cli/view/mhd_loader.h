/* SPDX-License-Identifier: MIT */
/* libmicrohttpd for the live view, by dlopen rather than by linking it: it pulls in GnuTLS and a
 * dozen libraries more, whose start-up code every other command (run, fit, each sweep worker)
 * would pay for, and a machine without it must still run everything but --http. After this
 * header the MHD names http.c calls go through the loaded table. */
#ifndef OMNISIM_CLI_VIEW_MHD_LOADER_H
#define OMNISIM_CLI_VIEW_MHD_LOADER_H

#include <stddef.h>
#include <sys/types.h>

#include <microhttpd.h>

/* The entry points the view uses. */
typedef struct {
    struct MHD_Daemon *(*start_daemon)(unsigned int, uint16_t, MHD_AcceptPolicyCallback, void *,
                                       MHD_AccessHandlerCallback, void *, ...);
    void (*stop_daemon)(struct MHD_Daemon *);
    MHD_socket (*quiesce_daemon)(struct MHD_Daemon *);
    struct MHD_Response *(*create_response_from_buffer)(size_t, void *, enum MHD_ResponseMemoryMode);
    struct MHD_Response *(*create_response_from_callback)(uint64_t, size_t, MHD_ContentReaderCallback, void *,
                                                          MHD_ContentReaderFreeCallback);
    enum MHD_Result (*add_response_header)(struct MHD_Response *, const char *, const char *);
    enum MHD_Result (*queue_response)(struct MHD_Connection *, unsigned int, struct MHD_Response *);
    void (*destroy_response)(struct MHD_Response *);
} mhd_api;

/* Filled once by mhd_load(), before any server thread starts. */
extern mhd_api view_mhd;

/* Opens libmicrohttpd (OMNISIM_MICROHTTPD names another build of it, or a missing one for a test)
 * and binds every entry point, once per process. Returns 1, or 0 with the reason in err. */
int mhd_load(char *err, size_t err_size);

#define MHD_start_daemon view_mhd.start_daemon
#define MHD_stop_daemon view_mhd.stop_daemon
#define MHD_quiesce_daemon view_mhd.quiesce_daemon
#define MHD_create_response_from_buffer view_mhd.create_response_from_buffer
#define MHD_create_response_from_callback view_mhd.create_response_from_callback
#define MHD_add_response_header view_mhd.add_response_header
#define MHD_queue_response view_mhd.queue_response
#define MHD_destroy_response view_mhd.destroy_response

#endif
