/* SPDX-License-Identifier: MIT */
/*
 * Test firmware: the parameters of scenarios/paper_fig5.ini on the target,
 * stepped for 3 s. Prints the trajectory every 100 ms through semihosting
 * (the IEEE bits of each value in hex, so that the host compares them
 * exactly), and the instructions each omni_step took, counted by SysTick
 * under qemu's -icount (see docs/mcu.md for the method).
 *
 * Output lines:
 *     T <ms> <x> <y> <heading> <vx> <vy> <omega>   (omni_real bits, hex)
 *     CAL <instructions per SysTick tick, x1000>
 *     STEPS <count> <mean instructions> <max instructions> <max after the
 *         first step> <steps above 40 000 instructions: a 1 kHz budget at
 *         48 MHz with room for the firmware's own loop>
 *     STACK <bytes of stack the whole firmware used, painted and measured>
 *     OPS <instructions per operation, x10>: omni_real multiply, divide,
 *         atan, sin; then fixed.h's omni_q_mul, omni_q_div, omni_q_atan2,
 *         omni_q_sincos (for the fixed-point build's budget, docs/numeric.md)
 *     PASS | FAIL: <reason>
 */
#include <stdint.h>

#include <omnisim/fixed.h>
#include <omnisim/omnisim.h>

#include "semihost.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define TICK_MASK 0x00FFFFFFu /* SysTick is a 24-bit down-counter */

static omni_model model; /* in .bss: the firmware's own memory, not the library's */
static omni_state state;

static char *put_text(char *at, const char *text)
{
    while (*text != '\0')
        *at++ = *text++;
    return at;
}

static char *put_hex(char *at, uint32_t v, int digits)
{
    for (int k = digits - 1; k >= 0; k--)
        *at++ = "0123456789abcdef"[(v >> (4 * k)) & 0xFu];
    return at;
}

static char *put_dec(char *at, uint32_t v)
{
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0)
        *at++ = digits[--n];
    return at;
}

static char *put_real(char *at, omni_real v)
{
    union {
        omni_real r;
        uint32_t w[sizeof(omni_real) / 4];
    } bits;
    bits.r = v;
    *at++ = ' ';
    for (int k = (int)(sizeof bits.w / 4) - 1; k >= 0; k--)
        at = put_hex(at, bits.w[k], 8);
    return at;
}

static uint32_t ticks(void) { return SYST_CVR & TICK_MASK; }

/* SysTick ticks between two readings of the down-counter. */
static uint32_t elapsed(uint32_t before, uint32_t after) { return (before - after) & TICK_MASK; }

/* 2 n instructions: subtract (setting the flags), branch. GCC passes inline
 * assembly to the assembler in divided syntax on Thumb-1 (M0+), unified on Thumb-2. */
static void spin(uint32_t n)
{
#if __ARM_ARCH_ISA_THUMB == 1
    __asm volatile("1: sub %0, #1\n\tbne 1b" : "+l"(n) : : "cc");
#else
    __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+l"(n) : : "cc");
#endif
}

/* Operands the compiler cannot fold. */
static volatile omni_real ra = OMNI_R(1.2345), rb = OMNI_R(0.6789), rr;
static volatile omni_q qa = 20710663, qb = 11389628, qr; /* 1.2345, 0.6789 in Q24 */

#define OP_COUNT 1000u
#define TIME_OPS(expr, out)                                      \
    do {                                                         \
        uint32_t t_ = ticks();                                   \
        for (uint32_t k_ = 0; k_ < OP_COUNT; k_++)               \
            expr;                                                \
        out = elapsed(t_, ticks());                              \
    } while (0)

/* Instructions per operation x10, from ticks of OP_COUNT operations less an
 * empty loop's. */
