/* SPDX-License-Identifier: MIT */
/* The plots: reading a CSV back, the Fig. 5 figure through gnuplot, the field view through
 * OSMesa, and `omnisim plot`. Each test writes a synthetic CSV of a robot driving a known
 * curve into its own temporary folder; nothing needs a display. */
#include <check.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "csv/csv_read.h"
#include "csv/csv_write.h"
#include "plot/plot.h"
#include "util/files.h"
#include "suites.h"
#include "test_util.h"

#define ARC_RADIUS 1.5 /* m, the curve of the synthetic runs on the field */
#define ARC_RATE 0.3   /* rad/s */

/* --- fixtures and helpers -------------------------------------------------------------------- */

static char temp_dir[256];
static char saved_path[4096]; /* PATH, which some tests empty or replace */

static void remove_tree(const char *path)
{
    DIR *dir = opendir(path);
    if (dir != NULL) {
        struct dirent *entry;
        while ((entry = readdir(dir)) != NULL) {
            if (strcmp(entry->d_name, ".") == 0 || strcmp(entry->d_name, "..") == 0)
                continue;
            char child[1024];
            snprintf(child, sizeof child, "%s/%s", path, entry->d_name);
            struct stat info;
            if (lstat(child, &info) == 0 && S_ISDIR(info.st_mode))
                remove_tree(child);
            else
                unlink(child);
        }
        closedir(dir);
    }
    rmdir(path);
}

static void setup(void)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(temp_dir, sizeof temp_dir, "%s/omnisim-plot-XXXXXX", tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    ck_assert_ptr_nonnull(mkdtemp(temp_dir));
    const char *path = getenv("PATH");
    snprintf(saved_path, sizeof saved_path, "%s", path != NULL ? path : "");
    /* Everything must work without a display. */
    unsetenv("DISPLAY");
    unsetenv("WAYLAND_DISPLAY");
}

static void teardown(void)
{
    setenv("PATH", saved_path, 1);
    remove_tree(temp_dir);
}

static void path_in(char *out, size_t size, const char *file)
{
    snprintf(out, size, "%s/%s", temp_dir, file);
}

typedef enum { ROUTE_ARC, ROUTE_LONG } route;

/* The pose at time t: ROUTE_ARC turns on a circle of ARC_RADIUS from the origin (it stays on
 * the RoboCup field); ROUTE_LONG drives 2 m/s along x, weaving, far beyond the field. */
static void route_pose(route kind, double t, double *x, double *y, double *heading)
{
    if (kind == ROUTE_ARC) {
        *x = ARC_RADIUS * sin(ARC_RATE * t);
        *y = ARC_RADIUS * (1.0 - cos(ARC_RATE * t));
        *heading = ARC_RATE * t;
    } else {
        *x = 2.0 * t;
        *y = 0.5 * sin(t);
        *heading = 0.1 * t;
    }
}

/* An omnisim CSV of rows samples dt apart. */
static void write_run_csv(const char *path, int wheels, size_t rows, double dt, route kind)
{
    FILE *file = fopen(path, "w");
    ck_assert_ptr_nonnull(file);
    fputs("t,x,y,heading,vx,vy,omega", file);
    for (int i = 1; i <= wheels; i++)
        fprintf(file, ",w%d,w%d_set,slip%d,force%d,normal%d,current%d,voltage%d", i, i, i, i, i, i, i);
    fputc('\n', file);
    for (size_t k = 0; k < rows; k++) {
        double t = (double)k * dt, x, y, heading;
        route_pose(kind, t, &x, &y, &heading);
        fprintf(file, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", t, x, y, heading, 1.0 - exp(-t),
                0.05 * sin(t), ARC_RATE);
        for (int i = 0; i < wheels; i++) {
            double slip = -0.4 * exp(-t) * (i + 1) / wheels;
            fprintf(file, ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", 40.0 * (1.0 - exp(-t)) + i, 40.0,
                    slip, -25.0 * slip, 55.0, 2.0 + slip, 12.0);
        }
        fputc('\n', file);
    }
    ck_assert_int_eq(fclose(file), 0);
}

static void write_text(const char *path, const char *text)
{
    FILE *file = fopen(path, "w");
    ck_assert_ptr_nonnull(file);
    fputs(text, file);
    ck_assert_int_eq(fclose(file), 0);
}

static int file_exists(const char *path)
{
    struct stat info;
    return stat(path, &info) == 0;
}

static size_t count_entries(const char *path)
{
    DIR *dir = opendir(path);
    ck_assert_ptr_nonnull(dir);
    size_t count = 0;
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL)
        if (strcmp(entry->d_name, ".") != 0 && strcmp(entry->d_name, "..") != 0)
            count++;
    closedir(dir);
    return count;
}

/* The whole file, NUL-terminated; *size its length. */
static char *file_bytes(const char *path, size_t *size)
{
    FILE *file = fopen(path, "rb");
    ck_assert_ptr_nonnull(file);
    ck_assert_int_eq(fseek(file, 0, SEEK_END), 0);
    long length = ftell(file);
    ck_assert_int_ge(length, 0);
    rewind(file);
    char *data = malloc((size_t)length + 1);
    ck_assert_ptr_nonnull(data);
    ck_assert_uint_eq(fread(data, 1, (size_t)length, file), (size_t)length);
    data[length] = '\0';
    fclose(file);
    *size = (size_t)length;
    return data;
}

/* A PNG read back with libpng as 8-bit RGB. */
typedef struct {
    unsigned width, height;
    unsigned char *rgb;
} picture;

static picture read_png(const char *path)
{
    png_image image;
    memset(&image, 0, sizeof image);
    image.version = PNG_IMAGE_VERSION;
    ck_assert_msg(png_image_begin_read_from_file(&image, path) != 0, "%s: %s", path, image.message);
    image.format = PNG_FORMAT_RGB;
    picture result = {image.width, image.height, malloc(PNG_IMAGE_SIZE(image))};
    ck_assert_ptr_nonnull(result.rgb);
    ck_assert_msg(png_image_finish_read(&image, NULL, result.rgb, 0, NULL) != 0, "%s: %s", path,
                  image.message);
    return result;
}

/* The colour 0xRRGGBB at a pixel; PIXEL_OUTSIDE off the picture. (No ck_assert here: in fork
 * mode each one is a message to the runner, too slow for every pixel.) */
#define PIXEL_OUTSIDE 0xff000000u
static unsigned pixel_at(const picture *p, long column, long row)
{
    if (column < 0 || row < 0 || (unsigned long)column >= p->width || (unsigned long)row >= p->height)
        return PIXEL_OUTSIDE;
    const unsigned char *px = p->rgb + ((size_t)row * p->width + (size_t)column) * 3;
    return (unsigned)px[0] << 16 | (unsigned)px[1] << 8 | (unsigned)px[2];
}

