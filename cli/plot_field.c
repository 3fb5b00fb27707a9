/* NAME-field.png: a top view of the floor with the robot's path, rendered off-screen by OSMesa
 * (OpenGL 1.x immediate mode, no display, no GPU) and written with libpng.
 *
 * Everything is drawn in picture pixels (origin top-left, y down) and rendered at SUPERSAMPLE
 * times the picture's size; averaging each SUPERSAMPLE x SUPERSAMPLE block is the anti-aliasing.
 * The same CSV gives the same bytes: nothing depends on the time, the locale or the display. */
#include <GL/osmesa.h>
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "plot.h"
#include "plot_font.h"
#include "plot_io.h"

#define SUPERSAMPLE 2 /* render at 2x, average 2x2 blocks; 3x doubles the time for no visible gain */
#define MAP_HEIGHT 1020            /* px; the legend panel takes the rest of the picture */
#define FRAME_MARGIN_PX 28.0       /* between the framed path (grown by the robot) and the edge */
#define MIN_SPAN 1.0               /* m: a robot that hardly moves still gets a 1 m view */
#define GRID_MIN_PX 50.0           /* the grid step is the first 1-2-5 value at least this wide */
#define SNAPSHOT_TARGET 10.0       /* about this many robot outlines along the run */
#define PATH_WIDTH_PX 4.0
#define ROBOT_MIN_RADIUS_PX 14.0   /* a small-scale robot is enlarged to stay recognisable */
#define DEFAULT_DISTANCE 0.20      /* m, MODEL.md default layout */
#define DEFAULT_RADIUS 0.05        /* m */
#define MSL_LINE_WIDTH 0.125       /* m */
#define MSL_CIRCLE_RADIUS 2.0      /* m */
#define MSL_GOAL_AREA_DEPTH 0.75   /* m */
#define MSL_GOAL_AREA_WIDTH 3.5    /* m */
#define MSL_PENALTY_DEPTH 2.25     /* m */
#define MSL_PENALTY_WIDTH 6.5      /* m */

#define OUTLINE_RGB 0x3a3a3au
#define MARKER_RGB 0x1b5e20u
#define TEXT_RGB 0x202020u

#define PI 3.14159265358979323846

/* OSMesa is opened when a field view is drawn, not linked: it pulls in LLVM
 * (50 MB, ~15 ms to load), which a run with --no-plots or a sweep should not
 * pay, and a machine without it must still run simulations and write CSVs.
 * These are the only OpenGL entry points the renderer uses. */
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

/* Filled once by load_osmesa(); the renderer runs in one thread. */
static gl_api gl;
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

#define BIND(field, name) ok = ok && bind(library, name, &gl.field, sizeof gl.field)

static int load_osmesa(char *err, size_t err_size)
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

#define OSMesaCreateContextExt gl.CreateContextExt
#define OSMesaMakeCurrent gl.MakeCurrent
#define OSMesaDestroyContext gl.DestroyContext
#define glBegin gl.Begin
#define glEnd gl.End
#define glVertex2d gl.Vertex2d
#define glEnable gl.Enable
#define glDisable gl.Disable
#define glMatrixMode gl.MatrixMode
#define glLoadIdentity gl.LoadIdentity
#define glViewport gl.Viewport
#define glScissor gl.Scissor
#define glOrtho gl.Ortho
#define glGetError gl.GetError
#define glFinish gl.Finish
#define glColor4ub gl.Color4ub
#define glClearColor gl.ClearColor
#define glClear gl.Clear
#define glBlendFunc gl.BlendFunc

/* What a picture is drawn from. */
typedef struct {
    const csv_table *table;
    const csv_layout *layout;
    const plot_geometry *geometry;
    plot_field_view view;
    double body_radius; /* m: the robot's outline */
    double slip_scale;  /* m/s: the top of the colour scale */
    const char *name;
} field_scene;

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
const char *__lsan_default_options(void);
const char *__lsan_default_options(void)
{
    return "print_suppressions=0";
}
#endif

/* --- numbers ------------------------------------------------------------------------------ */

/* The smallest of 1, 2, 5 times a power of ten that is >= value (value > 0). */
static double nice_ceil(double value)
{
    double power = pow(10.0, floor(log10(value)));
    static const double steps[] = {1.0, 2.0, 5.0, 10.0};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++)
        if (steps[i] * power >= value * (1.0 - 1e-9))
            return steps[i] * power;
    return 10.0 * power;
}

/* The largest of 1, 2, 5 times a power of ten that is <= value (value > 0). */
static double nice_floor(double value)
{
    double power = pow(10.0, floor(log10(value)));
    static const double steps[] = {5.0, 2.0, 1.0};
    for (size_t i = 0; i < sizeof steps / sizeof steps[0]; i++)
        if (steps[i] * power <= value * (1.0 + 1e-9))
            return steps[i] * power;
    return power;
}

/* A short decimal: "0.05", "2", "12.5", "3600". */
static void format_number(char *out, size_t size, double value)
{
    snprintf(out, size, "%.4g", fabs(value) < 1e-12 ? 0.0 : value);
}

