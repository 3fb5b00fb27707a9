/* SPDX-License-Identifier: MIT */
/* The field view's labels by FreeType (text.h). Integer coverage and integer blending only, so
 * the same labels give the same bytes on every run. */
#include "plot/text.h"

#include <ft2build.h>
#include FT_FREETYPE_H
#include FT_OUTLINE_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plot/plot.h"
#include "util/message.h"

#define FONT_FAMILY "DejaVu Sans"
#define FONT_STYLE "Book"
#define FONT_PACKAGE "fonts-dejavu-core"
#define FONT_DEBIAN_PATH "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"
#define MAX_LABELS 64     /* the legend has about 25 */
#define MAX_LABEL_BYTES 128

/* Light hinting: outlines snapped to the pixel grid vertically only (crisp baselines and
 * stems), so that the glyphs can sit at fractions of a pixel along the line. */
#define LOAD_FLAGS (FT_LOAD_TARGET_LIGHT | FT_LOAD_NO_BITMAP)

typedef struct {
    double x, y, size;
    unsigned rgb;
    char label[MAX_LABEL_BYTES];
} queued_label;

struct plot_text {
    FT_Library library;
    FT_Face face;
    FT_F26Dot6 size; /* the face's size now, 1/64 px; 0 before the first */
    size_t count;
    int overflow;
    queued_label labels[MAX_LABELS];
};

/* The face at path, if FreeType can scale it and (when a family is asked for) it is DejaVu Sans:
 * fc-match answers with a stand-in when the font is missing. */
static FT_Face open_face(FT_Library library, const char *path, int must_be_dejavu)
{
    FT_Face face;
    if (path[0] == '\0' || FT_New_Face(library, path, 0, &face) != 0)
        return NULL;
    int dejavu = face->family_name != NULL && strcmp(face->family_name, FONT_FAMILY) == 0 &&
                 face->style_name != NULL && strcmp(face->style_name, FONT_STYLE) == 0;
    int fits = FT_IS_SCALABLE(face) && (dejavu || !must_be_dejavu);
    if (!fits) {
        FT_Done_Face(face);
        return NULL;
    }
    return face;
}

/* Where fontconfig's fc-match finds DejaVu Sans; empty when it is not installed. */
static void fc_match(char *path, size_t size)
{
    path[0] = '\0';
    FILE *pipe = popen("fc-match -f '%{file}' '" FONT_FAMILY ":style=" FONT_STYLE "' 2>/dev/null", "r");
    if (pipe == NULL)
        return;
    size_t got = fread(path, 1, size - 1, pipe);
    path[got] = '\0';
    if (pclose(pipe) != 0)
        path[0] = '\0';
    path[strcspn(path, "\n")] = '\0';
}

int text_open(plot_text **text, char *err, size_t err_size)
{
    plot_text *t = calloc(1, sizeof *t);
    *text = NULL;
    if (t == NULL || FT_Init_FreeType(&t->library) != 0) {
        free(t);
        set_error(err, err_size, "FreeType cannot start: out of memory");
        return PLOT_ERROR;
    }
    const char *chosen = getenv("OMNISIM_FONT"); /* another copy of it, or a test's missing one */
    if (chosen != NULL && chosen[0] != '\0') {
        t->face = open_face(t->library, chosen, 0);
        if (t->face == NULL)
            set_error(err, err_size, "OMNISIM_FONT=%s: no font FreeType can open there (DejaVu Sans: "
                      "Debian package " FONT_PACKAGE ")", chosen);
    } else {
        t->face = open_face(t->library, FONT_DEBIAN_PATH, 1);
        if (t->face == NULL) {
            char found[1024];
            fc_match(found, sizeof found);
            t->face = open_face(t->library, found, 1);
        }
        if (t->face == NULL)
            set_error(err, err_size, "font " FONT_FAMILY " not found for the field view's labels "
                      "(Debian package " FONT_PACKAGE ", or its file in OMNISIM_FONT)");
    }
    if (t->face == NULL) {
        FT_Done_FreeType(t->library);
        free(t);
        return PLOT_UNAVAILABLE;
    }
    *text = t;
    return PLOT_OK;
}

void text_close(plot_text *text)
{
    if (text == NULL)
        return;
    FT_Done_Face(text->face);
    FT_Done_FreeType(text->library);
    free(text);
}

void text_label(plot_text *text, double x, double y, double size, unsigned rgb, const char *label)
{
    if (text->count == MAX_LABELS) {
        text->overflow = 1;
        return;
    }
    queued_label *queued = &text->labels[text->count++];
    queued->x = x;
    queued->y = y;
    queued->size = size;
    queued->rgb = rgb;
    snprintf(queued->label, sizeof queued->label, "%s", label);
}

/* The next character of UTF-8 text, *p moved past it; '?' for a malformed sequence or a
 * control character. */