/* Runs argv[0] (found on PATH) in dir, silently; returns its exit status or -1. */
static int run_in(const char *dir, char *const argv[])
{
    pid_t child = fork();
    ck_assert_int_ge(child, 0);
    if (child == 0) {
        int null_fd = open("/dev/null", O_RDWR);
        dup2(null_fd, STDIN_FILENO);
        dup2(null_fd, STDOUT_FILENO);
        dup2(null_fd, STDERR_FILENO);
        if (chdir(dir) == 0)
            execvp(argv[0], argv);
        _exit(127);
    }
    int status = 0;
    ck_assert_int_eq(waitpid(child, &status, 0), child);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* Runs `omnisim ARGS...` (args NULL-terminated) in temp_dir when the runner is given the CLI
 * (OMNISIM_CLI) and checks that it exits 0 and writes temp_dir/png with the size bytes expected.
 * Returns 1, or 0 when there is no CLI to run. */
static int cli_draws_the_same(char *const *args, const char *png, const char *expected, size_t size)
{
    const char *cli = getenv("OMNISIM_CLI");
    if (cli == NULL || access(cli, X_OK) != 0)
        return 0;
    char *argv[16] = {strdup(cli)};
    for (size_t i = 0; args[i] != NULL && i + 2 < sizeof argv / sizeof argv[0]; i++)
        argv[i + 1] = args[i];
    ck_assert_int_eq(run_in(temp_dir, argv), 0);
    free(argv[0]);
    char path[1024];
    path_in(path, sizeof path, png);
    size_t got_size;
    char *got = file_bytes(path, &got_size);
    ck_assert_msg(got_size == size && memcmp(expected, got, size) == 0, "the CLI's render differs from this process's");
    free(got);
    return 1;
}

/* A stand-in "gnuplot" on PATH: a shell script that prints message and exits 1. */
static void install_fake_gnuplot(const char *message)
{
    char bin[1024], body[1024];
    snprintf(body, sizeof body, "echo '%s' >&2\nexit 1\n", message);
    install_fake_program(temp_dir, "gnuplot", body, bin, sizeof bin);
    ck_assert_int_eq(setenv("PATH", bin, 1), 0);
}

/* A stand-in "gnuplot" on PATH that writes the picture it is given (the first command on its
 * standard input, "outfile='NAME'", is a shell assignment too) as the bytes of printf format
 * png_bytes, then exits 0. */
static void install_gnuplot_writing(const char *png_bytes)
{
    char bin[1024], body[1024];
    snprintf(body, sizeof body,
             "read -r assignment\neval \"$assignment\"\nprintf '%s' > \"$outfile\"\nexit 0\n", png_bytes);
    install_fake_program(temp_dir, "gnuplot", body, bin, sizeof bin);
    ck_assert_int_eq(setenv("PATH", bin, 1), 0);
}

/* The PNG signature and a header chunk cut short, as a full disk leaves it; a whole PNG's
 * signature and IEND chunk. */
#define PNG_CUT_SHORT "\\211PNG\\r\\n\\032\\n\\000\\000\\000\\rIHDR\\000\\000"
#define PNG_ENDS "\\211PNG\\r\\n\\032\\n\\000\\000\\000\\000IEND\\256B`\\202"

/* Runs fn with stdout and stderr sent to /dev/null (the command prints notices). */
static int quietly(int (*fn)(int, char **), int argc, char **argv)
{
    fflush(stdout);
    fflush(stderr);
    int saved_out = dup(STDOUT_FILENO), saved_err = dup(STDERR_FILENO);
    int null_fd = open("/dev/null", O_WRONLY);
    dup2(null_fd, STDOUT_FILENO);
    dup2(null_fd, STDERR_FILENO);
    int result = fn(argc, argv);
    fflush(stdout);
    fflush(stderr);
    dup2(saved_out, STDOUT_FILENO);
    dup2(saved_err, STDERR_FILENO);
    close(null_fd);
    close(saved_out);
    close(saved_err);
    return result;
}

/* --- reading the CSV ------------------------------------------------------------------------- */

START_TEST(csv_reads_columns_and_rows)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 101, 0.01, ROUTE_ARC);
    csv_table table;
    ck_assert_msg(csv_read(csv, &table, err, sizeof err) == 0, "%s", err);
    ck_assert_uint_eq(table.column_count, 7 + 3 * 7);
    ck_assert_uint_eq(table.row_count, 101);
    ck_assert_int_eq(csv_column(&table, "t"), 0);
    ck_assert_int_eq(csv_column(&table, "voltage3"), 27);
    ck_assert_int_eq(csv_column(&table, "slip4"), -1);
    csv_layout layout;
    ck_assert_msg(csv_layout_find(&table, csv, &layout, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(layout.wheel_count, 3);
    double x, y, heading;
    route_pose(ROUTE_ARC, 1.0, &x, &y, &heading);
    ck_assert(fabs(csv_value(&table, 100, layout.t) - 1.0) < 1e-12);
    ck_assert(fabs(csv_value(&table, 100, layout.x) - x) < 1e-8);
    ck_assert(fabs(csv_value(&table, 100, layout.heading) - heading) < 1e-8);
    ck_assert_uint_eq(layout.slip[1], 7 + 7 + 2);
    csv_free(&table);
    ck_assert_uint_eq(table.row_count, 0);

    /* A spreadsheet's byte-order mark and CRLF line ends are fine. */
    write_text(csv, "\xef\xbb\xbft,x\r\n0,1.5\r\n");
    ck_assert_msg(csv_read(csv, &table, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(csv_column(&table, "t"), 0);
    ck_assert(fabs(csv_value(&table, 0, 1) - 1.5) < 1e-12);
    csv_free(&table);
}
END_TEST

/* The writer's header and rows and the reader's layout come from one table of columns. */
START_TEST(csv_writer_and_reader_agree)
{
    char err[1024] = "", csv_path[1200];
    csv_writer *writer = malloc(sizeof *writer);
    ck_assert_ptr_nonnull(writer);
    ck_assert_msg(csv_open(writer, temp_dir, "agree", 4, err, sizeof err) == 0, "%s", err);
    omni_outputs out;
    memset(&out, 0, sizeof out);
    out.pose[0] = omni_from_double(1.0);
    out.pose[2] = omni_from_double(0.5);
    out.vel[2] = omni_from_double(-2.0);
    for (int i = 0; i < 4; i++) {
        out.wheel[i] = omni_from_double(10.0 + i);
        out.wheel_set[i] = omni_from_double(20.0 + i);
        out.slip[i] = omni_from_double(0.25 * i);
        out.force[i] = omni_from_double(3.0 + i);
        out.normal[i] = omni_from_double(40.0 + i);
        out.current[i] = omni_from_double(1.5 + i);
        out.voltage[i] = omni_from_double(6.0 + i);
    }
    csv_row(writer, 0.0, &out);
    csv_row(writer, 0.25, &out);
    ck_assert_msg(csv_commit(writer, err, sizeof err) == 0, "%s", err);
    free(writer);

    path_in(csv_path, sizeof csv_path, "agree.csv");
    size_t size;
    char *text = file_bytes(csv_path, &size);
    const char *header = "t,x,y,heading,vx,vy,omega,w1,w1_set,slip1,force1,normal1,current1,voltage1,"
                         "w2,w2_set,slip2,force2,normal2,current2,voltage2,";
    ck_assert_msg(strncmp(text, header, strlen(header)) == 0, "%.120s", text);
    free(text);
    csv_table table;
    csv_layout layout;
    ck_assert_msg(csv_read(csv_path, &table, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(csv_layout_find(&table, csv_path, &layout, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(layout.wheel_count, 4);
    ck_assert_uint_eq(table.column_count, 7 + 7 * 4);
    ck_assert_uint_eq(table.row_count, 2);
    ck_assert(csv_value(&table, 1, layout.t) == 0.25);
    ck_assert(csv_value(&table, 1, layout.x) == 1.0);
    ck_assert(csv_value(&table, 1, layout.heading) == 0.5);
    ck_assert(csv_value(&table, 1, layout.omega) == -2.0);
    for (int i = 0; i < 4; i++) {
        ck_assert(csv_value(&table, 1, layout.w[i]) == 10.0 + i);
        ck_assert(csv_value(&table, 1, layout.w_set[i]) == 20.0 + i);
        ck_assert(csv_value(&table, 1, layout.slip[i]) == 0.25 * i);
        ck_assert(csv_value(&table, 1, layout.force[i]) == 3.0 + i);
        ck_assert(csv_value(&table, 1, layout.normal[i]) == 40.0 + i);
        ck_assert(csv_value(&table, 1, layout.current[i]) == 1.5 + i);
        ck_assert(csv_value(&table, 1, layout.voltage[i]) == 6.0 + i);
    }
    csv_free(&table);
    ck_assert_uint_eq(count_entries(temp_dir), 1); /* no temporary left */
}
END_TEST

START_TEST(csv_infers_wheel_count)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "four.csv");
    write_run_csv(csv, 4, 3, 0.5, ROUTE_LONG);
    csv_table table;
    csv_layout layout;
    ck_assert_msg(csv_read(csv, &table, err, sizeof err) == 0, "%s", err);
    ck_assert_msg(csv_layout_find(&table, csv, &layout, err, sizeof err) == 0, "%s", err);
    ck_assert_int_eq(layout.wheel_count, 4);
    ck_assert_uint_eq(layout.voltage[3], table.column_count - 1);
    csv_free(&table);
}
END_TEST

START_TEST(csv_errors_name_file_and_line)
{
    static const struct {
        const char *text;
        const char *message; /* after "FILE:" */
    } cases[] = {
        {"", "1: empty file"},
        {"t,x\n", "1: no data rows"},
        {"t,x\n0,1\n0.1\n", "3: 1 fields, the header has 2"},
        {"t,x\n0,1\n0.1,2,3\n", "3: more than the header's 2 fields"},
        {"t,x\n0,1\n\n0.1,zero\n", "4: column 'x': 'zero' is not a finite number"},
        {"t,x\n0,nan\n", "2: column 'x': 'nan' is not a finite number"},
        {"t,x\n0,1\n0.2,1\n0.1,1\n", "4: time goes backwards"},
        {"t,x,x\n0,1,2\n", "1: column 'x' appears twice"},
        {"t,,x\n0,1,2\n", "1: column 2 has an empty name"},
    };
    char csv[1024], err[1024], expected[2200];
    path_in(csv, sizeof csv, "bad.csv");
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_text(csv, cases[i].text);
        csv_table table;
        err[0] = '\0';
        ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), -1);
        snprintf(expected, sizeof expected, "%s:%s", csv, cases[i].message);
        ck_assert_msg(strncmp(err, expected, strlen(expected)) == 0, "case %zu: got '%s', want '%s'",
                      i, err, expected);
        ck_assert_ptr_null(table.values);
    }

    /* Readable as a CSV but not an omnisim one. */
    write_text(csv, "t,x,y,heading,vx,vy,omega,w1,w2\n0,0,0,0,0,0,0,0,0\n");
    csv_table table;
    csv_layout layout;
    ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), 0);
    ck_assert_int_eq(csv_layout_find(&table, csv, &layout, err, sizeof err), -1);
    snprintf(expected, sizeof expected, "%s:1: 2 wheel columns", csv);
    ck_assert_msg(strncmp(err, expected, strlen(expected)) == 0, "got '%s'", err);
    csv_free(&table);

    char missing[1024];
    path_in(missing, sizeof missing, "absent.csv");
    ck_assert_int_eq(csv_read(missing, &table, err, sizeof err), -1);
    ck_assert_msg(strstr(err, "absent.csv: ") != NULL, "got '%s'", err);
}
END_TEST

/* A header of 400 000 columns: the duplicate check sorts (comparing each name
 * with every earlier one took minutes here), and still names the first repeat. */
START_TEST(csv_wide_header_is_checked_at_once)
{
    const size_t columns = 400000;
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "wide.csv");
    for (int repeat = 0; repeat < 2; repeat++) {
        FILE *file = fopen(csv, "w");
        ck_assert_ptr_nonnull(file);
        for (size_t i = 0; i < columns; i++)
            fprintf(file, "%sc%zu", i ? "," : "", repeat && i == columns - 1 ? (size_t)17 : i);
        fputc('\n', file);
        for (size_t i = 0; i < columns; i++)
            fputs(i ? ",0" : "0", file);
        fputc('\n', file);
        ck_assert_int_eq(fclose(file), 0);
        csv_table table;
        if (!repeat) {
            ck_assert_msg(csv_read(csv, &table, err, sizeof err) == 0, "%s", err);
            ck_assert_uint_eq(table.column_count, columns);
            ck_assert_int_eq(csv_column(&table, "c399999"), 399999);
            csv_free(&table);
        } else {
            ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), -1);
            ck_assert_msg(strstr(err, ":1: column 'c17' appears twice") != NULL, "got '%s'", err);
        }
    }
    /* the first repeat in the header's order, whatever the names' order */
    write_text(csv, "b,a,t,a,b\n0,1,2,3,4\n");
    csv_table table;
    ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), -1);
    ck_assert_msg(strstr(err, ":1: column 'a' appears twice") != NULL, "got '%s'", err);
}
END_TEST

