/* SPDX-License-Identifier: MIT */
/*
 * A small motor-controller firmware, written as firmware is: integer only, no
 * heap, no floating point, one call per 1 kHz timer interrupt, and the
 * hardware behind a HAL of encoder reads, current reads and PWM writes. It is
 * what tests/test_harness.c runs against the library's plant; it is not part
 * of the library.
 *
 * Per channel (motor):
 *   - speed from a 16-bit quadrature counter (the difference of two reads as
 *     int16_t, so the counter may wrap freely), in counts per second;
 *   - PI on the speed error, gains in Q8 (duty per count/s), integrator in
 *     Q8 duty, clamped (anti-windup: it stops integrating while the output is
 *     saturated or the current is limited);
 *   - current limit, in two parts: the duty is clamped to the window that
 *     keeps |I| = |U - k_e w| / R within the limit at the measured speed (the
 *     motor's back-EMF and resistance in the configuration), and a foldback
 *     term for what that window misses (its constants, the speed changing
 *     within a tick) grows by foldback_q8 / 256 duty per mA of excess each
 *     tick, pulling the duty towards zero, and decays by the same law once the
 *     current is back under;
 *   - duty: int16_t, +-FW_DUTY_MAX is +-supply.
 * Ranges: set speeds up to +-2^20 counts/s, currents up to +-2^20 mA;
 * products are formed in 64 bits and saturated to int32_t.
 */
#ifndef OMNISIM_TEST_FIRMWARE_H
#define OMNISIM_TEST_FIRMWARE_H

#include <stdint.h>

#define FW_CHANNELS 6
#define FW_DUTY_MAX 32767
#define FW_TICK_HZ 1000

/* The board as the firmware sees it. */
typedef struct {
    uint16_t (*encoder_read)(void *ctx, int channel);   /* free-running 16-bit counter */
    int32_t (*current_read_ma)(void *ctx, int channel); /* motor current, mA, signed */
    void (*pwm_write)(void *ctx, int channel, int16_t duty);
    void *ctx;
} fw_hal;

typedef struct {
    int32_t kp_q8;         /* duty per (count/s), Q8 */
    int32_t ki_q8;         /* duty per (count/s) per tick, Q8 */
    int32_t current_limit_ma; /* 0: none */
    int32_t foldback_q8;   /* duty per mA of excess per tick, Q8 */
    int32_t emf_q16;       /* duty per (count/s) of back-EMF, Q16 (0: no window) */
    int32_t ohm_q16;       /* duty per mA across the armature resistance, Q16 */
} fw_config;

typedef struct {
    uint16_t last_count;
    int32_t set_cps;      /* counts/s */
    int32_t meas_cps;     /* counts/s, last tick */
    int32_t integral_q8;  /* Q8 duty */
    int32_t foldback;     /* duty taken off by the current limit, >= 0 */
    int16_t duty;
    uint8_t limited;      /* the current limit acted this tick */
} fw_channel;

typedef struct {
    fw_hal hal;
    fw_config cfg;
    int channels;
    fw_channel ch[FW_CHANNELS];
    uint32_t ticks;
    uint32_t limit_events; /* ticks in which some channel was current limited */
} fw_state;

/* Starts the firmware: reads every encoder once (the reference for the first
 * speed), zero set speeds and outputs. */
void fw_init(fw_state *fw, const fw_hal *hal, const fw_config *cfg, int channels);

/* Sets a channel's speed (counts/s), clamped to +-2^20. */
void fw_set_speed(fw_state *fw, int channel, int32_t counts_per_s);

/* The 1 kHz interrupt: measure, control, write the PWM of every channel. */
void fw_tick(fw_state *fw);

#endif
