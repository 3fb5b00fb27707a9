/* SPDX-License-Identifier: MIT */
/* The EDS description (CiA 306, version 4.0) of a CiA 402 drive, written from
 * the library's object table (omni_co_object_at): one section per index and
 * one per sub-index of an array or record, in the table's order. */
#include <inttypes.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <omnisim/canopen.h>
#include <omnisim/omnisim.h>

#include "serve/can_eds.h"

/* The file must be the same in every build and on every day (the shipped
 * omnisim.eds is compared with it), so its dates are those of this layout:
 * change them with it. */
#define EDS_DATE "12-17-2026"
#define EDS_TIME "12:00PM"

static const char *access_name(const omni_co_object *o)
{
    switch (o->access) {
    case OMNI_CO_RO: return "ro";
    case OMNI_CO_WO: return "wo";
    case OMNI_CO_CONST: return "const";
    default:
        /* read-write; CiA 306's rww / rwr say which way it may be mapped */
        if (o->pdo == OMNI_CO_MAP_RPDO)
            return "rww";
        if (o->pdo == OMNI_CO_MAP_TPDO)
            return "rwr";
        return "rw";
    }
}

static int is_signed(int type)
{
    return type == OMNI_CO_INTEGER8 || type == OMNI_CO_INTEGER16 || type == OMNI_CO_INTEGER32;
}

/* The whole range of an integer type. */
static void type_range(int type, int64_t *lo, int64_t *hi)
{
    int bits = 8 * omni_co_type_size(type);
    if (bits <= 0 || bits > 32) {
        *lo = *hi = 0;
    } else if (is_signed(type)) {
        *lo = -((int64_t)1 << (bits - 1));
        *hi = ((int64_t)1 << (bits - 1)) - 1;
    } else {
        *lo = 0;
        *hi = ((int64_t)1 << bits) - 1;
    }
}

/* A value as the EDS writes it: the 32-bit words of the communication
 * objects (0x1000-0x1FFF: COB-IDs, mappings, identity) in hex, the rest in
 * decimal. */
static void print_value(FILE *out, const omni_co_object *o, int64_t v)
{
    if (o->type == OMNI_CO_UNSIGNED32 && o->index < 0x2000u)
        fprintf(out, "0x%0*" PRIX64, 2 * omni_co_type_size(o->type), (uint64_t)v);
    else
        fprintf(out, "%" PRId64, v);
}

/* A drive of the default scenario's model: the defaults that come from a
 * scenario (rated current and torque, encoder increments) as it has them. */
typedef struct {
    omni_model m;
    omni_co_drive d;
    int ok;
} default_drive;

static void default_drive_init(default_drive *dd)
{
    omni_params p;
    omni_default_params(&p, 3);
    omni_error e;
    omni_co_config cfg = {1, 0, 0};
    dd->ok = omni_model_init(&dd->m, &p, &e) == OMNI_OK &&
             omni_co_drive_init(&dd->d, &dd->m, &cfg) == OMNI_OK;
}

/* An entry's default as the file gives it. */
static int64_t default_of(const default_drive *dd, const omni_co_object *o)
{
    if (!o->from_model || dd == NULL || !dd->ok)
        return o->default_value;
    uint8_t buf[OMNI_CO_SDO_BUFFER];
    int size = 0;
    if (omni_co_drive_upload(&dd->d, o->index, o->sub, buf, &size) != 0 || size < 1 || size > 4)
        return o->default_value;
    uint32_t v = 0;
    for (int i = size - 1; i >= 0; i--)
        v = v << 8 | buf[i];
    return (int64_t)v;
}

/* The keys of one entry, below its section header. */
static void print_entry(FILE *out, const default_drive *dd, const omni_co_object *o,
                        const char *name)
{
    fprintf(out, "ParameterName=%s\n", name);
    if (o->unit != NULL && o->unit[0] != '\0')
        fprintf(out, "; unit: %s\n", o->unit);
    if (o->from_model)
        fputs("; default: from the scenario (here the default scenario's)\n", out);
    fprintf(out, "ObjectType=0x%X\nDataType=0x%04X\nAccessType=%s\n", (unsigned)OMNI_CO_VAR,
            (unsigned)o->type, access_name(o));
    if (o->type == OMNI_CO_VISIBLE_STRING) {
        fprintf(out, "DefaultValue=%s\n", o->text != NULL ? o->text : "");
    } else {
        int64_t lo, hi;
        type_range(o->type, &lo, &hi);
        int writable = o->access == OMNI_CO_RW || o->access == OMNI_CO_WO;
        if (writable && (o->low > lo || o->high < hi)) {
            fputs("LowLimit=", out);
            print_value(out, o, o->low);
            fputs("\nHighLimit=", out);
            print_value(out, o, o->high);
            fputc('\n', out);
        }
        fputs("DefaultValue=", out);
        if (o->node_relative)
            fprintf(out, "$NODEID+0x%" PRIX64, (uint64_t)o->default_value);
        else
            print_value(out, o, default_of(dd, o));
        fputc('\n', out);
    }
    fprintf(out, "PDOMapping=%d\n\n", o->pdo != 0 ? 1 : 0);
}

/* The number of table entries of index from entry k on. */
static int entries_of(int k, uint16_t index)
{
    int n = 0;
    while (k + n < omni_co_object_count() && omni_co_object_at(k + n)->index == index)
        n++;
    return n;
}

/* CiA 306's three object lists. */
enum { AREA_MANDATORY, AREA_OPTIONAL, AREA_MANUFACTURER };

