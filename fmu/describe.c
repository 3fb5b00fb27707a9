/* SPDX-License-Identifier: MIT */
/*
 * Writes the FMU's modelDescription.xml from its variable list (variables.c),
 * which comes from the library's parameter table and the CSV's columns:
 *
 *     describe SOURCE... > modelDescription.xml
 *
 * SOURCE: the file names listed as the FMU's sources (its sources/ folder).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/omnisim.h>

#include "variables.h"

/* A unit as FMI 2.0 defines it: exponents of the SI base units (and rad), and
 * a factor to them. Units without a base-unit line are counts or per-unit. */
typedef struct {
    const char *name;
    int kg, m, s, A, rad;
    double factor;
} unit_def;

static const unit_def units[] = {
    {"s", 0, 0, 1, 0, 0, 1.0},          {"m", 0, 1, 0, 0, 0, 1.0},
    {"kg", 1, 0, 0, 0, 0, 1.0},         {"A", 0, 0, 0, 1, 0, 1.0},
    {"rad", 0, 0, 0, 0, 1, 1.0},        {"deg", 0, 0, 0, 0, 1, 0.017453292519943295},
    {"m/s", 0, 1, -1, 0, 0, 1.0},       {"m/s^2", 0, 1, -2, 0, 0, 1.0},
    {"rad/s", 0, 0, -1, 0, 1, 1.0},     {"kg m^2", 1, 2, 0, 0, 0, 1.0},
    {"s/m", 0, -1, 1, 0, 0, 1.0},       {"N", 1, 1, -2, 0, 0, 1.0},
    {"N m", 1, 2, -2, 0, 0, 1.0},       {"N s/m", 1, 0, -1, 0, 0, 1.0},
    {"N m/A", 1, 2, -2, -1, 0, 1.0},    {"N m s/rad", 1, 2, -1, 0, -1, 1.0},
    {"V", 1, 2, -3, -1, 0, 1.0},        {"V s/rad", 1, 2, -2, -1, -1, 1.0},
    {"V/rad", 1, 2, -3, -1, -1, 1.0},   {"V s^2/rad", 1, 2, -1, -1, -1, 1.0},
    {"ohm", 1, 2, -3, -2, 0, 1.0},      {"H", 1, 2, -2, -2, 0, 1.0},
    {"counts/rev", 0, 0, 0, 0, 0, 0.0}, {"unit/s", 0, 0, 0, 0, 0, 0.0},
};

/* Text with XML's five special characters escaped. */
static void put_escaped(const char *text)
{
    for (; *text != '\0'; text++)
        switch (*text) {
        case '&': fputs("&amp;", stdout); break;
        case '<': fputs("&lt;", stdout); break;
        case '>': fputs("&gt;", stdout); break;
        case '"': fputs("&quot;", stdout); break;
        case '\'': fputs("&apos;", stdout); break;
        default: putchar(*text);
        }
}

static void put_real(const char *attribute, double value)
{
    char text[32];
    fmu_format_real(value, text);
    printf(" %s=\"%s\"", attribute, text);
}

static void unit_definitions(const fmu_variable *vars, size_t count)
{
    puts("  <UnitDefinitions>");
    for (size_t u = 0; u < sizeof units / sizeof units[0]; u++) {
        int used = 0;
        for (size_t k = 0; k < count && !used; k++)
            used = strcmp(vars[k].unit, units[u].name) == 0;
        if (!used)
            continue;
        const unit_def *d = &units[u];
        printf("    <Unit name=\"");
        put_escaped(d->name);
        if (d->factor <= 0.0) {
            puts("\"/>");
            continue;
        }
        printf("\">\n      <BaseUnit");
        const struct { const char *name; int exponent; } base[] = {
            {"kg", d->kg}, {"m", d->m}, {"s", d->s}, {"A", d->A}, {"rad", d->rad}};
        for (size_t b = 0; b < sizeof base / sizeof base[0]; b++)
            if (base[b].exponent != 0)
                printf(" %s=\"%d\"", base[b].name, base[b].exponent);
        if (d->factor < 1.0 || d->factor > 1.0)
            put_real("factor", d->factor);
        puts("/>\n    </Unit>");
    }
    puts("  </UnitDefinitions>");
}

static void type_definitions(const fmu_variable *vars, size_t count)
{
    puts("  <TypeDefinitions>");
    for (size_t k = 0; k < count; k++) {
        if (vars[k].type != FMU_TYPE_ENUM)
            continue;
        printf("    <SimpleType name=\"%s\">\n      <Enumeration>\n", vars[k].name);
        for (int i = 0; vars[k].items[i] != NULL; i++)
            printf("        <Item name=\"%s\" value=\"%d\"/>\n", vars[k].items[i], i + 1);
        puts("      </Enumeration>\n    </SimpleType>");
    }
    puts("  </TypeDefinitions>");
}