/* Viridis, sampled at five points and interpolated linearly: dark blue (0) to yellow (1). */
static unsigned slip_colour(double fraction)
{
    static const unsigned stops[] = {0x440154u, 0x3b528bu, 0x21918cu, 0x5ec962u, 0xfde725u};
    const int last = (int)(sizeof stops / sizeof stops[0]) - 1;
    if (!(fraction > 0.0))
        return stops[0];
    if (fraction >= 1.0)
        return stops[last];
    double position = fraction * last;
    int index = (int)position;
    double weight = position - index;
    unsigned colour = 0;
    for (int shift = 16; shift >= 0; shift -= 8) {
        double a = (double)((stops[index] >> shift) & 0xffu);
        double b = (double)((stops[index + 1] >> shift) & 0xffu);
        colour |= (unsigned)lround(a + (b - a) * weight) << shift;
    }
    return colour;
}

/* --- framing ------------------------------------------------------------------------------ */

void plot_geometry_default(plot_geometry *geometry, int wheel_count)
{
    memset(geometry, 0, sizeof *geometry);
    if (wheel_count < 3)
        wheel_count = 3;
    if (wheel_count > PLOT_MAX_WHEELS)
        wheel_count = PLOT_MAX_WHEELS;
    geometry->wheel_count = wheel_count;
    for (int i = 0; i < wheel_count; i++) {
        double angle = 180.0 / wheel_count - i * 360.0 / wheel_count;
        geometry->angle_deg[i] = angle < 0.0 ? angle + 360.0 : angle;
        geometry->distance[i] = DEFAULT_DISTANCE;
        geometry->radius[i] = DEFAULT_RADIUS;
    }
}

static double body_radius_of(const plot_geometry *geometry)
{
    double radius = 0.0;
    for (int i = 0; i < geometry->wheel_count; i++)
        radius = fmax(radius, geometry->distance[i] + geometry->radius[i]);
    return radius;
}

void plot_field_frame(const csv_table *table, const csv_layout *layout,
                      const plot_geometry *geometry, plot_field_view *view)
{
    plot_geometry fallback;
    if (geometry == NULL) {
        plot_geometry_default(&fallback, layout->wheel_count);
        geometry = &fallback;
    }
    double x_min = HUGE_VAL, x_max = -HUGE_VAL, y_min = HUGE_VAL, y_max = -HUGE_VAL;
    for (size_t row = 0; row < table->row_count; row++) {
        double x = csv_value(table, row, layout->x), y = csv_value(table, row, layout->y);
        x_min = fmin(x_min, x);
        x_max = fmax(x_max, x);
        y_min = fmin(y_min, y);
        y_max = fmax(y_max, y);
    }
    memset(view, 0, sizeof *view);
    view->width = PLOT_FIELD_WIDTH;
    view->height = PLOT_FIELD_HEIGHT;
    view->map_left = 0;
    view->map_top = 0;
    view->map_width = PLOT_FIELD_WIDTH;
    view->map_height = MAP_HEIGHT;
    view->field_lines = x_min >= -PLOT_MSL_LENGTH / 2 && x_max <= PLOT_MSL_LENGTH / 2 &&
                        y_min >= -PLOT_MSL_WIDTH / 2 && y_max <= PLOT_MSL_WIDTH / 2;

    /* The path's box, at least MIN_SPAN wide, grown by the robot's outline on every side. */
    double robot = body_radius_of(geometry);
    double span_x = fmax(x_max - x_min, MIN_SPAN) + 2.0 * robot;
    double span_y = fmax(y_max - y_min, MIN_SPAN) + 2.0 * robot;
    view->scale = fmin((view->map_width - 2.0 * FRAME_MARGIN_PX) / span_x,
                       (view->map_height - 2.0 * FRAME_MARGIN_PX) / span_y);
    view->centre_x = 0.5 * (x_min + x_max);
    view->centre_y = 0.5 * (y_min + y_max);
    view->grid_step = nice_ceil(GRID_MIN_PX / view->scale);

    double duration = csv_value(table, table->row_count - 1, layout->t) - csv_value(table, 0, layout->t);
    view->snapshot_interval = duration > 0.0 ? nice_ceil(duration / SNAPSHOT_TARGET) : 1.0;
}

void plot_field_to_pixel(const plot_field_view *view, double x, double y, double *column,
                         double *row)
{
    *column = view->map_left + 0.5 * view->map_width + (x - view->centre_x) * view->scale;
    *row = view->map_top + 0.5 * view->map_height - (y - view->centre_y) * view->scale;
}

/* --- drawing primitives, in picture pixels --------------------------------------------------- */

/* Blending only for translucent colours: opaque fills are much faster without it. */
static void set_colour(unsigned rgb, double alpha)
{
    if (alpha < 1.0)
        glEnable(GL_BLEND);
    else
        glDisable(GL_BLEND);
    glColor4ub((GLubyte)((rgb >> 16) & 0xffu), (GLubyte)((rgb >> 8) & 0xffu), (GLubyte)(rgb & 0xffu),
               (GLubyte)lround(255.0 * alpha));
}

