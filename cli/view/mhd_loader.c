/* SPDX-License-Identifier: MIT */
/* libmicrohttpd, opened when --http is given (mhd_loader.h). */
#include "view/mhd_loader.h"

#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#include "util/message.h"

mhd_api view_mhd;
static int mhd_loaded;

/* A symbol into a function pointer (ISO C has no cast from void *). */
static int bind_symbol(void *library, const char *name, void *function_pointer, size_t size)
{
    void *symbol = dlsym(library, name);
    if (symbol == NULL)
        return 0;
    memcpy(function_pointer, &symbol, size);
    return 1;
}

#define BIND(field, name) ok = ok && bind_symbol(library, name, &view_mhd.field, sizeof view_mhd.field)

int mhd_load(char *err, size_t err_size)
{
    static const char *const names[] = {"libmicrohttpd.so.12", "libmicrohttpd.so"};
    if (mhd_loaded)
        return 1;
    void *library = NULL;
    const char *chosen = getenv("OMNISIM_MICROHTTPD");
    if (chosen != NULL && chosen[0] != '\0')
        library = dlopen(chosen, RTLD_NOW | RTLD_LOCAL);
    for (size_t k = 0; chosen == NULL && k < sizeof names / sizeof names[0] && library == NULL; k++)
        library = dlopen(names[k], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        set_error(err, err_size, "libmicrohttpd unavailable: %s (Debian package libmicrohttpd12)", dlerror());
        return 0;
    }
    int ok = 1;
    BIND(start_daemon, "MHD_start_daemon");
    BIND(stop_daemon, "MHD_stop_daemon");
    BIND(quiesce_daemon, "MHD_quiesce_daemon");
    BIND(create_response_from_buffer, "MHD_create_response_from_buffer");
    BIND(create_response_from_callback, "MHD_create_response_from_callback");
    BIND(add_response_header, "MHD_add_response_header");
    BIND(queue_response, "MHD_queue_response");
    BIND(destroy_response, "MHD_destroy_response");
    if (!ok) {
        set_error(err, err_size, "libmicrohttpd unavailable: its library lacks an entry point the view uses");
        dlclose(library);
        return 0;
    }
    mhd_loaded = 1; /* open for the life of the process: its threads run its code */
    return 1;
}
