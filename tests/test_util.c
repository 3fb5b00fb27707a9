/* SPDX-License-Identifier: MIT */
#include "test_util.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

void paper_params(omni_params *p)
{
    omni_default_params(p, 3);
    p->mass = OMNI_R(17.0);
    p->inertia = OMNI_R(0.227);
    p->wheel[0].normal = OMNI_R(60.43);
    p->wheel[1].normal = OMNI_R(50.63);
    p->wheel[2].normal = OMNI_R(55.53);
}

void make_model(omni_model *m, const omni_params *p)
{
    omni_error e = {0};
    int rc = omni_model_init(m, p, &e);
    ck_assert_msg(rc == OMNI_OK, "model rejected: %s.%s (wheel %d) %s", e.section, e.key, e.wheel, e.message);
}

void start_at_rest(omni_model *m, const omni_params *p, omni_state *s, omni_inputs *in)
{
    make_model(m, p);
    omni_reset(m, s);
    omni_inputs_init(m, in);
}

void make_temp_dir(char *template_path)
{
    ck_assert_msg(mkdtemp(template_path) != NULL, "mkdtemp %s", template_path);
}

void remove_temp_dir(const char *path)
{
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", path);
    ck_assert_int_eq(system(cmd), 0);
}

char *read_whole_file(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *buf = malloc((size_t)n + 1);
    ck_assert_ptr_nonnull(buf);
    ck_assert_uint_eq(fread(buf, 1, (size_t)n, f), (size_t)n);
    buf[n] = '\0';
    fclose(f);
    if (size != NULL)
        *size = (size_t)n;
    return buf;
}

int run_constant(const omni_model *m, double vx, double vy, double omega, double duration, double reach,
                 run_result *r)
{
    omni_inputs in;
    omni_reset(m, &r->s);
    omni_inputs_init(m, &in);
    in.setpoint[0] = omni_from_double(vx);
    in.setpoint[1] = omni_from_double(vy);
    in.setpoint[2] = omni_from_double(omega);
    r->peak_accel_x = 0.0;
    r->t_reach = -1.0;
    long steps = lround(duration / omni_to_double(m->p.dt));
    for (long k = 0;; k++) {
        omni_control(m, &r->s, &in);
        omni_observe(m, &r->s, &in, &r->out);
        if (omni_to_double(r->out.accel[0]) > r->peak_accel_x)
            r->peak_accel_x = omni_to_double(r->out.accel[0]);
        if (r->t_reach < 0.0 && omni_to_double(r->s.vel[0]) >= reach)
            r->t_reach = omni_to_double(r->out.t);
        if (k == steps)
            return OMNI_OK;
        int rc = omni_advance(m, &r->s, &in);
        if (rc != OMNI_OK)
            return rc;
    }
}

const char *source_root(void)
{
    const char *root = getenv("OMNISIM_ROOT");
    return root != NULL ? root : ".";
}

const char *cli_path(void)
{
    const char *cli = getenv("OMNISIM_CLI");
    return cli != NULL ? cli : "build/omnisim";
}

void skip_test(const char *reason)
{
    const char *ci = getenv("CI");
    if (ci != NULL && strcmp(ci, "true") == 0)
        ck_abort_msg("skipped, which CI does not allow: %s", reason);
    printf("SKIP: %s\n", reason);
    fflush(stdout);
    const char *log = getenv("OMNISIM_SKIP_LOG");
    FILE *f = log != NULL ? fopen(log, "a") : NULL;
    if (f != NULL) {
        fprintf(f, "%s\n", reason);
        fclose(f);
    }
}

char *read_file_in(const char *dir, const char *name)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    return read_whole_file(path, NULL);
}

uint64_t xorshift64(uint64_t *state)
{
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    return *state;
}

int run_shell(const char *cmd)
{
    int rc = system(cmd);
    ck_assert_msg(rc != -1 && WIFEXITED(rc), "could not run %s", cmd);
    return WEXITSTATUS(rc);
}

int run_status(const char *cmd)
{
    int rc = system(cmd);
    return rc == -1 ? -1 : WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

int run_venv_python(const char *script, const char *args, int timeout_s)
{
    char cmd[9000];
    snprintf(cmd, sizeof cmd,
             "py=$('%s/tests/python/venv.sh' '%s') || { echo \"$py\"; exit 77; }; "
             "timeout %d \"$py\" '%s/tests/python/%s' %s",
             source_root(), source_root(), timeout_s, source_root(), script, args);
    return run_status(cmd);
}

void expect_script_passed(int code, const char *what)
{
    if (code == 77) {
        char reason[512];
        snprintf(reason, sizeof reason, "%s (the reason is in its output above)", what);
        skip_test(reason);
        return;
    }
    ck_assert_msg(code == 0, "%s failed (exit %d)", what, code);
}

void install_fake_program(const char *dir, const char *name, const char *body, char *bin, size_t bin_size)
{
    char script[4200];
    snprintf(bin, bin_size, "%s/bin", dir);
    ck_assert_msg(mkdir(bin, 0755) == 0 || errno == EEXIST, "%s: %s", bin, strerror(errno));
    snprintf(script, sizeof script, "%s/%s", bin, name);
    FILE *f = fopen(script, "w");
    ck_assert_ptr_nonnull(f);
    fprintf(f, "#!/bin/sh\n%s", body);
    ck_assert_int_eq(fclose(f), 0);
    ck_assert_int_eq(chmod(script, 0755), 0);
}

int count_files(const char *path)
{
    DIR *d = opendir(path);
    if (d == NULL)
        return 0;
    int n = 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        n += e->d_name[0] != '.' || (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0);
    closedir(d);
    return n;
}

int has_temp_file(const char *dir)
{
    DIR *d = opendir(dir);
    if (d == NULL)
        return 0;
    int found = 0;
    for (struct dirent *e; (e = readdir(d)) != NULL;)
        found |= e->d_name[0] == '.' && strstr(e->d_name, ".tmp-") != NULL;
    closedir(d);
    return found;
}
