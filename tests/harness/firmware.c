/* SPDX-License-Identifier: MIT */
/* The test firmware's 1 kHz speed loop (see firmware.h). */
#include "firmware.h"

#define SPEED_MAX (1 << 20)
#define INTEGRAL_MAX ((int32_t)FW_DUTY_MAX << 8)

static int32_t clamp32(int32_t x, int32_t lo, int32_t hi) { return x < lo ? lo : (x > hi ? hi : x); }

/* a * b with the product saturated to int32_t (64-bit intermediate). */
static int32_t mul_sat(int32_t a, int32_t b)
{
    int64_t p = (int64_t)a * b;
    return p > INT32_MAX ? INT32_MAX : (p < INT32_MIN ? INT32_MIN : (int32_t)p);
}

void fw_init(fw_state *fw, const fw_hal *hal, const fw_config *cfg, int channels)
{
    fw->hal = *hal;
    fw->cfg = *cfg;
    fw->channels = channels < FW_CHANNELS ? channels : FW_CHANNELS;
    fw->ticks = 0u;
    fw->limit_events = 0u;
    for (int c = 0; c < fw->channels; c++) {
        fw_channel *ch = &fw->ch[c];
        ch->last_count = hal->encoder_read(hal->ctx, c);
        ch->set_cps = ch->meas_cps = ch->integral_q8 = ch->foldback = 0;
        ch->duty = 0;
        ch->limited = 0u;
        hal->pwm_write(hal->ctx, c, 0);
    }
}

void fw_set_speed(fw_state *fw, int channel, int32_t counts_per_s)
{
    if (channel >= 0 && channel < fw->channels)
        fw->ch[channel].set_cps = clamp32(counts_per_s, -SPEED_MAX, SPEED_MAX);
}

void fw_tick(fw_state *fw)
{
    const fw_config *cfg = &fw->cfg;
    int any_limited = 0;
    for (int c = 0; c < fw->channels; c++) {
        fw_channel *ch = &fw->ch[c];
        /* Measure: the counter wraps modulo 2^16; the difference of two reads
         * as int16_t is right while the motor turns less than 2^15 counts per
         * tick (32.8 M counts/s). */
        uint16_t count = fw->hal.encoder_read(fw->hal.ctx, c);
        int16_t delta = (int16_t)(uint16_t)(count - ch->last_count);
        ch->last_count = count;
        ch->meas_cps = (int32_t)delta * FW_TICK_HZ;

        /* Current limit: foldback grows with the excess, decays when under. */
        int32_t current = fw->hal.current_read_ma(fw->hal.ctx, c);
        int32_t magnitude = current < 0 ? -current : current;
        ch->limited = 0u;
        if (cfg->current_limit_ma > 0) {
            int32_t excess = clamp32(magnitude - cfg->current_limit_ma, -SPEED_MAX, SPEED_MAX);
            int32_t change = mul_sat(excess, cfg->foldback_q8) / 256;
            if (excess > 0)
                ch->limited = 1u;
            ch->foldback = clamp32(ch->foldback + change, 0, 2 * FW_DUTY_MAX);
        }

        /* PI with clamping anti-windup. */
        int32_t error = clamp32(ch->set_cps - ch->meas_cps, -2 * SPEED_MAX, 2 * SPEED_MAX);
        int32_t step_i = clamp32(mul_sat(cfg->ki_q8, error), -INTEGRAL_MAX, INTEGRAL_MAX);
        int32_t u_q8 = clamp32(mul_sat(cfg->kp_q8, error), -4 * INTEGRAL_MAX, 4 * INTEGRAL_MAX);
        int32_t duty = (u_q8 + ch->integral_q8 + step_i) / 256;
        int held = duty > FW_DUTY_MAX || duty < -FW_DUTY_MAX;
        duty = clamp32(duty, -FW_DUTY_MAX, FW_DUTY_MAX);

        /* The current limit's window around the back-EMF at the measured speed
         * (64-bit products; division, not a shift, so negative values round
         * towards zero on every compiler). */
        int32_t emf = (int32_t)((int64_t)ch->meas_cps * cfg->emf_q16 / 65536);
        emf = clamp32(emf, -FW_DUTY_MAX, FW_DUTY_MAX);
        if (cfg->current_limit_ma > 0 && cfg->emf_q16 > 0) {
            int32_t half = (int32_t)((int64_t)cfg->current_limit_ma * cfg->ohm_q16 / 65536);
            int32_t lo = clamp32(emf - half, -FW_DUTY_MAX, FW_DUTY_MAX);
            int32_t hi = clamp32(emf + half, -FW_DUTY_MAX, FW_DUTY_MAX);
            if (duty < lo || duty > hi) {
                duty = duty < lo ? lo : hi;
                held = 1;
                ch->limited = 1u;
            }
        }

        /* The foldback pulls the duty towards the back-EMF (zero current), never past it. */
        if (ch->foldback > 0) {
            held = 1;
            if (duty > emf)
                duty = duty - emf > ch->foldback ? duty - ch->foldback : emf;
            else
                duty = emf - duty > ch->foldback ? duty + ch->foldback : emf;
        }
        if (!held)
            ch->integral_q8 = clamp32(ch->integral_q8 + step_i, -INTEGRAL_MAX, INTEGRAL_MAX);
        ch->duty = (int16_t)duty;
        fw->hal.pwm_write(fw->hal.ctx, c, ch->duty);
        any_limited |= ch->limited;
    }
    fw->ticks++;
    if (any_limited)
        fw->limit_events++;
}