static void measure_ops(uint32_t per_tick_milli, char *at)
{
    uint32_t empty, t[8];
    uint32_t overflows = 0u;
    omni_q s, c;
    TIME_OPS(rr = ra, empty);
    TIME_OPS(rr = OMNI_MUL(ra, rb), t[0]);
    TIME_OPS(rr = OMNI_DIV(ra, rb), t[1]);
    TIME_OPS(rr = omni_atan(ra), t[2]);
    TIME_OPS(rr = omni_sin(ra), t[3]);
    TIME_OPS(qr = omni_q_mul(qa, 24, qb, 24, 24, &overflows), t[4]);
    TIME_OPS(qr = omni_q_div(qa, 24, qb, 24, 24, &overflows), t[5]);
    TIME_OPS(qr = omni_q_atan2(qa, qb), t[6]);
    TIME_OPS((omni_q_sincos(qa, &s, &c), qr = s + c), t[7]);
    for (int k = 0; k < 8; k++) {
        uint32_t net = t[k] > empty ? t[k] - empty : 0u;
        at = put_text(at, " ");
        at = put_dec(at, (uint32_t)((uint64_t)net * per_tick_milli / 100u / OP_COUNT));
    }
    *at = '\0';
}

int main(void)
{
    char line[160], *at;
    SYST_RVR = TICK_MASK;
    SYST_CVR = 0u;
    SYST_CSR = 0x5u; /* enable, processor clock, no interrupt */

    /* Calibration: instructions per tick, x1000. */
    uint32_t t0 = ticks();
    spin(200000u);
    uint32_t cal_ticks = elapsed(t0, ticks());
    if (cal_ticks == 0u) {
        semihost_write("FAIL: SysTick does not count\n");
        return 1;
    }
    uint32_t per_tick_milli = (uint32_t)(400000000ull / cal_ticks);

    omni_params p;
    omni_default_params(&p, 3);
    p.mass = OMNI_R(17.0);
    p.inertia = OMNI_R(0.227);
    p.wheel[0].normal = OMNI_R(60.43);
    p.wheel[1].normal = OMNI_R(50.63);
    p.wheel[2].normal = OMNI_R(55.53);
    omni_error err;
    if (omni_model_init(&model, &p, &err) != OMNI_OK) {
        semihost_write("FAIL: parameters rejected\n");
        return 1;
    }
    omni_reset(&model, &state);
    omni_inputs in;
    omni_inputs_init(&model, &in);
    in.setpoint[0] = OMNI_R(2.0);

    uint64_t total = 0u;
    uint32_t worst = 0u, worst_later = 0u, over_budget = 0u, steps = 0u;
    const uint64_t budget_ticks = 40000000ull / per_tick_milli; /* 40 000 instructions */
    for (uint32_t k = 0;; k++) {
        if (k % 100u == 0u) {
            at = put_text(line, "T ");
            at = put_dec(at, k);
            for (int j = 0; j < 3; j++)
                at = put_real(at, state.pose[j]);
            for (int j = 0; j < 3; j++)
                at = put_real(at, state.vel[j]);
            at = put_text(at, "\n");
            *at = '\0';
            semihost_write(line);
        }
        if (k == 3000u)
            break;
        uint32_t before = ticks();
        int rc = omni_step(&model, &state, &in);
        uint32_t spent = elapsed(before, ticks());
        if (rc != OMNI_OK) {
            semihost_write("FAIL: the step failed\n");
            return 1;
        }
        total += spent;
        worst = spent > worst ? spent : worst;
        if (k > 0u)
            worst_later = spent > worst_later ? spent : worst_later;
        over_budget += spent > budget_ticks;
        steps++;
    }
    at = put_text(line, "CAL ");
    at = put_dec(at, per_tick_milli);
    at = put_text(at, "\nSTEPS ");
    at = put_dec(at, steps);
    at = put_text(at, " ");
    at = put_dec(at, (uint32_t)(total * per_tick_milli / steps / 1000u));
    at = put_text(at, " ");
    at = put_dec(at, (uint32_t)((uint64_t)worst * per_tick_milli / 1000u));
    at = put_text(at, " ");
    at = put_dec(at, (uint32_t)((uint64_t)worst_later * per_tick_milli / 1000u));
    at = put_text(at, " ");
    at = put_dec(at, over_budget);
    at = put_text(at, "\nSTACK ");
    at = put_dec(at, stack_high_water());
    at = put_text(at, "\n");
    *at = '\0';
    semihost_write(line);
    at = put_text(line, "OPS");
    measure_ops(per_tick_milli, at);
    semihost_write(line);
    semihost_write("\nPASS\n");
    return 0;
}