static void model_variable(const fmu_variable *v, size_t vr, const char *table)
{
    static const char *const type_names[] = {"Real", "Integer", "Enumeration", "String"};
    printf("    <ScalarVariable name=\"%s\" valueReference=\"%zu\" description=\"", v->name, vr);
    put_escaped(v->description);
    if (v->kind == FMU_VAR_PARAM || v->kind == FMU_VAR_FRAME)
        printf("\" causality=\"parameter\" variability=\"%s\">\n", v->tunable ? "tunable" : "fixed");
    else if (v->kind == FMU_VAR_INPUT)
        printf("\" causality=\"input\" variability=\"continuous\">\n");
    else
        printf("\" causality=\"output\" variability=\"continuous\" initial=\"calculated\">\n");
    printf("      <%s", type_names[v->type]);
    if (v->type == FMU_TYPE_ENUM)
        printf(" declaredType=\"%s\"", v->name);
    if (v->type == FMU_TYPE_REAL && v->unit[0] != '\0') {
        printf(" unit=\"");
        put_escaped(v->unit);
        printf("\"");
    }
    if (v->type == FMU_TYPE_REAL || v->type == FMU_TYPE_INTEGER) {
        const double bound[2] = {v->min, v->max};
        const char *const name[2] = {"min", "max"};
        for (int k = 0; k < 2; k++) {
            if (!isfinite(bound[k]))
                continue;
            if (v->type == FMU_TYPE_INTEGER)
                printf(" %s=\"%.0f\"", name[k], bound[k]);
            else
                put_real(name[k], bound[k]);
        }
    }
    if (v->kind == FMU_VAR_OUTPUT) {
        puts("/>\n    </ScalarVariable>");
        return;
    }
    if (v->type == FMU_TYPE_STRING) {
        printf(" start=\"");
        put_escaped(table);
        printf("\"");
    } else if (v->type == FMU_TYPE_REAL) {
        put_real("start", v->start);
    } else {
        printf(" start=\"%.0f\"", v->start);
    }
    puts("/>\n    </ScalarVariable>");
}

int main(int argc, char **argv)
{
    size_t count = fmu_variable_count();
    fmu_variable *vars = calloc(count, sizeof *vars);
    if (vars == NULL)
        return 1;
    fmu_variables(vars);
    char guid[39];
    fmu_guid(vars, count, guid);
    omni_params defaults;
    omni_default_params(&defaults, 3);
    char table[FMU_TABLE_TEXT];
    fmu_table_text(&defaults, table);

    puts("<?xml version=\"1.0\" encoding=\"UTF-8\"?>");
    printf("<fmiModelDescription fmiVersion=\"2.0\" modelName=\"omnisim\" guid=\"%s\"\n"
           "  description=\"A three-to-six-wheeled omnidirectional robot: wheel slip on a friction curve, "
           "wheel loads, DC motors behind a gearbox, discrete PID motor controllers with encoders, the rigid "
           "body\"\n"
           "  version=\"%s\" generationTool=\"omnisim %s\" license=\"MIT\" "
           "variableNamingConvention=\"flat\" numberOfEventIndicators=\"0\">\n",
           guid, OMNISIM_VERSION, OMNISIM_VERSION);
    puts("  <CoSimulation modelIdentifier=\"omnisim\" needsExecutionTool=\"false\"\n"
         "    canHandleVariableCommunicationStepSize=\"true\" canInterpolateInputs=\"false\"\n"
         "    maxOutputDerivativeOrder=\"0\" canRunAsynchronuously=\"false\"\n"
         "    canBeInstantiatedOnlyOncePerProcess=\"false\" canNotUseMemoryManagementFunctions=\"false\"\n"
         "    canGetAndSetFMUstate=\"true\" canSerializeFMUstate=\"true\" providesDirectionalDerivative=\"false\">");
    puts("    <SourceFiles>");
    for (int k = 1; k < argc; k++)
        printf("      <File name=\"%s\"/>\n", argv[k]);
    puts("    </SourceFiles>\n  </CoSimulation>");
    unit_definitions(vars, count);
    type_definitions(vars, count);
    puts("  <LogCategories>\n"
         "    <Category name=\"logStatusError\" description=\"errors: refused parameters, calls, steps\"/>\n"
         "  </LogCategories>");
    puts("  <DefaultExperiment startTime=\"0\" stopTime=\"3\" stepSize=\"0.001\"/>");
    puts("  <ModelVariables>");
    for (size_t k = 0; k < count; k++)
        model_variable(&vars[k], k, table);
    puts("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>");
    for (size_t k = 0; k < count; k++)
        if (vars[k].kind == FMU_VAR_OUTPUT)
            printf("      <Unknown index=\"%zu\"/>\n", k + 1);
    puts("    </Outputs>\n    <InitialUnknowns>");
    for (size_t k = 0; k < count; k++)
        if (vars[k].kind == FMU_VAR_OUTPUT)
            printf("      <Unknown index=\"%zu\"/>\n", k + 1);
    puts("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>");
    free(vars);
    return ferror(stdout) ? 1 : 0;
}