static void fill_rect(double left, double top, double right, double bottom)
{
    glBegin(GL_QUADS);
    glVertex2d(left, top);
    glVertex2d(right, top);
    glVertex2d(right, bottom);
    glVertex2d(left, bottom);
    glEnd();
}

/* Enough sides that a circle of this radius looks round at the render resolution. */
static int circle_sides(double radius)
{
    double sides = ceil(2.0 * PI * radius * SUPERSAMPLE / 6.0);
    return sides < 16.0 ? 16 : sides > 720.0 ? 720 : (int)sides;
}

static void fill_disc(double x, double y, double radius)
{
    int sides = circle_sides(radius);
    glBegin(GL_TRIANGLE_FAN);
    glVertex2d(x, y);
    for (int i = 0; i <= sides; i++) {
        double angle = 2.0 * PI * (i % sides) / sides;
        glVertex2d(x + radius * cos(angle), y + radius * sin(angle));
    }
    glEnd();
}

static void stroke_circle(double x, double y, double radius, double width)
{
    int sides = circle_sides(radius + width);
    double inner = fmax(radius - 0.5 * width, 0.0), outer = radius + 0.5 * width;
    glBegin(GL_QUAD_STRIP);
    for (int i = 0; i <= sides; i++) {
        double angle = 2.0 * PI * (i % sides) / sides;
        double c = cos(angle), s = sin(angle);
        glVertex2d(x + inner * c, y + inner * s);
        glVertex2d(x + outer * c, y + outer * s);
    }
    glEnd();
}

/* A straight stroke with square ends, width px wide. */
static void stroke_segment(double x0, double y0, double x1, double y1, double width)
{
    double dx = x1 - x0, dy = y1 - y0, length = hypot(dx, dy);
    if (!(length > 0.0))
        return;
    double nx = -dy / length * 0.5 * width, ny = dx / length * 0.5 * width;
    glBegin(GL_QUADS);
    glVertex2d(x0 + nx, y0 + ny);
    glVertex2d(x1 + nx, y1 + ny);
    glVertex2d(x1 - nx, y1 - ny);
    glVertex2d(x0 - nx, y0 - ny);
    glEnd();
}

/* A stroke through points (x, y pairs) with round joins and ends. */
static void stroke_polyline(const double *points, size_t count, double width, int closed)
{
    for (size_t i = 0; i + 1 < count; i++)
        stroke_segment(points[2 * i], points[2 * i + 1], points[2 * i + 2], points[2 * i + 3], width);
    if (closed && count > 2)
        stroke_segment(points[2 * count - 2], points[2 * count - 1], points[0], points[1], width);
    for (size_t i = 0; i < count; i++)
        fill_disc(points[2 * i], points[2 * i + 1], 0.5 * width);
}

static void fill_convex(const double *points, size_t count)
{
    glBegin(GL_POLYGON);
    for (size_t i = 0; i < count; i++)
        glVertex2d(points[2 * i], points[2 * i + 1]);
    glEnd();
}

/* Text with its baseline at y, starting at x; size = px per font pixel. */
static void draw_text(double x, double y, double size, const char *text)
{
    double top = y - (PLOT_FONT_ROWS - 1) * size;
    double left = x;
    for (; *text != '\0'; text++, left += PLOT_FONT_ADVANCE * size) {
        const unsigned char *glyph = plot_font_glyph(*text);
        for (int row = 0; row < PLOT_FONT_ROWS; row++) {
            /* One rectangle per run of set pixels in the row. */
            int column = 0;
            while (column < PLOT_FONT_COLUMNS) {
                unsigned bit = 1u << (PLOT_FONT_COLUMNS - 1 - column);
                if ((glyph[row] & bit) == 0) {
                    column++;
                    continue;
                }
                int start = column;
                while (column < PLOT_FONT_COLUMNS &&
                       (glyph[row] & (1u << (PLOT_FONT_COLUMNS - 1 - column))) != 0)
                    column++;
                fill_rect(left + start * size, top + row * size, left + column * size,
                          top + (row + 1) * size);
            }
        }
    }
}

/* The width of text as draw_text draws it, px. */
static double text_width(const char *text, double size)
{
    size_t length = strlen(text);
    return length == 0 ? 0.0 : (double)length * PLOT_FONT_ADVANCE * size - size;
}

/* --- the scene ---------------------------------------------------------------------------- */

/* The robot with its centre at picture point (x, y), px_per_m px per metre, heading in rad
 * (CCW on the floor, whose y axis points up the picture), wheel i filled with wheel_rgb[i]. */