static int area_of(uint16_t index)
{
    if (index == 0x1000u || index == 0x1001u || index == 0x1018u)
        return AREA_MANDATORY;
    return index >= 0x2000u && index <= 0x5FFFu ? AREA_MANUFACTURER : AREA_OPTIONAL;
}

/* Whether entry k is the first of its index and the index is in the area. */
static int listed(int k, int area)
{
    const omni_co_object *o = omni_co_object_at(k);
    return (k == 0 || omni_co_object_at(k - 1)->index != o->index) && area_of(o->index) == area;
}

/* The object list of one area: its indexes, each once. */
static void print_list(FILE *out, const char *section, int area)
{
    int count = 0;
    for (int k = 0; k < omni_co_object_count(); k++)
        count += listed(k, area);
    fprintf(out, "[%s]\nSupportedObjects=%d\n", section, count);
    int n = 0;
    for (int k = 0; k < omni_co_object_count(); k++)
        if (listed(k, area))
            fprintf(out, "%d=0x%04X\n", ++n, (unsigned)omni_co_object_at(k)->index);
    fputc('\n', out);
}

static const omni_co_object *entry(uint16_t index, uint8_t sub)
{
    int exists;
    return omni_co_object_find(index, sub, &exists);
}

static uint32_t default_u32(uint16_t index, uint8_t sub)
{
    const omni_co_object *o = entry(index, sub);
    return o != NULL ? (uint32_t)o->default_value : 0u;
}

void can_eds_write(FILE *out, unsigned node)
{
    default_drive *dd = calloc(1, sizeof *dd); /* (a model is large for the stack) */
    if (dd != NULL)
        default_drive_init(dd);
    const omni_co_object *name = entry(0x1008, 0);
    const char *product = name != NULL && name->text != NULL ? name->text : "omnisim drive";
    fprintf(out,
            "; omnisim %s: a simulated wheel drive as a CANopen node (CiA 301) with the\n"
            "; CiA 402 drive profile; `omnisim serve --eds` writes this file (docs/cia402.md)\n\n",
            OMNISIM_VERSION);
    fprintf(out,
            "[FileInfo]\nFileName=omnisim.eds\nFileVersion=1\nFileRevision=0\nEDSVersion=4.0\n"
            "Description=%s: profile velocity, cyclic synchronous velocity and torque modes\n"
            "CreationTime=" EDS_TIME "\nCreationDate=" EDS_DATE "\nCreatedBy=omnisim\n"
            "ModificationTime=" EDS_TIME "\nModificationDate=" EDS_DATE "\nModifiedBy=omnisim\n\n",
            product);
    fprintf(out,
            "[DeviceInfo]\nVendorName=omnisim\nVendorNumber=0x%08X\nProductName=%s\n"
            "ProductNumber=0x%08X\nRevisionNumber=0x%08X\nOrderCode=omnisim\n",
            (unsigned)default_u32(0x1018, 1), product, (unsigned)default_u32(0x1018, 2),
            (unsigned)default_u32(0x1018, 3));
    static const unsigned rates[] = {10, 20, 50, 125, 250, 500, 800, 1000};
    for (size_t i = 0; i < sizeof rates / sizeof rates[0]; i++)
        fprintf(out, "BaudRate_%u=1\n", rates[i]); /* a simulated bus has any */
    fprintf(out,
            "SimpleBootUpMaster=0\nSimpleBootUpSlave=1\nGranularity=8\n"
            "DynamicChannelsSupported=0\nGroupMessaging=0\nNrOfRXPDO=%d\nNrOfTXPDO=%d\n"
            "LSS_Supported=0\n\n",
            OMNI_CO_PDOS, OMNI_CO_PDOS);
    fputs("[DummyUsage]\n", out);
    for (int i = 1; i <= 7; i++)
        fprintf(out, "Dummy%04d=0\n", i);
    fputc('\n', out);
    fprintf(out,
            "[Comments]\nLines=3\n"
            "Line1=One drive per simulated wheel: wheel i is node N+i-1 (omnisim serve --profile cia402 --node N).\n"
            "Line2=Velocities in rpm at the motor shaft, position in encoder increments, torque and current in per mille of 0x6076 and 0x6075.\n"
            "Line3=The unit of each entry is in a comment line of its section.\n\n");
    if (node >= 1 && node <= OMNI_CO_NODE_MAX)
        fprintf(out, "[DeviceComissioning]\nNodeID=%u\nNodeName=omnisim drive %u\nBaudrate=1000\n"
                     "NetNumber=0\nNetworkName=omnisim\nCANopenManager=0\nLSS_SerialNumber=%u\n\n",
                node, node, node);

    print_list(out, "MandatoryObjects", AREA_MANDATORY);
    print_list(out, "OptionalObjects", AREA_OPTIONAL);
    print_list(out, "ManufacturerObjects", AREA_MANUFACTURER);

    for (int k = 0; k < omni_co_object_count();) {
        const omni_co_object *o = omni_co_object_at(k);
        int n = entries_of(k, o->index);
        if (o->object == OMNI_CO_VAR) {
            fprintf(out, "[%04X]\n", (unsigned)o->index);
            print_entry(out, dd, o, o->name);
        } else {
            fprintf(out, "[%04X]\nParameterName=%s\nObjectType=0x%X\nSubNumber=%d\n\n",
                    (unsigned)o->index, o->name, (unsigned)o->object, n);
            for (int i = 0; i < n; i++) {
                const omni_co_object *s = omni_co_object_at(k + i);
                fprintf(out, "[%04Xsub%X]\n", (unsigned)s->index, (unsigned)s->sub);
                print_entry(out, dd, s, s->sub == 0 ? "Highest sub-index supported" : s->name);
            }
        }
        k += n;
    }
    free(dd);
}