static unsigned long next_char(const char **p)
{
    const unsigned char *s = (const unsigned char *)*p;
    unsigned long code = s[0];
    int extra = code < 0x80u ? 0 : code >= 0xc2u && code < 0xe0u ? 1 : code >= 0xe0u && code < 0xf0u ? 2
              : code >= 0xf0u && code < 0xf5u ? 3 : -1;
    if (extra < 0) {
        (*p)++;
        return '?';
    }
    static const unsigned long lead_bits[4] = {0x7fu, 0x1fu, 0x0fu, 0x07u};
    code &= lead_bits[extra];
    for (int k = 1; k <= extra; k++) {
        if ((s[k] & 0xc0u) != 0x80u) { /* also the end of the string */
            *p += k;
            return '?';
        }
        code = code << 6 | (s[k] & 0x3fu);
    }
    *p += extra + 1;
    static const unsigned long smallest[4] = {0x20u, 0x80u, 0x800u, 0x10000u};
    if (code < smallest[extra] || code == 0x7fu || code > 0x10ffffu || (code >= 0xd800u && code < 0xe000u))
        return '?';
    return code;
}

/* A pixel index from 1/64 px, rounded down (also below zero). */
static long floor_px(FT_Pos position)
{
    return position >= 0 ? (long)(position / 64) : -(long)((-position + 63) / 64);
}

/* Blends the glyph in the face's slot, its origin at (origin_x, baseline) px. */
static void blend_glyph(const FT_GlyphSlot slot, long origin_x, long baseline, unsigned rgb,
                        unsigned char *picture, int width, int height)
{
    const FT_Bitmap *bitmap = &slot->bitmap;
    const unsigned colour[3] = {(rgb >> 16) & 0xffu, (rgb >> 8) & 0xffu, rgb & 0xffu};
    long left = origin_x + slot->bitmap_left, top = baseline - slot->bitmap_top;
    for (unsigned row = 0; row < bitmap->rows; row++) {
        long y = top + (long)row;
        if (y < 0 || y >= height)
            continue;
        const unsigned char *coverage = bitmap->buffer + (long)row * bitmap->pitch;
        for (unsigned column = 0; column < bitmap->width; column++) {
            long x = left + (long)column;
            unsigned alpha = coverage[column];
            if (x < 0 || x >= width || alpha == 0)
                continue;
            unsigned char *pixel = picture + ((size_t)y * (size_t)width + (size_t)x) * 3;
            for (int k = 0; k < 3; k++)
                pixel[k] = (unsigned char)((pixel[k] * (255u - alpha) + colour[k] * alpha + 127u) / 255u);
        }
    }
}

/* Lays label out from pen position x at size px; with a picture, draws it there too. Returns the
 * advance width, px. */
static double lay_out(plot_text *text, const queued_label *label, unsigned char *picture, int width,
                      int height)
{
    FT_Face face = text->face;
    FT_F26Dot6 size = (FT_F26Dot6)lround(label->size * 64.0);
    if (size != text->size && FT_Set_Char_Size(face, 0, size, 72, 72) == 0)
        text->size = size;
    const FT_Pos start = (FT_Pos)lround(label->x * 64.0);
    const long baseline = lround(label->y);
    FT_Pos pen = start;
    FT_UInt previous = 0;
    for (const char *p = label->label; *p != '\0';) {
        FT_UInt index = FT_Get_Char_Index(face, next_char(&p));
        if (index == 0)
            index = FT_Get_Char_Index(face, '?');
        FT_Vector kerning;
        if (previous != 0 && FT_HAS_KERNING(face) &&
            FT_Get_Kerning(face, previous, index, FT_KERNING_UNFITTED, &kerning) == 0)
            pen += kerning.x;
        previous = index;
        if (FT_Load_Glyph(face, index, LOAD_FLAGS) != 0)
            continue;
        FT_GlyphSlot slot = face->glyph;
        if (picture != NULL && slot->format == FT_GLYPH_FORMAT_OUTLINE) {
            /* The outline moved by the pen's fraction of a pixel, then rendered at a whole one. */
            long whole = floor_px(pen);
            FT_Outline_Translate(&slot->outline, pen - (FT_Pos)whole * 64, 0);
            if (FT_Render_Glyph(slot, FT_RENDER_MODE_NORMAL) == 0)
                blend_glyph(slot, whole, baseline, label->rgb, picture, width, height);
        }
        pen += slot->linearHoriAdvance >> 10; /* unhinted, 16.16 to 26.6 */
    }
    return (double)(pen - start) / 64.0;
}

double text_width(plot_text *text, const char *label, double size)
{
    queued_label measured = {0.0, 0.0, size, 0, ""};
    snprintf(measured.label, sizeof measured.label, "%s", label);
    return lay_out(text, &measured, NULL, 0, 0);
}

int text_render(plot_text *text, unsigned char *rgb, int width, int height)
{
    for (size_t k = 0; k < text->count; k++)
        lay_out(text, &text->labels[k], rgb, width, height);
    return text->overflow ? -1 : 0;
}