static void draw_robot(const plot_geometry *geometry, double body_radius, double x, double y,
                       double heading, double px_per_m, const unsigned *wheel_rgb)
{
    double c = cos(heading), s = sin(heading);
    /* Robot frame (u forward, v left), m, to picture px. */
#define ROBOT_X(u, v) (x + px_per_m * (c * (u) - s * (v)))
#define ROBOT_Y(u, v) (y - px_per_m * (s * (u) + c * (v)))
    double radius_px = body_radius * px_per_m;
    set_colour(0xffffffu, 0.7);
    fill_disc(x, y, radius_px);
    set_colour(OUTLINE_RGB, 1.0);
    stroke_circle(x, y, radius_px, 1.5);

    double r = body_radius;
    double pointer[6] = {
        ROBOT_X(0.78 * r, 0.0),         ROBOT_Y(0.78 * r, 0.0),
        ROBOT_X(0.12 * r, 0.26 * r),    ROBOT_Y(0.12 * r, 0.26 * r),
        ROBOT_X(0.12 * r, -0.26 * r),   ROBOT_Y(0.12 * r, -0.26 * r),
    };
    set_colour(OUTLINE_RGB, 0.8);
    fill_convex(pointer, 3);

    for (int i = 0; i < geometry->wheel_count; i++) {
        double angle = geometry->angle_deg[i] * PI / 180.0;
        double er_u = cos(angle), er_v = sin(angle), et_u = -sin(angle), et_v = cos(angle);
        double centre_u = geometry->distance[i] * er_u, centre_v = geometry->distance[i] * er_v;
        double half_length = geometry->radius[i], half_width = 0.3 * geometry->radius[i];
        double corner[8];
        static const int signs[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
        for (int k = 0; k < 4; k++) {
            double u = centre_u + signs[k][0] * half_length * et_u + signs[k][1] * half_width * er_u;
            double v = centre_v + signs[k][0] * half_length * et_v + signs[k][1] * half_width * er_v;
            corner[2 * k] = ROBOT_X(u, v);
            corner[2 * k + 1] = ROBOT_Y(u, v);
        }
        set_colour(wheel_rgb[i], 1.0);
        fill_convex(corner, 4);
        set_colour(OUTLINE_RGB, 1.0);
        stroke_polyline(corner, 4, 1.0, 1);
    }
#undef ROBOT_X
#undef ROBOT_Y
}

static void world_to_px(const field_scene *scene, double x, double y, double *px, double *py)
{
    plot_field_to_pixel(&scene->view, x, y, px, py);
}

static void draw_grid(const field_scene *scene)
{
    const plot_field_view *view = &scene->view;
    double half_w = 0.5 * view->map_width / view->scale, half_h = 0.5 * view->map_height / view->scale;
    double step = view->grid_step;
    double top = view->map_top, bottom = view->map_top + view->map_height;
    double left = view->map_left, right = view->map_left + view->map_width;
    for (double k = ceil((view->centre_x - half_w) / step); k * step <= view->centre_x + half_w; k += 1.0) {
        double px, py;
        world_to_px(scene, k * step, 0.0, &px, &py);
        set_colour(0x000000u, fabs(k) < 0.5 ? 0.32 : 0.13); /* the y axis darker */
        fill_rect(px - 0.5, top, px + 0.5, bottom);
    }
    for (double k = ceil((view->centre_y - half_h) / step); k * step <= view->centre_y + half_h; k += 1.0) {
        double px, py;
        world_to_px(scene, 0.0, k * step, &px, &py);
        set_colour(0x000000u, fabs(k) < 0.5 ? 0.32 : 0.13); /* the x axis darker */
        fill_rect(left, py - 0.5, right, py + 0.5);
    }
}

/* A polyline given in floor metres. */
static void stroke_world(const field_scene *scene, const double *points, size_t count, double width,
                         int closed)
{
    double px[16];
    for (size_t i = 0; i < count && i < 8; i++)
        world_to_px(scene, points[2 * i], points[2 * i + 1], &px[2 * i], &px[2 * i + 1]);
    stroke_polyline(px, count < 8 ? count : 8, width, closed);
}

/* The RoboCup mid-size field: carpet, outer boundary, centre line, circle and spot, goal and
 * penalty areas (docs/plots.md gives the dimensions). */
static void draw_field_lines(const field_scene *scene)
{
    const double half_l = PLOT_MSL_LENGTH / 2, half_w = PLOT_MSL_WIDTH / 2;
    double left, top, right, bottom;
    world_to_px(scene, -half_l, half_w, &left, &top);
    world_to_px(scene, half_l, -half_w, &right, &bottom);
    set_colour(PLOT_FIELD_CARPET_RGB, 1.0);
    fill_rect(left, top, right, bottom);
    draw_grid(scene);

    double width = fmax(MSL_LINE_WIDTH * scene->view.scale, 1.5);
    set_colour(PLOT_FIELD_LINE_RGB, 1.0);
    const double boundary[8] = {-half_l, -half_w, half_l, -half_w, half_l, half_w, -half_l, half_w};
    stroke_world(scene, boundary, 4, width, 1);
    const double centre_line[4] = {0.0, -half_w, 0.0, half_w};
    stroke_world(scene, centre_line, 2, width, 0);
    double cx, cy;
    world_to_px(scene, 0.0, 0.0, &cx, &cy);
    stroke_circle(cx, cy, MSL_CIRCLE_RADIUS * scene->view.scale, width);
    fill_disc(cx, cy, fmax(0.1 * scene->view.scale, 1.5 * width));
    for (int side = -1; side <= 1; side += 2) {
        const double depths[2] = {MSL_GOAL_AREA_DEPTH, MSL_PENALTY_DEPTH};
        const double widths[2] = {MSL_GOAL_AREA_WIDTH, MSL_PENALTY_WIDTH};
        for (int k = 0; k < 2; k++) {
            double goal_x = side * half_l, inner_x = side * (half_l - depths[k]), w = widths[k] / 2;
            const double area[8] = {goal_x, w, inner_x, w, inner_x, -w, goal_x, -w};
            stroke_world(scene, area, 4, width, 0);
        }
    }
}

/* A robot outline every snapshot_interval from the first row's time, and one at the last row. */
static void draw_snapshots(const field_scene *scene)
{
    const csv_table *table = scene->table;
    const csv_layout *layout = scene->layout;
    const plot_field_view *view = &scene->view;
    double px_per_m = fmax(view->scale, ROBOT_MIN_RADIUS_PX / scene->body_radius);
    double t0 = csv_value(table, 0, layout->t);
    double t_end = csv_value(table, table->row_count - 1, layout->t);
    double interval = view->snapshot_interval;
    size_t row = 0;
    double last_drawn = -HUGE_VAL;
    for (long k = 0;; k++) {
        double target = t0 + (double)k * interval;
        int final = target > t_end - 0.25 * interval;
        if (final)
            row = table->row_count - 1;
        else
            while (row + 1 < table->row_count && csv_value(table, row, layout->t) < target - 1e-9 * interval)
                row++;
        double t = csv_value(table, row, layout->t);
        if (t > last_drawn) {
            unsigned wheel_rgb[PLOT_MAX_WHEELS];
            for (int i = 0; i < layout->wheel_count; i++)
                wheel_rgb[i] = slip_colour(fabs(csv_value(table, row, layout->slip[i])) / scene->slip_scale);
            double x, y;
            world_to_px(scene, csv_value(table, row, layout->x), csv_value(table, row, layout->y), &x, &y);
            draw_robot(scene->geometry, scene->body_radius, x, y,
                       csv_value(table, row, layout->heading), px_per_m, wheel_rgb);
            last_drawn = t;
        }
        if (final)
            break;
    }
}

/* The path in picture px, leaving out points less than a pixel from the last one kept. */
static double *path_points(const field_scene *scene, size_t *count)
{
    const csv_table *table = scene->table;
    double *points = malloc(2 * table->row_count * sizeof *points);
    if (points == NULL)
        return NULL;
    size_t kept = 0;
    for (size_t row = 0; row < table->row_count; row++) {
        double x, y;
        world_to_px(scene, csv_value(table, row, scene->layout->x),
                    csv_value(table, row, scene->layout->y), &x, &y);
        int last = row + 1 == table->row_count;
        if (kept > 0 && !last && hypot(x - points[2 * kept - 2], y - points[2 * kept - 1]) < 1.0)
            continue;
        points[2 * kept] = x;
        points[2 * kept + 1] = y;
        kept++;
    }
    *count = kept;
    return points;
}

static void draw_start_marker(double x, double y)
{
    set_colour(MARKER_RGB, 1.0);
    stroke_circle(x, y, 9.0, 3.0);
}

static void draw_end_marker(double x, double y)
{
    set_colour(MARKER_RGB, 1.0);
    fill_rect(x - 7.0, y - 7.0, x + 7.0, y + 7.0);
}

static void draw_map(const field_scene *scene, const double *path, size_t path_count)
{
    const plot_field_view *view = &scene->view;
    glEnable(GL_SCISSOR_TEST);
    glScissor(view->map_left * SUPERSAMPLE, (view->height - view->map_top - view->map_height) * SUPERSAMPLE,
              view->map_width * SUPERSAMPLE, view->map_height * SUPERSAMPLE);
    glClearColor((float)((PLOT_FIELD_FLOOR_RGB >> 16) & 0xffu) / 255.0f,
                 (float)((PLOT_FIELD_FLOOR_RGB >> 8) & 0xffu) / 255.0f,
                 (float)(PLOT_FIELD_FLOOR_RGB & 0xffu) / 255.0f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    if (view->field_lines)
        draw_field_lines(scene);
    else
        draw_grid(scene);
    draw_snapshots(scene);
    draw_start_marker(path[0], path[1]);
    draw_end_marker(path[2 * path_count - 2], path[2 * path_count - 1]);
    /* The path last, so that nothing hides where the robot went. */
    set_colour(PLOT_FIELD_PATH_RGB, 1.0);
    stroke_polyline(path, path_count, PATH_WIDTH_PX, 0);
    glDisable(GL_SCISSOR_TEST);
}

/* --- the legend panel below the map ----------------------------------------------------------- */

static void draw_legend(const field_scene *scene)
{
    const plot_field_view *view = &scene->view;
    const csv_table *table = scene->table;
    const csv_layout *layout = scene->layout;
    double top = view->map_top + view->map_height;
    double bottom = view->height;
    char text[512], number[32], other[32];

    set_colour(PLOT_FIELD_PANEL_RGB, 1.0);
    fill_rect(0.0, top, view->width, bottom);
    set_colour(0x9a9a9au, 1.0);
    fill_rect(0.0, top, view->width, top + 1.0);

    /* Column 1: what and when. */
    double x = 24.0;
    set_colour(TEXT_RGB, 1.0);
    snprintf(text, sizeof text, "%.21s%s", scene->name, strlen(scene->name) > 21 ? ".." : "");
    draw_text(x, top + 42.0, 3.0, text);
    format_number(number, sizeof number, csv_value(table, 0, layout->t));
    format_number(other, sizeof other, csv_value(table, table->row_count - 1, layout->t));
    snprintf(text, sizeof text, "t = %s to %s s", number, other);
    draw_text(x, top + 76.0, 2.0, text);
    format_number(number, sizeof number, view->grid_step);
    snprintf(text, sizeof text, "grid: %s m squares", number);
    draw_text(x, top + 104.0, 2.0, text);
    draw_text(x, top + 132.0, 2.0, "floor frame: x right, y up");
    if (view->field_lines)
        draw_text(x, top + 160.0, 2.0, "RoboCup mid-size field lines");

    /* Column 2: the symbols. */
    x = 420.0;
    double row_y[4] = {top + 34.0, top + 70.0, top + 110.0, top + 148.0};
    set_colour(PLOT_FIELD_PATH_RGB, 1.0);
    stroke_segment(x, row_y[0], x + 44.0, row_y[0], PATH_WIDTH_PX);
    unsigned grey[PLOT_MAX_WHEELS];
    for (int i = 0; i < PLOT_MAX_WHEELS; i++)
        grey[i] = 0x8a8a8au;
    draw_robot(scene->geometry, scene->body_radius, x + 22.0, row_y[1], 0.0,
               15.0 / scene->body_radius, grey);
    draw_start_marker(x + 22.0, row_y[2]);
    draw_end_marker(x + 22.0, row_y[3]);
    set_colour(TEXT_RGB, 1.0);
    draw_text(x + 64.0, row_y[0] + 7.0, 2.0, "path of the robot's centre");
    format_number(number, sizeof number, view->snapshot_interval);
    snprintf(text, sizeof text, "robot every %s s, arrow: heading", number);
    draw_text(x + 64.0, row_y[1] + 7.0, 2.0, text);
    format_number(number, sizeof number, csv_value(table, 0, layout->t));
    snprintf(text, sizeof text, "start (t = %s s)", number);
    draw_text(x + 64.0, row_y[2] + 7.0, 2.0, text);
    format_number(number, sizeof number, csv_value(table, table->row_count - 1, layout->t));
    snprintf(text, sizeof text, "end (t = %s s)", number);
    draw_text(x + 64.0, row_y[3] + 7.0, 2.0, text);

    /* Column 3: the slip colour scale. */
    x = 900.0;
    double bar_width = 300.0, bar_top = top + 58.0, bar_bottom = top + 84.0;
    set_colour(TEXT_RGB, 1.0);
    draw_text(x, top + 40.0, 2.0, "wheel slip |s_i| [m/s]");
    const int steps = 150;
    for (int i = 0; i < steps; i++) {
        set_colour(slip_colour((i + 0.5) / steps), 1.0);
        fill_rect(x + bar_width * i / steps, bar_top, x + bar_width * (i + 1) / steps, bar_bottom);
    }
    set_colour(OUTLINE_RGB, 1.0);
    double frame[8] = {x, bar_top, x + bar_width, bar_top, x + bar_width, bar_bottom, x, bar_bottom};
    stroke_polyline(frame, 4, 1.0, 1);
    for (int i = 0; i <= 2; i++) {
        double tick_x = x + bar_width * i / 2.0;
        fill_rect(tick_x - 0.5, bar_bottom, tick_x + 0.5, bar_bottom + 6.0);
        format_number(number, sizeof number, scene->slip_scale * i / 2.0);
        draw_text(tick_x - 0.5 * text_width(number, 2.0), bar_bottom + 26.0, 2.0, number);
    }
    draw_text(x, top + 160.0, 2.0, "0 = rolling without slip");

    /* Column 4: the scale bar, a round length 64 to 160 px long. */
    x = 1262.0;
    double length = nice_floor(160.0 / view->scale);
    double length_px = length * view->scale;
    double bar_y = top + 92.0;
    set_colour(TEXT_RGB, 1.0);
    format_number(number, sizeof number, length);
    snprintf(text, sizeof text, "%s m", number);
    draw_text(x + 0.5 * length_px - 0.5 * text_width(text, 2.0), bar_y - 16.0, 2.0, text);
    fill_rect(x, bar_y, x + length_px, bar_y + 5.0);
    fill_rect(x, bar_y - 8.0, x + 2.0, bar_y + 13.0);
    fill_rect(x + length_px - 2.0, bar_y - 8.0, x + length_px, bar_y + 13.0);
    draw_text(x, top + 40.0, 2.0, "scale");

    /* Column 5: the wheel numbers, on a large robot heading right (+x). */
    double cx = 1520.0, cy = top + 96.0, px_per_m = 48.0 / scene->body_radius;
    draw_robot(scene->geometry, scene->body_radius, cx, cy, 0.0, px_per_m, grey);
    set_colour(TEXT_RGB, 1.0);
    draw_text(cx - 0.5 * text_width("wheels", 2.0), top + 26.0, 2.0, "wheels");
    for (int i = 0; i < scene->geometry->wheel_count; i++) {
        double angle = scene->geometry->angle_deg[i] * PI / 180.0;
        double reach = (scene->body_radius * px_per_m) + 13.0;
        snprintf(number, sizeof number, "%d", i + 1);
        double label_x = cx + reach * cos(angle), label_y = cy - reach * sin(angle);
        draw_text(label_x - 0.5 * text_width(number, 2.0), label_y + 7.0, 2.0, number);
    }
}

/* --- off-screen rendering and the PNG ---------------------------------------------------------- */

/* Renders the scene into rgb (width x height x 3, top row first). Returns PLOT_OK,
 * PLOT_UNAVAILABLE when OSMesa gives no context, or PLOT_ERROR. */
static int render(const field_scene *scene, unsigned char *rgb, char *err, size_t err_size)
{
    const int width = scene->view.width, height = scene->view.height;
    const int render_width = width * SUPERSAMPLE, render_height = height * SUPERSAMPLE;

    size_t path_count = 0;
    double *path = path_points(scene, &path_count);
    /* Zeroed, so that no pixel could ever carry leftover bytes into the picture. */
    unsigned char *buffer = calloc((size_t)render_width * (size_t)render_height, 4);
    if (path == NULL || buffer == NULL) {
        free(path);
        free(buffer);
        set_error(err, err_size, "out of memory for a %dx%d picture", render_width, render_height);
        return PLOT_ERROR;
    }
    OSMesaContext context = load_osmesa(err, err_size) ? OSMesaCreateContextExt(OSMESA_RGBA, 0, 0, 0, NULL) : NULL;
    if (context == NULL && !gl_loaded) {
        free(path);
        free(buffer);
        return PLOT_UNAVAILABLE;
    }
    if (context == NULL) {
        free(path);
        free(buffer);
        set_error(err, err_size, "OSMesa unavailable: no off-screen OpenGL context");
        return PLOT_UNAVAILABLE;
    }
    int result = PLOT_OK;
    if (!OSMesaMakeCurrent(context, buffer, GL_UNSIGNED_BYTE, render_width, render_height)) {
        set_error(err, err_size, "OSMesa cannot render a %dx%d picture", render_width, render_height);
        result = PLOT_ERROR;
        goto done;
    }
    glViewport(0, 0, render_width, render_height);
    glMatrixMode(GL_PROJECTION);
    glLoadIdentity();
    glOrtho(0.0, width, height, 0.0, -1.0, 1.0); /* picture px, y down */
    glMatrixMode(GL_MODELVIEW);
    glLoadIdentity();
    glDisable(GL_DEPTH_TEST);
    glDisable(GL_DITHER);
    glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);

    draw_map(scene, path, path_count);
    draw_legend(scene);
    glFinish();
    GLenum gl_error = glGetError();
    if (gl_error != GL_NO_ERROR) {
        set_error(err, err_size, "OpenGL error 0x%x while drawing", (unsigned)gl_error);
        result = PLOT_ERROR;
        goto done;
    }

    /* Average each block; OSMesa's rows run bottom-up, the PNG's top-down. */
    const unsigned samples = SUPERSAMPLE * SUPERSAMPLE;
    for (int row = 0; row < height; row++) {
        for (int column = 0; column < width; column++) {
            unsigned sum[3] = {0, 0, 0};
            for (int dy = 0; dy < SUPERSAMPLE; dy++) {
                size_t source_row = (size_t)(render_height - 1 - (row * SUPERSAMPLE + dy));
                const unsigned char *source =
                    buffer + (source_row * (size_t)render_width + (size_t)(column * SUPERSAMPLE)) * 4;
                for (int dx = 0; dx < SUPERSAMPLE; dx++, source += 4) {
                    sum[0] += source[0];
                    sum[1] += source[1];
                    sum[2] += source[2];
                }
            }
            unsigned char *target = rgb + ((size_t)row * (size_t)width + (size_t)column) * 3;
            for (int k = 0; k < 3; k++)
                target[k] = (unsigned char)((sum[k] + samples / 2) / samples);
        }
    }
done:
    OSMesaDestroyContext(context);
    free(buffer);
    free(path);
    return result;
}

typedef struct {
    char message[256];
} png_failure;

static void png_error_handler(png_structp png, png_const_charp message)
{
    png_failure *failure = png_get_error_ptr(png);
    snprintf(failure->message, sizeof failure->message, "%s", message);
    png_longjmp(png, 1);
}

static void png_warning_handler(png_structp png, png_const_charp message)
{
    (void)png;
    (void)message;
}

/* Writes an 8-bit RGB image; returns 0 or -1 with libpng's reason in failure. */
static int write_png(FILE *file, const unsigned char *rgb, int width, int height, png_failure *failure)
{
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, failure, png_error_handler,
                                              png_warning_handler);
    if (png == NULL) {
        snprintf(failure->message, sizeof failure->message, "out of memory");
        return -1;
    }
    png_infop info = png_create_info_struct(png);
    if (info == NULL) {
        png_destroy_write_struct(&png, NULL);
        snprintf(failure->message, sizeof failure->message, "out of memory");
        return -1;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return -1;
    }
    png_init_io(png, file);
    png_set_IHDR(png, info, (png_uint_32)width, (png_uint_32)height, 8, PNG_COLOR_TYPE_RGB,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int row = 0; row < height; row++)
        png_write_row(png, rgb + (size_t)row * (size_t)width * 3);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    return 0;
}

