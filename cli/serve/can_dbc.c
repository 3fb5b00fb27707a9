/* SPDX-License-Identifier: MIT */
/* The DBC description of the CAN profile, written from the library's message table. */
#include <stdio.h>
#include <stdlib.h>

#include <omnisim/omnisim.h>
#include <omnisim/can.h>

#include "serve/can_dbc.h"

static void print_num(FILE *out, double v)
{
    /* shortest of up to 10 significant digits that the DBC readers parse */
    fprintf(out, "%.10g", v);
}

/* A signal's scale as the decimal the table gives it: the float build stores
 * 0.01 as 0.00999999978 (fixed point 0.0100000000093), and the file should say 0.01
 * whatever the build. */
static double decimal_scale(omni_real scale)
{
    char text[48];
#if defined(OMNI_NUM_FLOAT)
    snprintf(text, sizeof text, "%.7g", (double)scale);
    return strtod(text, NULL);
#elif defined(OMNI_NUM_FIXED) /* resolution 2.3e-10: the decimal to 1e-9 */
    snprintf(text, sizeof text, "%.9f", omni_to_double(scale));
    return strtod(text, NULL);
#else
    (void)text;
    return scale;
#endif
}

void can_dbc_write(FILE *out, unsigned node)
{
    fprintf(out, "VERSION \"omnisim %s\"\n\n", OMNISIM_VERSION);
    fputs("NS_ :\n\tNS_DESC_\n\tCM_\n\tBA_DEF_\n\tBA_\n\tVAL_\n\tBA_DEF_DEF_\n\tVAL_TABLE_\n"
          "\tSIG_VALTYPE_\n\nBS_:\n\nBU_: Simulator Controller\n\n",
          out);
    for (int msg = 0; msg < OMNI_CAN_MSG_COUNT; msg++) {
        const omni_can_msg_info *info = &omni_can_msgs[msg];
        const char *tx = info->to_sim ? "Controller" : "Simulator";
        const char *rx = info->to_sim ? "Simulator" : "Controller";
        fprintf(out, "BO_ %u %s: %u %s\n", (unsigned)omni_can_id(msg, node), info->name,
                (unsigned)info->length, tx);
        for (int i = 0; i < info->signal_count; i++) {
            const omni_can_signal_info *sg = &info->signal[i];
            double scale = decimal_scale(sg->scale);
            double lo = sg->is_signed ? -(double)(1ull << (sg->bits - 1u)) : 0.0;
            double hi = sg->is_signed ? (double)((1ull << (sg->bits - 1u)) - 1u)
                                      : (double)((1ull << sg->bits) - 1u);
            fprintf(out, " SG_ %s : %u|%u@1%c (", sg->name, (unsigned)sg->start,
                    (unsigned)sg->bits, sg->is_signed ? '-' : '+');
            print_num(out, scale);
            fputs(",0) [", out);
            print_num(out, lo * scale);
            fputc('|', out);
            print_num(out, hi * scale);
            fprintf(out, "] \"%s\" %s\n", sg->unit, rx);
        }
        fputc('\n', out);
    }
    fprintf(out,
            "CM_ \"omnisim CAN profile for node %u. Node n uses the IDs of node 0 plus n "
            "(0x110+n ... 0x1F0+n); Sync (0x080) is shared. `omnisim serve --dbc --node N` "
            "writes the file for node N.\";\n",
            node);
    for (int msg = 0; msg < OMNI_CAN_MSG_COUNT; msg++)
        fprintf(out, "CM_ BO_ %u \"%s\";\n", (unsigned)omni_can_id(msg, node),
                omni_can_msgs[msg].comment);
    fprintf(out, "VAL_ %u Command 0 \"Disable\" 1 \"Enable\" 2 \"ResetPose\" ;\n",
            (unsigned)omni_can_id(OMNI_CAN_DRIVE_CONTROL, node));
    fprintf(out, "VAL_ %u On 0 \"Off\" 1 \"On\" ;\n", (unsigned)omni_can_id(OMNI_CAN_DRIBBLER_CMD, node));
}