/* A NUL byte is an error with its line, not the end of the line. */
START_TEST(csv_nul_byte_names_the_line)
{
    static const char text[] = "t,x\n0,1\n0.1,2\0,5\n";
    char csv[1024], err[1024] = "", expected[1100];
    path_in(csv, sizeof csv, "nul.csv");
    FILE *file = fopen(csv, "wb");
    ck_assert_ptr_nonnull(file);
    fwrite(text, 1, sizeof text - 1, file);
    ck_assert_int_eq(fclose(file), 0);
    csv_table table;
    ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), -1);
    snprintf(expected, sizeof expected, "%s:3: NUL byte", csv);
    ck_assert_msg(strncmp(err, expected, strlen(expected)) == 0, "got '%s'", err);
    ck_assert_ptr_null(table.values);
    static const char header[] = "t\0,x\n0,1\n";
    file = fopen(csv, "wb");
    fwrite(header, 1, sizeof header - 1, file);
    ck_assert_int_eq(fclose(file), 0);
    ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), -1);
    snprintf(expected, sizeof expected, "%s:1: NUL byte", csv);
    ck_assert_msg(strncmp(err, expected, strlen(expected)) == 0, "got '%s'", err);
}
END_TEST

START_TEST(default_geometry_follows_the_model)
{
    plot_geometry geometry;
    plot_geometry_default(&geometry, 3);
    ck_assert_int_eq(geometry.wheel_count, 3);
    const double three[3] = {60.0, 300.0, 180.0};
    for (int i = 0; i < 3; i++) {
        ck_assert(fabs(geometry.angle_deg[i] - three[i]) < 1e-9);
        ck_assert(fabs(geometry.distance[i] - 0.20) < 1e-12);
        ck_assert(fabs(geometry.radius[i] - 0.05) < 1e-12);
    }
    plot_geometry_default(&geometry, 4);
    const double four[4] = {45.0, 315.0, 225.0, 135.0};
    for (int i = 0; i < 4; i++)
        ck_assert(fabs(geometry.angle_deg[i] - four[i]) < 1e-9);
    plot_geometry_default(&geometry, 6);
    ck_assert(fabs(geometry.angle_deg[4] - 150.0) < 1e-9);
    ck_assert(fabs(geometry.angle_deg[5] - 90.0) < 1e-9);
}
END_TEST

/* --- the figure (gnuplot) ----------------------------------------------------------------- */