static int check_geometry(const plot_geometry *geometry, int wheel_count, char *err, size_t err_size)
{
    if (geometry->wheel_count != wheel_count) {
        set_error(err, err_size, "the robot's geometry has %d wheels, the CSV %d",
                       geometry->wheel_count, wheel_count);
        return -1;
    }
    for (int i = 0; i < wheel_count; i++)
        if (!(geometry->distance[i] > 0.0 && geometry->distance[i] < 100.0 &&
              geometry->radius[i] > 0.0 && geometry->radius[i] < 100.0 &&
              isfinite(geometry->angle_deg[i]))) {
            set_error(err, err_size, "wheel %d: distance and radius must be positive", i + 1);
            return -1;
        }
    return 0;
}

int plot_field(const char *csv_path, const char *out_dir, const char *name,
               const plot_geometry *geometry, char *err, size_t err_size)
{
    csv_table table;
    csv_layout layout;
    int result = plot_load_csv(csv_path, &table, &layout, err, err_size);
    if (result != 0)
        return result;

    plot_geometry fallback;
    if (geometry == NULL) {
        plot_geometry_default(&fallback, layout.wheel_count);
        geometry = &fallback;
    } else if (check_geometry(geometry, layout.wheel_count, err, err_size) != 0) {
        csv_free(&table);
        return PLOT_ERROR;
    }

    field_scene scene;
    memset(&scene, 0, sizeof scene);
    scene.table = &table;
    scene.layout = &layout;
    scene.geometry = geometry;
    scene.name = name;
    scene.body_radius = body_radius_of(geometry);
    plot_field_frame(&table, &layout, geometry, &scene.view);
    double peak_slip = 0.0;
    for (size_t row = 0; row < table.row_count; row++)
        for (int i = 0; i < layout.wheel_count; i++)
            peak_slip = fmax(peak_slip, fabs(csv_value(&table, row, layout.slip[i])));
    scene.slip_scale = nice_ceil(fmax(peak_slip, 0.01));

    char png_path[PLOT_PATH_MAX], file_name[PLOT_PATH_MAX], temp_path[PLOT_PATH_MAX];
    snprintf(file_name, sizeof file_name, "%s-field.png", name);
    size_t pixels = (size_t)scene.view.width * (size_t)scene.view.height;
    unsigned char *rgb = NULL;
    if (path_join(png_path, sizeof png_path, out_dir, file_name) != 0) {
        set_error(err, err_size, "%s: output path too long", out_dir);
        result = PLOT_ERROR;
    } else if ((rgb = malloc(pixels * 3)) == NULL) {
        set_error(err, err_size, "out of memory");
        result = PLOT_ERROR;
    } else {
        result = render(&scene, rgb, err, err_size);
    }
    csv_free(&table);
    if (result != PLOT_OK) {
        free(rgb);
        return result;
    }

    int fd = temp_create(png_path, temp_path, sizeof temp_path);
    FILE *file = fd < 0 ? NULL : fdopen(fd, "wb");
    if (file == NULL) {
        set_error(err, err_size, "%s: %s", png_path, strerror(errno));
        if (fd >= 0) {
            close(fd);
            unlink(temp_path);
        }
        free(rgb);
        return PLOT_ERROR;
    }
    png_failure failure = {""};
    int written = write_png(file, rgb, scene.view.width, scene.view.height, &failure);
    free(rgb);
    if (written != 0) {
        fclose(file);
        unlink(temp_path);
        set_error(err, err_size, "%s: %s", png_path, failure.message);
        return PLOT_ERROR;
    }
    if (ferror(file) | fclose(file)) {
        unlink(temp_path);
        set_error(err, err_size, "%s: write error", png_path);
        return PLOT_ERROR;
    }
    if (rename(temp_path, png_path) != 0) {
        set_error(err, err_size, "%s: %s", png_path, strerror(errno));
        unlink(temp_path);
        return PLOT_ERROR;
    }
    return PLOT_OK;
}
