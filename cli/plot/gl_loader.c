/* SPDX-License-Identifier: MIT */
/* OSMesa, opened when a field view is drawn (gl_loader.h). */
#include "plot/gl_loader.h"

#include <dlfcn.h>
#include <stdlib.h>
#include <string.h>

#include "util/message.h"

gl_api plot_gl;
static int gl_loaded;

/* Looks a symbol up into a function pointer (ISO C has no cast from void *). */
static int bind(void *library, const char *name, void *function_pointer, size_t size)
{
    void *symbol = dlsym(library, name);
    if (symbol == NULL)
        return 0;
    memcpy(function_pointer, &symbol, size);
    return 1;
}

#define BIND(field, name) ok = ok && bind(library, name, &plot_gl.field, sizeof plot_gl.field)

int gl_load(char *err, size_t err_size)
{
    static const char *const names[] = {"libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"};
    if (gl_loaded)
        return 1;
    void *library = NULL;
    const char *chosen = getenv("OMNISIM_OSMESA"); /* another build of it, or a test's missing one */
    if (chosen != NULL && chosen[0] != '\0')
        library = dlopen(chosen, RTLD_NOW | RTLD_LOCAL);
    for (size_t k = 0; chosen == NULL && k < sizeof names / sizeof names[0] && library == NULL; k++)
        library = dlopen(names[k], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        set_error(err, err_size, "OSMesa unavailable: %s (Debian package libosmesa6)", dlerror());
        return 0;
    }
    int ok = 1;
    BIND(CreateContextExt, "OSMesaCreateContextExt");
    BIND(MakeCurrent, "OSMesaMakeCurrent");
    BIND(DestroyContext, "OSMesaDestroyContext");
    BIND(Begin, "glBegin");
    BIND(End, "glEnd");
    BIND(Vertex2d, "glVertex2d");
    BIND(Enable, "glEnable");
    BIND(Disable, "glDisable");
    BIND(MatrixMode, "glMatrixMode");
    BIND(LoadIdentity, "glLoadIdentity");
    BIND(Viewport, "glViewport");
    BIND(Scissor, "glScissor");
    BIND(Ortho, "glOrtho");
    BIND(GetError, "glGetError");
    BIND(Finish, "glFinish");
    BIND(Color4ub, "glColor4ub");
    BIND(ClearColor, "glClearColor");
    BIND(Clear, "glClear");
    BIND(BlendFunc, "glBlendFunc");
    if (!ok) {
        set_error(err, err_size, "OSMesa unavailable: its library lacks an OpenGL 1.x entry point");
        dlclose(library);
        return 0;
    }
    gl_loaded = 1; /* stays open for the life of the process, as OSMesa expects */
    return 1;
}

/* OSMesa keeps its framebuffer records for the life of the process, by design; under
 * LeakSanitizer (make test-sanitize) they would fail every run that draws a field view. */
#if defined(__SANITIZE_ADDRESS__)
#define PLOT_SUPPRESS_OSMESA_LEAKS 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PLOT_SUPPRESS_OSMESA_LEAKS 1
#endif
#endif
#if defined(PLOT_SUPPRESS_OSMESA_LEAKS)
const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void)
{
    return "leak:libOSMesa.so\n";
}
/* intercept_tls_get_addr=0: LeakSanitizer guesses the layout of glibc's dynamic TLS blocks (those
 * of the libraries OSMesa opens) from their address, and a block that happens to sit 16 bytes
 * into a page is taken for the wrong layout: a bogus range, and its tracer dies of signal 11 at
 * exit (google/sanitizers issue 1322). With FreeType's allocations before OSMesa's, one field
 * view of the plot suite did so on every run under LP_NUM_THREADS=0. */
const char *__lsan_default_options(void);
const char *__lsan_default_options(void)
{
    return "print_suppressions=0:intercept_tls_get_addr=0";
}
#endif