START_TEST(figure_is_a_png_of_the_expected_size)
{
    char csv[1024], png[1024], gp[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    path_in(png, sizeof png, "run.png");
    path_in(gp, sizeof gp, "run.gp");
    write_run_csv(csv, 3, 2001, 0.005, ROUTE_ARC);
    ck_assert_msg(plot_figure_file(csv, temp_dir, "run", err, sizeof err) == PLOT_OK, "%s", err);
    picture figure = read_png(png);
    ck_assert_uint_eq(figure.width, PLOT_FIGURE_WIDTH);
    ck_assert_uint_eq(figure.height, PLOT_FIGURE_HEIGHT);
    free(figure.rgb);

    size_t size;
    char *script = file_bytes(gp, &size);
    ck_assert_msg(strstr(script, "datafile = 'run.csv'") != NULL, "the script reads run.csv by a relative path");
    ck_assert_ptr_nonnull(strstr(script, "pngcairo"));
    ck_assert_ptr_nonnull(strstr(script, "wheels = 3"));
    ck_assert_ptr_null(strstr(script, temp_dir)); /* nothing absolute */
    /* The CSV is read once, not once per curve: that was most of gnuplot's time. */
    size_t reads = 0;
    for (const char *p = script; (p = strstr(p, "datafile using")) != NULL; p++)
        reads++;
    ck_assert_uint_eq(reads, 1);
    free(script);
    ck_assert_uint_eq(count_entries(temp_dir), 3); /* the CSV, the PNG, the script: no leftovers */
}
END_TEST

/* A CSV that starts with a UTF-8 byte-order mark (some spreadsheets write
 * one): gnuplot reads the file itself and would see the mark in the first
 * name, so the script numbers the time column instead; the picture is the
 * one the same CSV without the mark gives. */
START_TEST(figure_of_a_csv_with_a_byte_order_mark)
{
    char plain_dir[1024], bom_dir[1024], plain[1100], bom[1100], err[1024] = "";
    path_in(plain_dir, sizeof plain_dir, "plain");
    path_in(bom_dir, sizeof bom_dir, "bom");
    ck_assert_int_eq(mkdir(plain_dir, 0755), 0);
    ck_assert_int_eq(mkdir(bom_dir, 0755), 0);
    snprintf(plain, sizeof plain, "%s/run.csv", plain_dir);
    snprintf(bom, sizeof bom, "%s/run.csv", bom_dir);
    write_run_csv(plain, 3, 401, 0.005, ROUTE_ARC);
    size_t size;
    char *text = file_bytes(plain, &size);
    FILE *file = fopen(bom, "wb");
    ck_assert_ptr_nonnull(file);
    fputs("\xef\xbb\xbf", file);
    fwrite(text, 1, size, file);
    ck_assert_int_eq(fclose(file), 0);
    free(text);
    ck_assert_msg(plot_figure_file(plain, plain_dir, "run", err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_msg(plot_figure_file(bom, bom_dir, "run", err, sizeof err) == PLOT_OK, "%s", err);
    char path[1200];
    snprintf(path, sizeof path, "%s/run.gp", bom_dir);
    char *script = file_bytes(path, &size);
    ck_assert_ptr_null(strstr(script, "'t'"));
    ck_assert_ptr_nonnull(strstr(script, "plot datafile using (strcol(1)):"));
    free(script);
    size_t plain_size, bom_size;
    snprintf(path, sizeof path, "%s/run.png", plain_dir);
    char *plain_png = file_bytes(path, &plain_size);
    snprintf(path, sizeof path, "%s/run.png", bom_dir);
    char *bom_png = file_bytes(path, &bom_size);
    ck_assert_msg(plain_size == bom_size && memcmp(plain_png, bom_png, plain_size) == 0,
                  "the figure of the CSV with a byte-order mark differs from the one without");
    free(plain_png);
    free(bom_png);
}
END_TEST

START_TEST(figure_script_draws_it_again)
{
    char csv[1024], png[1024], err[1024] = "";
    path_in(csv, sizeof csv, "again.csv");
    path_in(png, sizeof png, "again.png");
    write_run_csv(csv, 4, 501, 0.02, ROUTE_LONG);
    ck_assert_msg(plot_figure_file(csv, temp_dir, "again", err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_int_eq(unlink(png), 0);
    char arg0[] = "gnuplot", arg1[] = "again.gp";
    char *argv[] = {arg0, arg1, NULL};
    ck_assert_int_eq(run_in(temp_dir, argv), 0);
    picture figure = read_png(png);
    ck_assert_uint_eq(figure.width, PLOT_FIGURE_WIDTH);
    ck_assert_uint_eq(figure.height, PLOT_FIGURE_HEIGHT);
    free(figure.rgb);
}
END_TEST

START_TEST(figure_reads_a_csv_elsewhere_relatively)
{
    char data[1024], out[1024], csv[1100], gp[1100], err[1024] = "";
    path_in(data, sizeof data, "data");
    path_in(out, sizeof out, "pictures");
    ck_assert_int_eq(mkdir(data, 0755), 0);
    ck_assert_int_eq(mkdir(out, 0755), 0);
    snprintf(csv, sizeof csv, "%s/it's.csv", data); /* a quote, to be escaped in the script */
    snprintf(gp, sizeof gp, "%s/it's.gp", out);
    write_run_csv(csv, 3, 201, 0.05, ROUTE_ARC);
    ck_assert_msg(plot_figure_file(csv, out, "it's", err, sizeof err) == PLOT_OK, "%s", err);
    size_t size;
    char *script = file_bytes(gp, &size);
    ck_assert_msg(strstr(script, "datafile = '../data/it''s.csv'") != NULL, "%s", script);
    free(script);

    char png[1200];
    snprintf(png, sizeof png, "%s/it's.png", out);
    ck_assert_int_eq(unlink(png), 0);
    char arg0[] = "gnuplot", arg1[] = "it's.gp";
    char *argv[] = {arg0, arg1, NULL};
    ck_assert_int_eq(run_in(out, argv), 0);
    picture figure = read_png(png);
    ck_assert_uint_eq(figure.width, PLOT_FIGURE_WIDTH);
    free(figure.rgb);
}
END_TEST

START_TEST(figure_without_gnuplot_is_unavailable)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    ck_assert_int_eq(setenv("PATH", "", 1), 0);
    ck_assert_int_eq(plot_figure_file(csv, temp_dir, "run", err, sizeof err), PLOT_UNAVAILABLE);
    ck_assert_msg(strstr(err, "gnuplot not found") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 1); /* only the CSV */
}
END_TEST

START_TEST(figure_gnuplot_failure_leaves_nothing)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    install_fake_gnuplot("out of ink");
    ck_assert_int_eq(plot_figure_file(csv, temp_dir, "run", err, sizeof err), PLOT_ERROR);
    ck_assert_msg(strstr(err, "out of ink") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 2); /* the CSV and bin/ */
}
END_TEST

/* gnuplot is started before its CSV exists (omnisim run starts it before the model runs): a run
 * that fails ends it without a picture, and one that is gone before its commands come is an
 * error that says why, not a SIGPIPE. */
START_TEST(figure_started_early)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    plot_figure_job *job = plot_figure_start(temp_dir, "run");
    ck_assert_ptr_nonnull(job);
    ck_assert_int_eq(plot_figure_end(job, err, sizeof err), PLOT_OK); /* never told to draw */
    ck_assert_uint_eq(count_entries(temp_dir), 1);

    install_fake_gnuplot("out of ink");
    job = plot_figure_start(temp_dir, "run");
    struct timespec pause = {0, 300000000}; /* it has exited by then */
    nanosleep(&pause, NULL);
    plot_figure_draw(job, csv, 3, 0);
    ck_assert_int_eq(plot_figure_end(job, err, sizeof err), PLOT_ERROR);
    ck_assert_msg(strstr(err, "out of ink") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 2); /* the CSV and bin/ */
}
END_TEST

START_TEST(figure_cut_short_is_an_error)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    install_gnuplot_writing(PNG_CUT_SHORT); /* exits 0, as gnuplot does on a full disk */
    ck_assert_int_eq(plot_figure_file(csv, temp_dir, "run", err, sizeof err), PLOT_ERROR);
    ck_assert_msg(strstr(err, "run.png: gnuplot wrote an incomplete picture") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 2); /* the CSV and bin/: no picture, no script */
}
END_TEST

START_TEST(figure_whole_png_is_taken)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    install_gnuplot_writing(PNG_ENDS);
    ck_assert_msg(plot_figure_file(csv, temp_dir, "run", err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_uint_eq(count_entries(temp_dir), 4); /* the CSV, bin/, the picture and the script */
}
END_TEST

START_TEST(figure_forgets_its_temporary_names)
{
    /* the list of temporary files that a signal removes holds none once the figure is drawn,
     * or has failed */
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    ck_assert_msg(plot_figure_file(csv, temp_dir, "run", err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_uint_eq(temp_live_count(), 0);
    install_gnuplot_writing(PNG_CUT_SHORT);
    ck_assert_int_eq(plot_figure_file(csv, temp_dir, "cut", err, sizeof err), PLOT_ERROR);
    ck_assert_uint_eq(temp_live_count(), 0);
}
END_TEST

START_TEST(figure_on_a_full_disk_is_an_error)
{
    /* a real gnuplot drawing into a 32 KiB tmpfs: the picture does not fit */
    if (geteuid() != 0) {
        skip_test("the full-disk figure: mounting a small tmpfs needs root");
        return;
    }
    char csv[1024], full[1024], err[1024] = "", cmd[2200];
    path_in(csv, sizeof csv, "run.csv");
    path_in(full, sizeof full, "full");
    write_run_csv(csv, 3, 2001, 0.005, ROUTE_ARC);
    ck_assert_int_eq(mkdir(full, 0755), 0);
    snprintf(cmd, sizeof cmd, "mount -t tmpfs -o size=32k tmpfs '%s'", full);
    if (run_shell(cmd) != 0) {
        skip_test("the full-disk figure: mount -t tmpfs failed");
        return;
    }
    int rc = plot_figure_file(csv, full, "run", err, sizeof err);
    size_t left = count_entries(full);
    snprintf(cmd, sizeof cmd, "umount '%s'", full);
    ck_assert_int_eq(run_shell(cmd), 0);
    ck_assert_msg(rc == PLOT_ERROR, "a figure on a full disk gave %d: '%s'", rc, err);
    ck_assert_msg(strstr(err, "run.png") != NULL, "got '%s'", err);
    ck_assert_uint_eq(left, 0); /* nothing left on the full disk */
}
END_TEST

START_TEST(figure_gnuplot_without_pngcairo_is_unavailable)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    install_fake_gnuplot("line 12: unknown or ambiguous terminal type");
    ck_assert_int_eq(plot_figure_file(csv, temp_dir, "run", err, sizeof err), PLOT_UNAVAILABLE);
    ck_assert_msg(strstr(err, "pngcairo") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 2);
}
END_TEST

START_TEST(figure_bad_csv_names_the_line)
{
    char csv[1024], err[1024] = "", expected[1200];
    path_in(csv, sizeof csv, "bad.csv");
    write_text(csv, "t,x,y,heading,vx,vy,omega\n0,0,0,0,0,0,0\n");
    ck_assert_int_eq(plot_figure_file(csv, temp_dir, "bad", err, sizeof err), PLOT_BAD_CSV);
    snprintf(expected, sizeof expected, "%s:1: ", csv);
    ck_assert_msg(strncmp(err, expected, strlen(expected)) == 0, "got '%s'", err);
    ck_assert_int_eq(plot_field_file(csv, temp_dir, "bad", NULL, err, sizeof err), PLOT_BAD_CSV);
    ck_assert_uint_eq(count_entries(temp_dir), 1);
}
END_TEST

/* --- the field view (OSMesa) ------------------------------------------------------------------- */

/* Draws the field view of a synthetic run; returns the picture and, in view, its framing. */
static picture draw_field(const char *name, int wheels, size_t rows, double dt, route kind,
                          plot_field_view *view)
{
    char csv[1024], png[1024], file[300], err[1024] = "";
    snprintf(file, sizeof file, "%s.csv", name);
    path_in(csv, sizeof csv, file);
    snprintf(file, sizeof file, "%s-field.png", name);
    path_in(png, sizeof png, file);
    write_run_csv(csv, wheels, rows, dt, kind);
    ck_assert_msg(plot_field_file(csv, temp_dir, name, NULL, err, sizeof err) == PLOT_OK, "%s", err);
    csv_table table;
    csv_layout layout;
    ck_assert_int_eq(csv_read(csv, &table, err, sizeof err), 0);
    ck_assert_int_eq(csv_layout_find(&table, csv, &layout, err, sizeof err), 0);
    plot_field_frame(&table, &layout, NULL, view);
    csv_free(&table);
    return read_png(png);
}

START_TEST(field_is_a_png_of_the_expected_size)
{
    plot_field_view view;
    picture field = draw_field("run", 3, 1001, 0.01, ROUTE_ARC, &view);
    ck_assert_uint_eq(field.width, PLOT_FIELD_WIDTH);
    ck_assert_uint_eq(field.height, PLOT_FIELD_HEIGHT);
    ck_assert_int_eq(view.width, PLOT_FIELD_WIDTH);
    ck_assert_int_eq(view.height, PLOT_FIELD_HEIGHT);
    free(field.rgb);
    ck_assert_uint_eq(count_entries(temp_dir), 2); /* the CSV and the picture: no leftovers */
}
END_TEST

/* One load of the CSV draws both pictures, the same bytes as from the path. */
START_TEST(pictures_from_one_load)
{
    char csv_path[1024], png[1024], err[1024] = "";
    path_in(csv_path, sizeof csv_path, "once.csv");
    write_run_csv(csv_path, 3, 501, 0.01, ROUTE_ARC);
    plot_csv csv;
    ck_assert_msg(plot_csv_load(&csv, csv_path, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_int_eq(csv.layout.wheel_count, 3);
    ck_assert_msg(plot_field(&csv, temp_dir, "once", NULL, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_msg(plot_figure(&csv, temp_dir, "once", err, sizeof err) == PLOT_OK, "%s", err);
    plot_csv_free(&csv);
    path_in(png, sizeof png, "once-field.png");
    size_t first_size, second_size;
    char *first = file_bytes(png, &first_size);
    ck_assert_msg(plot_field_file(csv_path, temp_dir, "once", NULL, err, sizeof err) == PLOT_OK, "%s", err);
    char *second = file_bytes(png, &second_size);
    ck_assert_uint_eq(first_size, second_size);
    ck_assert_msg(memcmp(first, second, first_size) == 0, "the two field views differ");
    free(first);
    free(second);
    path_in(png, sizeof png, "once.png");
    ck_assert(file_exists(png));
}
END_TEST

/* Two renders give the same bytes, and so does a third in another process (the CLI's `omnisim
 * plot`, when the runner is given it), whose FreeType and OSMesa start afresh. */
START_TEST(field_is_deterministic)
{
    char csv[1024], png[1024], err[1024] = "";
    path_in(csv, sizeof csv, "same.csv");
    path_in(png, sizeof png, "same-field.png");
    write_run_csv(csv, 3, 2001, 0.005, ROUTE_ARC);
    ck_assert_msg(plot_field_file(csv, temp_dir, "same", NULL, err, sizeof err) == PLOT_OK, "%s", err);
    size_t first_size, second_size;
    char *first = file_bytes(png, &first_size);
    ck_assert_msg(plot_field_file(csv, temp_dir, "same", NULL, err, sizeof err) == PLOT_OK, "%s", err);
    char *second = file_bytes(png, &second_size);
    ck_assert_uint_eq(first_size, second_size);
    ck_assert_msg(memcmp(first, second, first_size) == 0, "two renders differ");
    free(second);

    char arg1[] = "plot", arg2[] = "same.csv", arg3[] = "-o", arg4[] = "cli";
    char *args[] = {arg1, arg2, arg3, arg4, NULL};
    cli_draws_the_same(args, "cli/same-field.png", first, first_size);
    free(first);
}
END_TEST

/* The labels are type, anti-aliased: in the legend's first column, where there is nothing but
 * text on the white panel, every pixel is a blend of the text colour and white, many of them
 * part-way (the edges of the glyphs), and the stems are solid. (The 5x8 bitmap font scaled up
 * before had no part-way pixel at all.) */
START_TEST(field_labels_are_antialiased)
{
    plot_field_view view;
    picture field = draw_field("labels", 3, 1001, 0.01, ROUTE_ARC, &view);
    const unsigned text = 0x20, panel = 0xff; /* field_view.h's TEXT_RGB, PLOT_FIELD_PANEL_RGB */
    ck_assert_uint_eq(PLOT_FIELD_PANEL_RGB, 0xffffffu);
    size_t solid = 0, part = 0, levels_seen = 0;
    int level_seen[256] = {0};
    for (int line = view.map_top + view.map_height + 2; line < view.height; line++)
        for (int column = 0; column < 400; column++) {
            unsigned colour = pixel_at(&field, column, line);
            unsigned grey = colour & 0xffu;
            if (colour != grey * 0x010101u || grey < text)
                ck_abort_msg("(%d, %d) px: %06x, not between the text colour and the panel", column,
                             line, colour);
            if (grey == panel)
                continue;
            if (grey <= text + 8)
                solid++;
            else
                part++;
            levels_seen += !level_seen[grey];
            level_seen[grey] = 1;
        }
    ck_assert_msg(solid > 300, "%zu solid text pixels", solid);
    ck_assert_msg(part > solid / 2, "%zu part-way pixels against %zu solid ones", part, solid);
    ck_assert_msg(levels_seen > 64, "%zu grey levels", levels_seen);
    free(field.rgb);
}
END_TEST

/* Without DejaVu Sans, the field view says which package it needs and writes nothing. */
START_TEST(field_without_its_font_is_unavailable)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "run.csv");
    write_run_csv(csv, 3, 101, 0.01, ROUTE_ARC);
    ck_assert_int_eq(setenv("OMNISIM_FONT", "/nonexistent/DejaVuSans.ttf", 1), 0);
    int rc = plot_field_file(csv, temp_dir, "run", NULL, err, sizeof err);
    unsetenv("OMNISIM_FONT");
    ck_assert_int_eq(rc, PLOT_UNAVAILABLE);
    ck_assert_msg(strstr(err, "fonts-dejavu-core") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 1); /* only the CSV */
}
END_TEST

/* The path is drawn where the CSV says the robot went: at sampled rows, the pixel under the
 * robot's centre has the path's colour; and every pixel of that colour in the map lies on the
 * path. */
START_TEST(field_shows_the_path_where_the_robot_went)
{
    for (int k = 0; k < 2; k++) {
        route kind = k == 0 ? ROUTE_ARC : ROUTE_LONG;
        const size_t rows = 2001;
        const double dt = 0.005;
        plot_field_view view;
        picture field = draw_field(k == 0 ? "arc" : "long", 3, rows, dt, kind, &view);
        /* The floor's x runs right and its y up the picture, at one scale; the whole path is
         * inside the map. */
        double c0, r0, c1, r1;
        plot_field_to_pixel(&view, view.centre_x, view.centre_y, &c0, &r0);
        plot_field_to_pixel(&view, view.centre_x + 1.0, view.centre_y + 1.0, &c1, &r1);
        ck_assert(fabs(c0 - (view.map_left + 0.5 * view.map_width)) < 1e-9);
        ck_assert(fabs(r0 - (view.map_top + 0.5 * view.map_height)) < 1e-9);
        ck_assert(fabs((c1 - c0) - view.scale) < 1e-9 && fabs((r0 - r1) - view.scale) < 1e-9);
        for (size_t row = 0; row < rows; row++) {
            double x, y, heading, column, line;
            route_pose(kind, (double)row * dt, &x, &y, &heading);
            plot_field_to_pixel(&view, x, y, &column, &line);
            if (!(column > view.map_left + 20 && column < view.map_left + view.map_width - 20 &&
                  line > view.map_top + 20 && line < view.map_top + view.map_height - 20))
                ck_abort_msg("route %d row %zu outside the map at (%.1f, %.1f) px", k, row, column, line);
        }
        for (size_t row = 0; row < rows; row += 50) {
            double x, y, heading, column, line;
            route_pose(kind, (double)row * dt, &x, &y, &heading);
            plot_field_to_pixel(&view, x, y, &column, &line);
            unsigned colour = pixel_at(&field, lround(floor(column)), lround(floor(line)));
            ck_assert_msg(colour == PLOT_FIELD_PATH_RGB, "route %d row %zu at (%.1f, %.1f) px: %06x", k,
                          row, column, line, colour);
        }

        double *track = malloc(2 * rows * sizeof *track);
        ck_assert_ptr_nonnull(track);
        for (size_t row = 0; row < rows; row++) {
            double x, y, heading;
            route_pose(kind, (double)row * dt, &x, &y, &heading);
            plot_field_to_pixel(&view, x, y, &track[2 * row], &track[2 * row + 1]);
        }
        size_t path_pixels = 0;
        for (int line = view.map_top; line < view.map_top + view.map_height; line++)
            for (int column = view.map_left; column < view.map_left + view.map_width; column++) {
                if (pixel_at(&field, column, line) != PLOT_FIELD_PATH_RGB)
                    continue;
                path_pixels++;
                double nearest_squared = HUGE_VAL;
                for (size_t row = 0; row < rows; row++) {
                    double dx = track[2 * row] - (column + 0.5), dy = track[2 * row + 1] - (line + 0.5);
                    nearest_squared = fmin(nearest_squared, dx * dx + dy * dy);
                }
                double nearest = sqrt(nearest_squared);
                if (!(nearest < 3.5))
                    ck_abort_msg("route %d: path colour at (%d, %d), %.1f px off the path", k, column,
                                 line, nearest);
            }
        ck_assert_uint_gt(path_pixels, 1000);
        free(track);
        free(field.rgb);
    }
}
END_TEST

/* Away from the path, the robot outlines and the grid lines, the map shows the floor. */
START_TEST(field_shows_the_floor_elsewhere)
{
    const size_t rows = 1001;
    const double dt = 0.01;
    plot_field_view view;
    picture field = draw_field("long", 3, rows, dt, ROUTE_LONG, &view);
    ck_assert_int_eq(view.field_lines, 0);
    double clear_px = fmax(0.25 * view.scale, 20.0) + 8.0; /* beyond any robot outline */
    double track[2 * 1001];
    for (size_t row = 0; row < rows; row++) {
        double x, y, heading;
        route_pose(ROUTE_LONG, (double)row * dt, &x, &y, &heading);
        plot_field_to_pixel(&view, x, y, &track[2 * row], &track[2 * row + 1]);
    }
    size_t checked = 0;
    for (int line = view.map_top + 5; line < view.map_top + view.map_height - 5; line += 23)
        for (int column = view.map_left + 5; column < view.map_left + view.map_width - 5; column += 23) {
            double x = view.centre_x + (column + 0.5 - view.map_left - 0.5 * view.map_width) / view.scale;
            double y = view.centre_y - (line + 0.5 - view.map_top - 0.5 * view.map_height) / view.scale;
            double grid_x = fabs(x - view.grid_step * round(x / view.grid_step)) * view.scale;
            double grid_y = fabs(y - view.grid_step * round(y / view.grid_step)) * view.scale;
            if (grid_x < 2.0 || grid_y < 2.0)
                continue;
            double nearest_squared = HUGE_VAL;
            for (size_t row = 0; row < rows; row++) {
                double dx = track[2 * row] - column, dy = track[2 * row + 1] - line;
                nearest_squared = fmin(nearest_squared, dx * dx + dy * dy);
            }
            if (nearest_squared < clear_px * clear_px)
                continue;
            unsigned colour = pixel_at(&field, column, line);
            if (colour != PLOT_FIELD_FLOOR_RGB)
                ck_abort_msg("(%d, %d) px: %06x, want the floor", column, line, colour);
            checked++;
        }
    ck_assert_uint_gt(checked, 500);
    free(field.rgb);
}
END_TEST

/* A path inside the 18 m x 12 m field centred at the origin gets the field: carpet and lines. */
START_TEST(field_lines_on_a_robocup_field)
{
    plot_field_view view;
    picture field = draw_field("arc", 3, 1001, 0.01, ROUTE_ARC, &view);
    ck_assert_int_eq(view.field_lines, 1);
    /* The halfway line x = 0 at the arc's centre, a robot's length away from the path. */
    double column, line;
    plot_field_to_pixel(&view, 0.0, ARC_RADIUS, &column, &line);
    ck_assert_uint_eq(pixel_at(&field, lround(floor(column)), lround(floor(line))), PLOT_FIELD_LINE_RGB);
    /* Carpet in the middle of a grid square between the line and the path. */
    double step = view.grid_step;
    double x = step * (floor(0.6 / step) + 0.5), y = step * (floor(ARC_RADIUS / step) + 0.5);
    plot_field_to_pixel(&view, x, y, &column, &line);
    ck_assert_uint_eq(pixel_at(&field, lround(floor(column)), lround(floor(line))), PLOT_FIELD_CARPET_RGB);
    free(field.rgb);
}
END_TEST

START_TEST(field_takes_the_robot_geometry)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "four.csv");
    write_run_csv(csv, 4, 101, 0.1, ROUTE_ARC);
    plot_geometry geometry;
    plot_geometry_default(&geometry, 3);
    ck_assert_int_eq(plot_field_file(csv, temp_dir, "four", &geometry, err, sizeof err), PLOT_ERROR);
    ck_assert_msg(strstr(err, "3 wheels, the CSV 4") != NULL, "got '%s'", err);
    ck_assert_uint_eq(count_entries(temp_dir), 1);

    plot_geometry_default(&geometry, 4);
    geometry.distance[0] = 0.3; /* a wider robot frames a wider view */
    ck_assert_msg(plot_field_file(csv, temp_dir, "four", &geometry, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_uint_eq(count_entries(temp_dir), 2);
}
END_TEST

START_TEST(field_of_a_10_s_run_is_quick)
{
    char csv[1024], err[1024] = "";
    path_in(csv, sizeof csv, "ten.csv");
    write_run_csv(csv, 3, 10001, 0.001, ROUTE_ARC);
    struct timespec start, end;
    clock_gettime(CLOCK_MONOTONIC, &start);
    ck_assert_msg(plot_field_file(csv, temp_dir, "ten", NULL, err, sizeof err) == PLOT_OK, "%s", err);
    clock_gettime(CLOCK_MONOTONIC, &end);
    double seconds = (double)(end.tv_sec - start.tv_sec) + 1e-9 * (double)(end.tv_nsec - start.tv_nsec);
    printf("plot: field view of a 10,001-row CSV in %.3f s\n", seconds);
    /* A loose bound for loaded machines and sanitizer builds; typically 0.2 s. */
    ck_assert_msg(seconds < 5.0, "%.3f s", seconds);
}
END_TEST

/* --- a team's pictures ----------------------------------------------------------------------- */

#define TEAM_ROWS 401
#define TEAM_DT 0.01

/* Robot k (0-based) of the synthetic team at time t: robot 1 drives along y = -1 from x = -3 to 1
 * facing +x, robot 2 along y = 1 from x = 3 to -1 facing -x. */
static void team_pose(int k, double t, double *x, double *y, double *heading)
{
    *x = k == 0 ? -3.0 + t : 3.0 - t;
    *y = k == 0 ? -1.0 : 1.0;
    *heading = k == 0 ? 0.0 : 3.14159265358979323846;
}

/* The ball along y = 0: resting at x = -2 until 0.5 s, sliding to x = -1 at 1.5 s, rolling to x = 1
 * at 3 s, held on to x = 2 at 4 s. */
static const char *team_ball(double t, double *x)
{
    if (t < 0.5) {
        *x = -2.0;
        return "resting";
    }
    if (t < 1.5) {
        *x = -2.0 + (t - 0.5);
        return "sliding";
    }
    if (t < 3.0) {
        *x = -1.0 + (t - 1.5) * 2.0 / 1.5;
        return "rolling";
    }
    *x = 1.0 + (t - 3.0);
    return "held";
}

/* The team's files in temp_dir as plot_team_load takes them. */
typedef struct {
    char robot[2][1024], ball[1024];
    const char *robots[2];
} team_files;

static void team_files_of(team_files *files, const char *name)
{
    char file[300];
    for (int k = 0; k < 2; k++) {
        snprintf(file, sizeof file, "%s-robot%d.csv", name, k + 1);
        path_in(files->robot[k], sizeof files->robot[k], file);
        files->robots[k] = files->robot[k];
    }
    snprintf(file, sizeof file, "%s-ball.csv", name);
    path_in(files->ball, sizeof files->ball, file);
}

/* NAME-robot1.csv, NAME-robot2.csv (rows of them, dt apart) and NAME-ball.csv in temp_dir, their
 * paths in *files. */
static void write_team(const char *name, size_t rows, double dt, team_files *files)
{
    team_files_of(files, name);
    char path[1024], file[300];
    for (int k = 0; k < 2; k++) {
        snprintf(file, sizeof file, "%s-robot%d.csv", name, k + 1);
        path_in(path, sizeof path, file);
        FILE *out = fopen(path, "w");
        ck_assert_ptr_nonnull(out);
        fputs("t,x,y,heading,vx,vy,omega", out);
        for (int i = 1; i <= 3; i++)
            fprintf(out, ",w%d,w%d_set,slip%d,force%d,normal%d,current%d,voltage%d", i, i, i, i, i, i, i);
        fputc('\n', out);
        for (size_t row = 0; row < rows; row++) {
            double t = (double)row * dt, x, y, heading;
            team_pose(k, t, &x, &y, &heading);
            fprintf(out, "%.9g,%.9g,%.9g,%.9g,1,0,0", t, x, y, heading);
            for (int i = 0; i < 3; i++)
                fprintf(out, ",10,10,%.9g,1,50,1,12", -0.01 * (i + 1));
            fputc('\n', out);
        }
        ck_assert_int_eq(fclose(out), 0);
    }
    snprintf(file, sizeof file, "%s-ball.csv", name);
    path_in(path, sizeof path, file);
    FILE *out = fopen(path, "w");
    ck_assert_ptr_nonnull(out);
    fputs("t,x,y,vx,vy,spin,state\n", out);
    for (size_t row = 0; row < rows; row++) {
        double t = (double)row * dt, x;
        const char *state = team_ball(t, &x);
        fprintf(out, "%.9g,%.9g,0,1,0,9,%s\n", t, x, state);
    }
    ck_assert_int_eq(fclose(out), 0);
}

/* The team's field view NAME-field.png in temp_dir, and its framing. */
static picture draw_team_field(const char *name, plot_field_view *view)
{
    char err[1024] = "", png[1024], file[300];
    team_files files;
    write_team(name, TEAM_ROWS, TEAM_DT, &files);
    plot_team_csv team;
    ck_assert_msg(plot_team_load(&team, 2, files.robots, files.ball, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_msg(plot_team_field(&team, NULL, temp_dir, name, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_int_eq(plot_team_frame(&team, NULL, view), PLOT_OK);
    plot_team_free(&team);
    snprintf(file, sizeof file, "%s-field.png", name);
    path_in(png, sizeof png, file);
    return read_png(png);
}

/* Two renders give the same bytes, and so does `omnisim plot` of the team's files in another
 * process, whose FreeType and OSMesa start afresh. */
START_TEST(team_field_is_deterministic)
{
    char png[1024], err[1024] = "";
    plot_field_view view;
    picture field = draw_team_field("same", &view);
    ck_assert_uint_eq(field.width, PLOT_FIELD_WIDTH);
    ck_assert_uint_eq(field.height, PLOT_FIELD_HEIGHT);
    free(field.rgb);
    path_in(png, sizeof png, "same-field.png");
    size_t first_size, second_size;
    char *first = file_bytes(png, &first_size);
    team_files files;
    team_files_of(&files, "same");
    plot_team_csv team;
    ck_assert_msg(plot_team_load(&team, 2, files.robots, files.ball, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_msg(plot_team_field(&team, NULL, temp_dir, "same", err, sizeof err) == PLOT_OK, "%s", err);
    plot_team_free(&team);
    char *second = file_bytes(png, &second_size);
    ck_assert_msg(second_size == first_size && memcmp(first, second, first_size) == 0, "two renders differ");
    free(second);
    ck_assert_uint_eq(count_entries(temp_dir), 4); /* three CSVs and the picture: no leftovers */

    char arg1[] = "plot", arg2[] = "same-robot1.csv", arg3[] = "same-robot2.csv", arg4[] = "same-ball.csv";
    char arg5[] = "-o", arg6[] = "cli";
    char *args[] = {arg1, arg2, arg3, arg4, arg5, arg6, NULL};
    if (cli_draws_the_same(args, "cli/same-field.png", first, first_size)) {
        const char *made[] = {"cli/same-robot1.png", "cli/same-robot1.gp", "cli/same-robot2.png",
                              "cli/same-robot2.gp"};
        for (size_t i = 0; i < sizeof made / sizeof made[0]; i++) {
            path_in(png, sizeof png, made[i]);
            ck_assert_msg(file_exists(png), "%s missing", made[i]);
        }
        path_in(png, sizeof png, "cli");
        ck_assert_uint_eq(count_entries(png), 5);
    }
    free(first);
}
END_TEST

/* Without a ball, and with paths that leave the default field (omnisim plot knows no other): the
 * robots on the plain floor. */
START_TEST(team_field_off_the_field_and_without_a_ball)
{
    char err[1024] = "", robot[2][1024];
    const char *robots[2] = {robot[0], robot[1]};
    for (int k = 0; k < 2; k++) {
        path_in(robot[k], sizeof robot[k], k == 0 ? "far-robot1.csv" : "far-robot2.csv");
        write_run_csv(robot[k], 3 + k, 1001, 0.01, k == 0 ? ROUTE_LONG : ROUTE_ARC);
    }
    plot_team_csv team;
    ck_assert_msg(plot_team_load(&team, 2, robots, NULL, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_int_eq(team.ball, 0);
    plot_field_view view;
    ck_assert_int_eq(plot_team_frame(&team, NULL, &view), PLOT_OK);
    ck_assert_int_eq(view.field_lines, 0); /* robot 1 drives to x = 20 m, beyond the walls at 10 m */
    ck_assert_msg(plot_team_field(&team, NULL, temp_dir, "far", err, sizeof err) == PLOT_OK, "%s", err);
    plot_team_free(&team);
    char png[1024];
    path_in(png, sizeof png, "far-field.png");
    picture field = read_png(png);
    double column, line;
    plot_field_to_pixel(&view, 10.0, 0.5 * sin(5.0), &column, &line); /* robot 1 at t = 5 s */
    ck_assert_uint_eq(pixel_at(&field, lround(floor(column)), lround(floor(line))), plot_team_colour(0));
    free(field.rgb);
}
END_TEST

/* The share of the points every 0.5 px along the floor segment (x0, y) to (x1, y) whose pixel is rgb. */
static double share_along(const picture *field, const plot_field_view *view, double x0, double x1, double y,
                          unsigned rgb)
{
    double c0, c1, line;
    plot_field_to_pixel(view, x0, y, &c0, &line);
    plot_field_to_pixel(view, x1, y, &c1, &line);
    size_t seen = 0, hits = 0;
    for (double column = fmin(c0, c1); column <= fmax(c0, c1); column += 0.5, seen++)
        hits += pixel_at(field, lround(floor(column)), lround(floor(line))) == rgb;
    return seen > 0 ? (double)hits / (double)seen : 0.0;
}

/* Each robot's path is in its colour where the CSV says it went, the ball's in its state's: solid
 * where it rolls or is held, dashed where it slides; the field is drawn (the paths are on it). */
START_TEST(team_field_shows_every_robot_and_the_ball)
{
    plot_field_view view;
    picture field = draw_team_field("team", &view);
    ck_assert_int_eq(view.field_lines, 1);
    ck_assert_uint_ne(plot_team_colour(0), plot_team_colour(1));
    /* Every path inside the map. */
    for (int k = 0; k < 3; k++)
        for (size_t row = 0; row < TEAM_ROWS; row++) {
            double t = (double)row * TEAM_DT, x, y = 0.0, heading, column, line;
            if (k < 2)
                team_pose(k, t, &x, &y, &heading);
            else
                team_ball(t, &x);
            plot_field_to_pixel(&view, x, y, &column, &line);
            if (!(column > view.map_left + 20 && column < view.map_left + view.map_width - 20 &&
                  line > view.map_top + 20 && line < view.map_top + view.map_height - 20))
                ck_abort_msg("path %d row %zu outside the map at (%.1f, %.1f) px", k, row, column, line);
        }
    /* The robots' paths away from their ends (their markers and numbers). */
    for (int k = 0; k < 2; k++)
        for (size_t row = 40; row < TEAM_ROWS - 40; row += 20) {
            double x, y, heading, column, line;
            team_pose(k, (double)row * TEAM_DT, &x, &y, &heading);
            plot_field_to_pixel(&view, x, y, &column, &line);
            unsigned colour = pixel_at(&field, lround(floor(column)), lround(floor(line)));
            ck_assert_msg(colour == plot_team_colour(k), "robot %d row %zu at (%.1f, %.1f) px: %06x", k + 1, row,
                          column, line, colour);
        }
    /* The ball: rolling from x = -1 to 1, held from 1 to 2, solid; sliding from -2 to -1, dashed. */
    ck_assert_double_eq(share_along(&field, &view, -0.9, 0.9, 0.0, PLOT_BALL_RGB), 1.0);
    ck_assert_double_eq(share_along(&field, &view, 1.1, 1.8, 0.0, PLOT_BALL_HELD_RGB), 1.0);
    double dashed = share_along(&field, &view, -1.8, -1.2, 0.0, PLOT_BALL_RGB);
    ck_assert_msg(dashed > 0.4 && dashed < 0.8, "%.2f of the sliding stretch in the ball's colour", dashed);
    /* No robot's colour on the ball's path, nor the ball's between the robots' paths and it. */
    ck_assert_double_eq(share_along(&field, &view, -1.8, 1.8, 0.0, plot_team_colour(0)), 0.0);
    ck_assert_double_eq(share_along(&field, &view, -1.8, 1.8, 0.0, plot_team_colour(1)), 0.0);
    ck_assert_double_eq(share_along(&field, &view, -1.8, 1.8, 0.5, PLOT_BALL_RGB), 0.0);
    ck_assert_double_eq(share_along(&field, &view, -1.8, 1.8, -0.5, PLOT_BALL_HELD_RGB), 0.0);
    free(field.rgb);
}
END_TEST

/* Each robot's figure is the one its CSV draws alone: the same script. */
START_TEST(team_figures_are_the_robots_own)
{
    char err[1024] = "", alone[1024], file[1200];
    team_files files;
    write_team("fig", 101, 0.01, &files);
    plot_team_csv team;
    ck_assert_msg(plot_team_load(&team, 2, files.robots, files.ball, err, sizeof err) == PLOT_OK, "%s", err);
    ck_assert_int_eq(plot_team(&team, NULL, temp_dir, "fig", 1, 0, NULL, NULL), PLOT_OK);
    plot_team_free(&team);
    ck_assert_uint_eq(count_entries(temp_dir), 3 + 4); /* no field view */
    path_in(alone, sizeof alone, "alone");
    ck_assert_int_eq(mkdir(alone, 0777), 0);
    ck_assert_msg(plot_figure_file(files.robot[1], alone, "fig-robot2", err, sizeof err) == PLOT_OK, "%s", err);
    size_t team_size, alone_size;
    path_in(file, sizeof file, "fig-robot2.gp");
    char *script = file_bytes(file, &team_size);
    path_in(file, sizeof file, "alone/fig-robot2.gp");
    char *own = file_bytes(file, &alone_size);
    /* The scripts name the CSV relative to their folder: ../fig-robot2.csv from alone/. */
    ck_assert_ptr_nonnull(strstr(own, "'../fig-robot2.csv'"));
    ck_assert_ptr_nonnull(strstr(script, "'fig-robot2.csv'"));
    ck_assert_uint_eq(alone_size, team_size + 3);
    free(script);
    free(own);
    path_in(file, sizeof file, "fig-robot1.png");
    picture p = read_png(file);
    ck_assert_uint_eq(p.width, PLOT_FIGURE_WIDTH);
    free(p.rgb);
}
END_TEST

/* `omnisim plot` of all the team's files, of the ball's alone and of one robot's: the same
 * pictures (one of them finds its siblings by NAME). */
START_TEST(plot_command_draws_a_team)
{
    char out[1024], file[1200];
    team_files files;
    write_team("cmd", 201, 0.01, &files);
    path_in(out, sizeof out, "all");
    char arg0[] = "plot", opt_o[] = "-o";
    char *all[] = {arg0, files.robot[0], files.robot[1], files.ball, opt_o, out, NULL};
    ck_assert_int_eq(quietly(cmd_plot, 6, all), 0);
    ck_assert_uint_eq(count_entries(out), 5);
    const char *made[] = {"cmd-robot1.png", "cmd-robot1.gp", "cmd-robot2.png", "cmd-robot2.gp", "cmd-field.png"};
    for (size_t i = 0; i < sizeof made / sizeof made[0]; i++) {
        snprintf(file, sizeof file, "%s/%s", out, made[i]);
        ck_assert_msg(file_exists(file), "%s missing", file);
    }
    snprintf(file, sizeof file, "%s/cmd-field.png", out);
    size_t size, other_size;
    char *bytes = file_bytes(file, &size);

    for (int k = 0; k < 2; k++) {
        char *one[] = {arg0, k == 0 ? files.ball : files.robot[1], opt_o, out, NULL};
        path_in(out, sizeof out, k == 0 ? "ball" : "robot2");
        ck_assert_int_eq(quietly(cmd_plot, 4, one), 0);
        ck_assert_uint_eq(count_entries(out), 5);
        snprintf(file, sizeof file, "%s/cmd-field.png", out);
        char *other = file_bytes(file, &other_size);
        ck_assert_msg(other_size == size && memcmp(bytes, other, size) == 0, "run %d: another field view", k);
        free(other);
    }
    free(bytes);

    /* Without -o: beside the CSVs. */
    char *beside[] = {arg0, files.robot[0], NULL};
    ck_assert_int_eq(quietly(cmd_plot, 2, beside), 0);
    ck_assert_uint_eq(count_entries(temp_dir), 3 + 3 + 5);

    /* A single run's CSV called NAME-ball.csv, without NAME-robot1.csv beside it: one robot's. */
    char solo[1024];
    path_in(solo, sizeof solo, "solo-ball.csv");
    write_run_csv(solo, 3, 101, 0.01, ROUTE_ARC);
    path_in(out, sizeof out, "solo");
    char *single[] = {arg0, solo, opt_o, out, NULL};
    ck_assert_int_eq(quietly(cmd_plot, 4, single), 0);
    snprintf(file, sizeof file, "%s/solo-ball-field.png", out);
    ck_assert_msg(file_exists(file), "%s missing", file);
    ck_assert_uint_eq(count_entries(out), 3);
}
END_TEST

/* plot_team_load's error, which must contain want. */
static void assert_team_error(int robots, const team_files *files, const char *ball, const char *want)
{
    char err[4096] = "";
    plot_team_csv team;
    ck_assert_int_eq(plot_team_load(&team, robots, files->robots, ball, err, sizeof err), PLOT_BAD_CSV);
    ck_assert_msg(strstr(err, want) != NULL, "got '%s', want '%s'", err, want);
}

/* A team's files that do not fit together, or a bad ball CSV: "FILE:LINE: what", nothing drawn. */
START_TEST(team_bad_files_name_the_line)
{
    char path[1024], want[2400];
    team_files files;
    write_team("bad", 101, 0.01, &files);
    /* Another length; another time grid. */
    path_in(path, sizeof path, "short-robot2.csv");
    write_run_csv(path, 3, 60, 0.01, ROUTE_ARC);
    files.robots[1] = path;
    snprintf(want, sizeof want, "%s:61: ends after 60 rows at t = 0.59, but %s has 101 rows", path, files.robot[0]);
    assert_team_error(2, &files, NULL, want);
    write_run_csv(path, 3, 120, 0.01, ROUTE_ARC);
    snprintf(want, sizeof want, "%s:103: a row at t = 1.01 after %s's last", path, files.robot[0]);
    assert_team_error(2, &files, NULL, want);
    write_run_csv(path, 3, 101, 0.02, ROUTE_ARC);
    snprintf(want, sizeof want, "%s:3: t = 0.02, but %s has t = 0.01 on its line 3", path, files.robot[0]);
    assert_team_error(2, &files, NULL, want);
    files.robots[1] = files.robot[1];

    /* The ball's columns, its state words. */
    path_in(path, sizeof path, "odd-ball.csv");
    write_text(path, "t,x,y,vx,vy,state\n0,0,0,0,0,resting\n");
    snprintf(want, sizeof want, "%s:1: no column 'spin' in the header", path);
    assert_team_error(2, &files, path, want);
    write_text(path, "t,x,y,vx,vy,spin,state\n0,0,0,0,0,0,resting\n0.01,0,0,0,0,0,rolling\n"
                     "0.02,0,0,0,0,0,flying\n");
    snprintf(want, sizeof want, "%s:4: column 'state': 'flying' is not one of resting, sliding, rolling, held",
             path);
    assert_team_error(2, &files, path, want);
    write_text(path, "t,x,y,vx,vy,spin,state\n0,0,0,0,0,0,1\n");
    snprintf(want, sizeof want, "%s:2: column 'state': '1' is not one of", path);
    assert_team_error(2, &files, path, want);
    write_text(path, "t,x,y,vx,vy,spin,state\n0,0,x,0,0,0,held\n");
    snprintf(want, sizeof want, "%s:2: column 'y': 'x' is not a finite number", path);
    assert_team_error(2, &files, path, want);
    write_text(path, "t,x,y,vx,vy,spin,state\n0,0,0,0,0,0,held\n");
    snprintf(want, sizeof want, "%s:2: ends after 1 rows at t = 0", path);
    assert_team_error(2, &files, path, want);
    /* A robot's CSV given as the ball's. */
    snprintf(want, sizeof want, "%s:1: no column 'spin' in the header", files.robot[1]);
    assert_team_error(1, &files, files.robot[1], want);
    /* A missing file. */
    path_in(path, sizeof path, "gone-robot1.csv");
    files.robots[0] = path;
    snprintf(want, sizeof want, "%s: No such file or directory", path);
    assert_team_error(2, &files, NULL, want);

    /* The command: exit status 2 and nothing written. */
    char arg0[] = "plot", other[1024], third[1024], lone_ball[1024], plain[1024];
    path_in(other, sizeof other, "other-robot2.csv");
    write_run_csv(other, 3, 101, 0.01, ROUTE_ARC);
    path_in(plain, sizeof plain, "plain.csv");
    write_run_csv(plain, 3, 101, 0.01, ROUTE_ARC);
    path_in(third, sizeof third, "bad-robot3.csv");
    path_in(lone_ball, sizeof lone_ball, "lone-ball.csv");
    write_text(lone_ball, "t,x,y,vx,vy,spin,state\n0,0,0,0,0,0,held\n");
    team_files odd;
    write_team("odd", 101, 0.01, &odd);
    write_text(odd.ball, "t,x,y,vx,vy,spin,state\n0,0,0,0,0,0,resting\n0.01,0,0,0,0,0,flying\n");
    size_t before = count_entries(temp_dir);
    char *gap[] = {arg0, files.robot[0], third, NULL};   /* robot 2 not given */
    char *mixed[] = {arg0, files.robot[0], other, NULL}; /* two teams */
    char *twice[] = {arg0, files.robot[0], files.robot[0], NULL};
    char *not_team[] = {arg0, files.robot[0], plain, NULL};
    char *missing[] = {arg0, third, NULL};    /* robot 3 alone: there is no robot 3 */
    char *orphan[] = {arg0, lone_ball, NULL}; /* no lone-robot1.csv */
    char *bad_ball[] = {arg0, odd.ball, NULL};     /* its siblings found, the ball's state unknown */
    char **cases[] = {gap, mixed, twice, not_team, missing, orphan, bad_ball};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        ck_assert_msg(quietly(cmd_plot, i < 4 ? 3 : 2, cases[i]) == 2, "case %zu", i);
    ck_assert_uint_eq(count_entries(temp_dir), before);
}
END_TEST

/* --- omnisim plot --------------------------------------------------------------------------- */

START_TEST(plot_command_draws_all_pictures)
{
    char csv[1024], out[1024], file[2200];
    path_in(csv, sizeof csv, "cmd.csv");
    path_in(out, sizeof out, "new/pictures");
    write_run_csv(csv, 3, 301, 0.01, ROUTE_ARC);
    char arg0[] = "plot", arg2[] = "-o";
    char *argv[] = {arg0, csv, arg2, out, NULL};
    ck_assert_int_eq(quietly(cmd_plot, 4, argv), 0);
    const char *made[] = {"cmd.png", "cmd.gp", "cmd-field.png"};
    for (size_t i = 0; i < 3; i++) {
        snprintf(file, sizeof file, "%s/%s", out, made[i]);
        ck_assert_msg(file_exists(file), "%s missing", file);
    }
    ck_assert_uint_eq(count_entries(out), 3);

    /* Without -o: beside the CSV. */
    char *beside[] = {arg0, csv, NULL};
    ck_assert_int_eq(quietly(cmd_plot, 2, beside), 0);
    ck_assert_uint_eq(count_entries(temp_dir), 5); /* cmd.csv, new/, and the three pictures */

    /* Without gnuplot: a notice, the field view, exit 0. */
    ck_assert_int_eq(setenv("PATH", "", 1), 0);
    remove_tree(out);
    ck_assert_int_eq(quietly(cmd_plot, 4, argv), 0);
    ck_assert_uint_eq(count_entries(out), 1);
}
END_TEST

START_TEST(plot_command_rejects_bad_usage)
{
    char csv[1024], bad[1024], missing[1024];
    path_in(csv, sizeof csv, "ok.csv");
    path_in(bad, sizeof bad, "bad.csv");
    path_in(missing, sizeof missing, "missing.csv");
    write_run_csv(csv, 3, 11, 0.1, ROUTE_ARC);
    write_text(bad, "t,x\n0,1\n");
    char arg0[] = "plot", opt_o[] = "-o", opt_x[] = "--fast";
    char *none[] = {arg0, NULL};
    char *no_dir[] = {arg0, csv, opt_o, NULL};
    char *unknown[] = {arg0, opt_x, csv, NULL};
    char *two[] = {arg0, csv, csv, NULL};
    char *malformed[] = {arg0, bad, NULL};
    char *absent[] = {arg0, missing, NULL};
    ck_assert_int_eq(quietly(cmd_plot, 1, none), 2);
    ck_assert_int_eq(quietly(cmd_plot, 3, no_dir), 2);
    ck_assert_int_eq(quietly(cmd_plot, 3, unknown), 2);
    ck_assert_int_eq(quietly(cmd_plot, 3, two), 2);
    ck_assert_int_eq(quietly(cmd_plot, 2, malformed), 2);
    ck_assert_int_eq(quietly(cmd_plot, 2, absent), 2);
    ck_assert_uint_eq(count_entries(temp_dir), 2); /* nothing drawn */
}
END_TEST

/* The built binary, when the test runner is given one. */
START_TEST(plot_command_end_to_end)
{
    const char *cli = getenv("OMNISIM_CLI");
    if (cli == NULL || access(cli, X_OK) != 0) {
        skip_test("the end-to-end run of 'omnisim plot': OMNISIM_CLI is not an executable");
        return;
    }
    char csv[1024], file[1200];
    path_in(csv, sizeof csv, "e2e.csv");
    write_run_csv(csv, 3, 1001, 0.01, ROUTE_ARC);
    char *program = strdup(cli);
    char arg1[] = "plot", arg2[] = "e2e.csv", arg3[] = "-o", arg4[] = "out";
    char *argv[] = {program, arg1, arg2, arg3, arg4, NULL};
    ck_assert_int_eq(run_in(temp_dir, argv), 0);
    free(program);
    const char *made[] = {"out/e2e.png", "out/e2e-field.png", "out/e2e.gp"};
    for (size_t i = 0; i < 3; i++) {
        path_in(file, sizeof file, made[i]);
        ck_assert_msg(file_exists(file), "%s missing", file);
        if (i < 2) {
            picture p = read_png(file);
            ck_assert_uint_eq(p.width, 1600);
            ck_assert_uint_eq(p.height, 1200);
            free(p.rgb);
        }
    }
}
END_TEST

Suite *suite_plot(void)
{
    Suite *suite = suite_create("plot");
    struct {
        const char *name;
        const TTest *tests[16];
    } groups[] = {
        {"csv", {csv_reads_columns_and_rows, csv_writer_and_reader_agree, csv_infers_wheel_count,
                 csv_errors_name_file_and_line, csv_wide_header_is_checked_at_once, csv_nul_byte_names_the_line,
                 default_geometry_follows_the_model, NULL}},
        {"figure", {figure_is_a_png_of_the_expected_size, figure_script_draws_it_again,
                    figure_reads_a_csv_elsewhere_relatively, figure_without_gnuplot_is_unavailable,
                    figure_gnuplot_failure_leaves_nothing, figure_gnuplot_without_pngcairo_is_unavailable,
                    figure_bad_csv_names_the_line, figure_cut_short_is_an_error, figure_whole_png_is_taken,
                    figure_on_a_full_disk_is_an_error, figure_forgets_its_temporary_names,
                    figure_of_a_csv_with_a_byte_order_mark, figure_started_early, NULL}},
        {"field", {field_is_a_png_of_the_expected_size, field_is_deterministic, field_labels_are_antialiased,
                   field_without_its_font_is_unavailable,
                   field_shows_the_path_where_the_robot_went, field_shows_the_floor_elsewhere,
                   field_lines_on_a_robocup_field, field_takes_the_robot_geometry,
                   field_of_a_10_s_run_is_quick, pictures_from_one_load, NULL}},
        {"command", {plot_command_draws_all_pictures, plot_command_rejects_bad_usage,
                     plot_command_end_to_end, NULL}},
        {"team", {team_field_is_deterministic, team_field_shows_every_robot_and_the_ball,
                  team_field_off_the_field_and_without_a_ball,
                  team_figures_are_the_robots_own, plot_command_draws_a_team, team_bad_files_name_the_line,
                  NULL}},
    };
    for (size_t g = 0; g < sizeof groups / sizeof groups[0]; g++) {
        TCase *tc = tcase_create(groups[g].name);
        tcase_add_checked_fixture(tc, setup, teardown);
        tcase_set_timeout(tc, 120);
        for (size_t i = 0; groups[g].tests[i] != NULL; i++)
            tcase_add_test(tc, groups[g].tests[i]);
        suite_add_tcase(suite, tc);
    }
    return suite;
}
