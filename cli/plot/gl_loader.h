/* SPDX-License-Identifier: MIT */
/* OpenGL for the field view, by dlopen of OSMesa rather than by linking it: it pulls in LLVM
 * (50 MB, ~15 ms to load), which a run with --no-plots or a sweep should not pay, and a machine
 * without it must still run simulations and write CSVs. After this header the OpenGL and OSMesa
 * names the renderer uses call through the loaded table, plot_gl. */
#ifndef OMNISIM_CLI_PLOT_GL_LOADER_H
#define OMNISIM_CLI_PLOT_GL_LOADER_H

#include <stddef.h>

#include <GL/osmesa.h>

/* The only OpenGL entry points the renderer uses. */
typedef struct {
    OSMesaContext (*CreateContextExt)(GLenum, GLint, GLint, GLint, OSMesaContext);
    GLboolean (*MakeCurrent)(OSMesaContext, void *, GLenum, GLsizei, GLsizei);
    void (*DestroyContext)(OSMesaContext);
    void (*Begin)(GLenum);
    void (*End)(void);
    void (*Vertex2d)(GLdouble, GLdouble);
    void (*Enable)(GLenum);
    void (*Disable)(GLenum);
    void (*MatrixMode)(GLenum);
    void (*LoadIdentity)(void);
    void (*Viewport)(GLint, GLint, GLsizei, GLsizei);
    void (*Scissor)(GLint, GLint, GLsizei, GLsizei);
    void (*Ortho)(GLdouble, GLdouble, GLdouble, GLdouble, GLdouble, GLdouble);
    GLenum (*GetError)(void);
    void (*Finish)(void);
    void (*Color4ub)(GLubyte, GLubyte, GLubyte, GLubyte);
    void (*ClearColor)(GLclampf, GLclampf, GLclampf, GLclampf);
    void (*Clear)(GLbitfield);
    void (*BlendFunc)(GLenum, GLenum);
} gl_api;

/* Filled once by gl_load(); the renderer runs in one thread. */
extern gl_api plot_gl;

/* Opens OSMesa (OMNISIM_OSMESA names another build of it, or a missing one for a test) and
 * binds every entry point, once per process. Returns 1, or 0 with "OSMesa unavailable: ..."
 * in err. */
int gl_load(char *err, size_t err_size);

#define OSMesaCreateContextExt plot_gl.CreateContextExt
#define OSMesaMakeCurrent plot_gl.MakeCurrent
#define OSMesaDestroyContext plot_gl.DestroyContext
#define glBegin plot_gl.Begin
#define glEnd plot_gl.End
#define glVertex2d plot_gl.Vertex2d
#define glEnable plot_gl.Enable
#define glDisable plot_gl.Disable
#define glMatrixMode plot_gl.MatrixMode
#define glLoadIdentity plot_gl.LoadIdentity
#define glViewport plot_gl.Viewport
#define glScissor plot_gl.Scissor
#define glOrtho plot_gl.Ortho
#define glGetError plot_gl.GetError
#define glFinish plot_gl.Finish
#define glColor4ub plot_gl.Color4ub
#define glClearColor plot_gl.ClearColor
#define glClear plot_gl.Clear
#define glBlendFunc plot_gl.BlendFunc

#endif
